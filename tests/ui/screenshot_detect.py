"""Detect Landmarks in a real Blender window: the sample scan in, the key points detected, screenshots.

    xvfb-run -a -s "-screen 0 1600x1000x24" blender --factory-startup --enable-event-simulate \
        --window-geometry 0 0 1600 1000 -P tests/ui/screenshot_detect.py -- [--out-dir DIR]

Writes the embedded sample (samples/make_sample.py, in a background Blender) to DIR/sample,
imports face_scan.ply (an unsaved .blend), presses Detect Landmarks and saves
DIR/detect_front.png (the front view with the key points, those to check ringed, and the
panel's message), detect_no_message.png (the same with the panel's message cleared) and
detect_report.json: the panel's message, the points marked for checking and estimated, each
key point's place in the window (pixels, origin bottom-left) and the rectangles of the
sidebar and the viewport. The detector needs mediapipe (scripts/setup.sh). Default DIR:
out/ui. Exits 0 once everything is written, 1 if anything failed.
"""

import json
import os
import subprocess
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from window_steps import (REPO, arg, close_splash, enable_addon, fail, override, quit_blender,  # noqa: E402
                          rectangle, require_window, run_steps, say, screenshot as save_screenshot, show_sidebar,
                          show_tab, view3d)

OUT_DIR = os.path.abspath(arg("--out-dir", os.path.join(REPO, "out", "ui")))
SAMPLE_DIR = os.path.join(OUT_DIR, "sample")
report = {}


def make_sample():
    script = os.path.join(REPO, "samples", "make_sample.py")
    code = ("import sys; sys.argv = [%r, %r]; "
            "exec(compile(open(%r).read(), %r, 'exec'), {'__file__': %r, '__name__': '__main__'})"
            % (script, SAMPLE_DIR, script, script, script))
    result = subprocess.run([bpy.app.binary_path, "-b", "--factory-startup", "--python-exit-code", "1",
                             "--python-expr", code], capture_output=True, text=True, timeout=300)
    if result.returncode != 0 or not os.path.isfile(os.path.join(SAMPLE_DIR, "face_scan.ply")):
        fail("the sample could not be made:\n" + result.stdout + result.stderr)


def collection():
    from head_recon.blender import feature_empties
    return feature_empties.points_collection(bpy.context.scene.head_recon.scan_object)


def detect():
    for obj in list(bpy.data.objects):  # the startup cube, camera and light
        bpy.data.objects.remove(obj)
    with override():
        bpy.ops.head_recon.import_scan('EXEC_DEFAULT', True, filepath=os.path.join(SAMPLE_DIR, "face_scan.ply"))
        result = bpy.ops.head_recon.detect_landmarks('EXEC_DEFAULT', True)
        bpy.ops.object.select_all(action='DESELECT')
    if result != {'FINISHED'} or collection() is None:
        fail(f"Detect Landmarks: {result}; message: {bpy.context.scene.head_recon_fit.message}")
    from head_recon.blender import feature_empties
    report["message"] = bpy.context.scene.head_recon_fit.message
    report["message_is_error"] = bpy.context.scene.head_recon_fit.message_is_error
    report["landmarks_file"] = bpy.path.abspath(bpy.context.scene.head_recon.landmarks_file)
    # read from the empties' own marks (the custom properties), as a saved .blend holds them
    marks = {"review": "head_recon_review", "estimated": "head_recon_estimated"}
    for what, prop in marks.items():
        report[what] = sorted(o[feature_empties.POINT_PROP] for o in collection().objects if o.get(prop))
    _, area, _, _ = view3d()
    area.spaces.active.shading.type = 'SOLID'
    area.spaces.active.overlay.show_floor = False


def key_points_in_window():
    """Each key point's place in the window: the viewport region's projection plus the region's origin."""
    from bpy_extras.view3d_utils import location_3d_to_region_2d
    from head_recon.blender import feature_empties
    _, area, _, region = view3d()
    r3d = area.spaces.active.region_3d
    places = {}
    for obj in collection().objects:
        if obj.get(feature_empties.KIND_PROP) != feature_empties.KEY:
            continue
        xy = location_3d_to_region_2d(region, r3d, obj.matrix_world.translation)
        if xy is not None:
            places[obj[feature_empties.POINT_PROP]] = [region.x + float(xy[0]), region.y + float(xy[1])]
    report["key_points"] = places


def screenshot(name):
    path = os.path.join(OUT_DIR, name)
    _, sidebar, viewport = save_screenshot(path)
    report.setdefault("screenshots", {})[name] = {
        "sidebar": rectangle(sidebar), "viewport": [viewport.x, viewport.y, viewport.width - sidebar.width,
                                                    viewport.height]}
    say(f"wrote {path}")


def clear_message():
    bpy.context.scene.head_recon_fit.message = ""
    view3d()[1].tag_redraw()


def write_report():
    with open(os.path.join(OUT_DIR, "detect_report.json"), "w") as f:
        json.dump(report, f, indent=1, sort_keys=True)
    quit_blender()


def main():
    require_window()
    os.makedirs(OUT_DIR, exist_ok=True)
    make_sample()
    enable_addon()
    show_sidebar()
    run_steps([
        close_splash, show_tab, detect, lambda: None, key_points_in_window, lambda: screenshot("detect_front.png"),
        clear_message, lambda: None, lambda: screenshot("detect_no_message.png"),
        write_report], interval=0.7)


main()
