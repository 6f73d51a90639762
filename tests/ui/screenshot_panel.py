"""Opens the Head Recon sidebar tab in a real Blender window and saves a screenshot.

    xvfb-run -a -s "-screen 0 1600x1000x24" blender --factory-startup --enable-event-simulate \
        --window-geometry 0 0 1600 1000 -P tests/ui/screenshot_panel.py -- [--missing] [--output PATH]

--missing loads the add-on with HEAD_RECON_NATIVE_DISABLE=1, so the panel shows the
missing-core message. The default output is out/ui/panel.png (panel_missing.png with
--missing); a .json beside it gives the sidebar's rectangle in the image. Blender exits 0 once the screenshot is written, 1 if anything failed.
--enable-event-simulate lets the script switch the sidebar to the Head Recon tab
(Ctrl+Wheel over the tabs), since Blender 3.4 has no Python API for the active tab.
"""

import json
import os
import sys
import traceback

import bpy

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ARGS = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
MISSING = "--missing" in ARGS
OUTPUT = (ARGS[ARGS.index("--output") + 1] if "--output" in ARGS else
          os.path.join(REPO, "out", "ui", "panel_missing.png" if MISSING else "panel.png"))
TAB_STEPS = 8  # Ctrl+Wheel steps; the tab list does not wrap, so extra steps stay on the last tab


def fail(message):
    print(f"screenshot_panel: {message}", file=sys.stderr)
    sys.stderr.flush()
    os._exit(1)


def view3d():
    window = bpy.context.window_manager.windows[0]
    for area in window.screen.areas:
        if area.type == 'VIEW_3D':
            sidebar = next(r for r in area.regions if r.type == 'UI')
            return window, area, sidebar
    fail("no 3D Viewport in the startup screen")


def enable_addon():
    if MISSING:
        os.environ["HEAD_RECON_NATIVE_DISABLE"] = "1"
    addon_dir = os.path.join(REPO, "addon")
    if addon_dir not in sys.path:
        sys.path.insert(0, addon_dir)
    import addon_utils
    if addon_utils.enable("head_recon", default_set=False) is None:
        fail("could not enable the head_recon add-on")
    if not hasattr(bpy.types, "HEADRECON_PT_main"):
        fail("the add-on is enabled but its panel is not registered")


def close_splash():
    window, _, _ = view3d()
    window.event_simulate(type='ESC', value='PRESS')
    window.event_simulate(type='ESC', value='RELEASE')


def show_tab():
    window, area, sidebar = view3d()
    # Over the tab strip at the sidebar's right edge; Ctrl+Wheel cycles the tabs.
    x = sidebar.x + sidebar.width - 10
    y = sidebar.y + sidebar.height // 2
    window.event_simulate(type='MOUSEMOVE', value='NOTHING', x=x, y=y)
    window.event_simulate(type='LEFT_CTRL', value='PRESS', x=x, y=y)
    for _ in range(TAB_STEPS):
        window.event_simulate(type='WHEELDOWNMOUSE', value='PRESS', x=x, y=y, ctrl=True)
    window.event_simulate(type='LEFT_CTRL', value='RELEASE', x=x, y=y)
    area.tag_redraw()


def take_screenshot():
    window, area, _ = view3d()
    os.makedirs(os.path.dirname(os.path.abspath(OUTPUT)), exist_ok=True)
    with bpy.context.temp_override(window=window, screen=window.screen, area=area):
        bpy.ops.screen.screenshot(filepath=OUTPUT)
    if not os.path.isfile(OUTPUT):
        fail(f"no screenshot written to {OUTPUT}")
    _, _, sidebar = view3d()
    with open(os.path.splitext(OUTPUT)[0] + ".json", "w") as f:
        # Window pixels, origin bottom-left (as bpy images store them).
        json.dump({"sidebar": [sidebar.x, sidebar.y, sidebar.width, sidebar.height],
                   "window": [window.width, window.height]}, f)
    print(f"screenshot_panel: wrote {OUTPUT}")


def step(actions):
    def tick():
        try:
            actions.pop(0)()
        except Exception:
            traceback.print_exc()
            fail("a step failed")
        return 0.5 if actions else None
    return tick


def quit_blender():
    sys.stdout.flush()
    os._exit(0)


def main():
    if bpy.app.background:
        fail("run with a window (under xvfb-run), not with -b")
    enable_addon()
    _, area, _ = view3d()
    area.spaces.active.show_region_ui = True
    area.tag_redraw()
    bpy.app.timers.register(step([close_splash, show_tab, lambda: None, take_screenshot, quit_blender]),
                            first_interval=1.0)


main()
