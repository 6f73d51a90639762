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

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import window_steps  # noqa: E402
from window_steps import (REPO, arg, close_splash, fail, quit_blender, rectangle, require_window,  # noqa: E402
                          run_steps, say, screenshot, show_sidebar, show_tab, view3d)

MISSING = "--missing" in window_steps.ARGS
OUTPUT = arg("--output", os.path.join(REPO, "out", "ui", "panel_missing.png" if MISSING else "panel.png"))


def enable_addon():
    if MISSING:
        os.environ["HEAD_RECON_NATIVE_DISABLE"] = "1"
    window_steps.enable_addon()
    if not hasattr(bpy.types, "HEADRECON_PT_main"):
        fail("the add-on is enabled but its panel is not registered")


def take_screenshot():
    window, sidebar, _ = screenshot(OUTPUT)
    with open(os.path.splitext(OUTPUT)[0] + ".json", "w") as f:
        # Window pixels, origin bottom-left (as bpy images store them).
        json.dump({"sidebar": rectangle(sidebar), "window": [window.width, window.height]}, f)
    say(f"wrote {OUTPUT}")


def main():
    require_window()
    enable_addon()
    show_sidebar()
    view3d()[1].tag_redraw()
    run_steps([close_splash, show_tab, lambda: None, take_screenshot, quit_blender], interval=0.5)


main()
