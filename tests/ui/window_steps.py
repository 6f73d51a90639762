"""Driving a real Blender window from a script run with -P (under xvfb-run): the 3D Viewport's regions, the Head Recon
tab, screenshots, and steps run one per timer tick so that the window redraws between them.

A script puts its own folder on sys.path and imports this module; failures print
"<script name>: <message>" and exit Blender with 1.
"""

import os
import sys
import traceback

import bpy

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ARGS = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
TAB_STEPS = 8  # Ctrl+Wheel steps; the tab list does not wrap, so extra steps stay on the last tab


def _script_name():
    script = sys.argv[sys.argv.index("-P") + 1] if "-P" in sys.argv[:-1] else "window"
    return os.path.splitext(os.path.basename(script))[0]


def arg(name, default=None):
    """The value after `name` among the script's arguments (after --), else `default`."""
    return ARGS[ARGS.index(name) + 1] if name in ARGS else default


def say(message):
    print(f"{_script_name()}: {message}")


def fail(message):
    """Prints the message and exits Blender with 1 at once."""
    print(f"{_script_name()}: {message}", file=sys.stderr)
    sys.stderr.flush()
    os._exit(1)


def quit_blender():
    """Exits Blender with 0 at once."""
    sys.stdout.flush()
    os._exit(0)


def require_window():
    if bpy.app.background:
        fail("run with a window (under xvfb-run), not with -b")


def view3d():
    """(window, area, sidebar region, viewport region) of the first 3D Viewport."""
    window = bpy.context.window_manager.windows[0]
    for area in window.screen.areas:
        if area.type == 'VIEW_3D':
            regions = {r.type: r for r in area.regions}
            return window, area, regions['UI'], regions['WINDOW']
    fail("no 3D Viewport in the startup screen")


def override():
    """A context override for operators that act in the 3D Viewport's main region."""
    window, area, _, region = view3d()
    return bpy.context.temp_override(window=window, screen=window.screen, area=area, region=region)


def enable_addon():
    addon_dir = os.path.join(REPO, "addon")
    if addon_dir not in sys.path:
        sys.path.insert(0, addon_dir)
    import addon_utils
    if addon_utils.enable("head_recon", default_set=False) is None:
        fail("could not enable the head_recon add-on")


def show_sidebar():
    _, area, _, _ = view3d()
    area.spaces.active.show_region_ui = True


def close_splash():
    window = view3d()[0]
    window.event_simulate(type='ESC', value='PRESS')
    window.event_simulate(type='ESC', value='RELEASE')


def show_tab():
    """Switches the sidebar to its last tab, Head Recon: Ctrl+Wheel over the tab strip at its right edge (Blender 3.4
    has no Python API for the active tab; needs --enable-event-simulate)."""
    window, area, sidebar, _ = view3d()
    x, y = sidebar.x + sidebar.width - 10, sidebar.y + sidebar.height // 2
    window.event_simulate(type='MOUSEMOVE', value='NOTHING', x=x, y=y)
    window.event_simulate(type='LEFT_CTRL', value='PRESS', x=x, y=y)
    for _ in range(TAB_STEPS):
        window.event_simulate(type='WHEELDOWNMOUSE', value='PRESS', x=x, y=y, ctrl=True)
    window.event_simulate(type='LEFT_CTRL', value='RELEASE', x=x, y=y)
    area.tag_redraw()


def screenshot(path):
    """Saves the window to `path`; returns (window, sidebar, viewport) for the rectangles (window pixels, origin
    bottom-left, as bpy images store them)."""
    window, area, sidebar, viewport = view3d()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with bpy.context.temp_override(window=window, screen=window.screen, area=area):
        bpy.ops.screen.screenshot(filepath=path)
    if not os.path.isfile(path):
        fail(f"no screenshot written to {path}")
    return window, sidebar, viewport


def rectangle(region):
    return [region.x, region.y, region.width, region.height]


def run_steps(steps, interval):
    """Runs the steps one per timer tick, `interval` seconds apart; a step that returns True runs again at the next
    tick. Any exception prints its traceback and exits Blender with 1."""
    steps = list(steps)

    def tick():
        try:
            again = steps[0]()
            if again is not True:
                steps.pop(0)
        except Exception:
            traceback.print_exc()
            fail("a step failed")
        return interval if steps else None

    bpy.app.timers.register(tick, first_interval=1.0)
