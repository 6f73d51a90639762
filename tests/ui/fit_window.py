"""The Fit workflow in a real Blender window: place the feature points, move a key empty, fit with the panel's modal
operator and save screenshots of the panel with the report and of the result's heat map.

    xvfb-run -a -s "-screen 0 1600x1200x24" blender --factory-startup --enable-event-simulate \
        --window-geometry 0 0 1600 1200 -P tests/ui/fit_window.py -- --scan S --landmarks L --out DIR

Writes DIR/fit_result.png, DIR/fit_options.png (the Fit panel's options), DIR/fit_panel.png
(its report) and DIR/fit_window.json (the sidebar and
viewport rectangles in window pixels, origin bottom-left; the message after the fit;
the result's vertex count). Exits 0 once everything is
written, 1 if any step failed.
"""

import json
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from window_steps import (REPO, arg, close_splash, enable_addon, fail, override, quit_blender,  # noqa: E402
                          rectangle, require_window, run_steps, say, screenshot as save_screenshot, show_sidebar,
                          show_tab, view3d)

SCAN, LANDMARKS = arg("--scan"), arg("--landmarks")
OUT = arg("--out", os.path.join(REPO, "out", "ui"))
facts = {}


def setup():
    enable_addon()
    close_splash()
    show_sidebar()
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)


def place_points():
    scene = bpy.context.scene
    with override():
        bpy.ops.head_recon.import_scan(filepath=SCAN)
        scene.head_recon.landmarks_file = LANDMARKS
        bpy.ops.head_recon.place_feature_points()
    scan = scene.head_recon.scan_object
    from head_recon.blender import feature_empties
    collection = feature_empties.points_collection(scan)
    nose = next(o for o in collection.objects if o.get(feature_empties.POINT_PROP) == "nose_tip")
    nose.location.x += 0.5  # a key empty moved by the artist (mm, the scan's units); it snaps back onto the scan
    scene.head_recon_fit.landmark_source = 'EMPTIES'
    scene.head_recon_fit.show_left_out = True  # the options' screenshot shows what can be left out


def start_fit():
    with override():
        result = bpy.ops.head_recon.fit_head('INVOKE_DEFAULT')
    if result != {'RUNNING_MODAL'}:
        fail(f"Fit Head did not start modal: {result} ({bpy.context.scene.head_recon_fit.message})")


def wait_for_fit():
    return bpy.context.window_manager.head_recon_fit_job.running  # True: poll again


def show_result():
    scene = bpy.context.scene
    options = scene.head_recon_fit
    facts["message"] = options.message
    facts["is_error"] = options.message_is_error
    result = options.result_object
    if result is None:
        fail(f"no result: {options.message}")
    facts["result"] = result.name
    facts["vertices"] = len(result.data.vertices)
    for obj in scene.objects:
        obj.hide_set(obj != result)
        obj.select_set(obj == result)
    bpy.context.view_layer.objects.active = result
    window, area, _, _ = view3d()
    space = area.spaces.active
    space.shading.type = 'SOLID'
    space.shading.color_type = 'VERTEX'
    space.shading.light = 'STUDIO'
    region_3d = space.region_3d
    region_3d.view_perspective = 'ORTHO'
    from head_recon.ui.ops_points import FRONT_VIEW
    region_3d.view_rotation = FRONT_VIEW
    with override():
        bpy.ops.view3d.view_selected()
    area.tag_redraw()


def scroll_sidebar(steps=40):
    """Scrolls the sidebar down by `steps` wheel steps (40: the Fit panel's report is in view)."""
    window, _, sidebar, _ = view3d()
    x, y = sidebar.x + sidebar.width // 2, sidebar.y + sidebar.height // 2
    window.event_simulate(type='MOUSEMOVE', value='NOTHING', x=x, y=y)
    for _ in range(steps):
        window.event_simulate(type='WHEELDOWNMOUSE', value='PRESS', x=x, y=y)


def screenshot(name):
    window, sidebar, viewport = save_screenshot(os.path.join(OUT, name))
    facts["sidebar"] = rectangle(sidebar)
    facts["viewport"] = [viewport.x, viewport.y, viewport.width - sidebar.width, viewport.height]
    facts["window"] = [window.width, window.height]


def finish():
    with open(os.path.join(OUT, "fit_window.json"), "w") as f:
        json.dump(facts, f, indent=1)
    say(f"wrote {OUT}")
    quit_blender()


def main():
    require_window()
    if not SCAN or not LANDMARKS:
        fail("give --scan and --landmarks")
    run_steps([setup, show_tab, place_points, start_fit, wait_for_fit, show_result,
               lambda: None, lambda: screenshot("fit_result.png"),
               lambda: scroll_sidebar(16), lambda: None, lambda: screenshot("fit_options.png"),
               lambda: scroll_sidebar(24), lambda: None, lambda: screenshot("fit_panel.png"),
               finish], interval=0.5)


main()
