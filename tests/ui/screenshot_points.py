"""Feature points in a real Blender window: sample scan in, empties placed, a key point moved, screenshots.

    xvfb-run -a -s "-screen 0 1600x1000x24" blender --factory-startup --enable-event-simulate \
        --window-geometry 0 0 1600 1000 -P tests/ui/screenshot_points.py -- [--out-dir DIR]

Writes the sample scan (samples/make_sample.py, in a background Blender), imports
face_scan.ply, loads face_landmarks.json onto it, stands the scan up, and saves
DIR/points_front.png (front view with the empties and the Feature Points panel),
points_moved.png (after moving nose_tip), points_side.png (side view) and
points_report.json (what was checked: empties counts, the driven points' motion,
undo and redo of the operators in the window). Default DIR: out/ui. Exits 0 once
everything is written, 1 if anything failed.
"""

import json
import os
import subprocess
import sys

import bpy
from mathutils import Vector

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


def positions():
    return {o["head_recon_point"]: tuple(o.location) for o in collection().objects}


def load_scan():
    for obj in list(bpy.data.objects):  # the startup cube, camera and light
        bpy.data.objects.remove(obj)
    # undo=True (third argument): each operator pushes its own undo step, as from the UI.
    with override():
        bpy.ops.head_recon.import_scan('EXEC_DEFAULT', True, filepath=os.path.join(SAMPLE_DIR, "face_scan.ply"))
        bpy.ops.head_recon.load_landmarks('EXEC_DEFAULT', True,
                                          filepath=os.path.join(SAMPLE_DIR, "face_landmarks.json"))
        bpy.ops.head_recon.stand_scan_up('EXEC_DEFAULT', True)
        bpy.ops.object.select_all(action='DESELECT')
    kinds = {}
    for obj in collection().objects:
        kinds[obj["head_recon_kind"]] = kinds.get(obj["head_recon_kind"], 0) + 1
    report["empties"] = kinds
    _, area, _, _ = view3d()
    area.spaces.active.shading.type = 'SOLID'
    area.spaces.active.overlay.show_floor = False


def screenshot(name):
    path = os.path.join(OUT_DIR, name)
    _, sidebar, _ = save_screenshot(path)
    report.setdefault("screenshots", {})[name] = {"sidebar": rectangle(sidebar)}
    say(f"wrote {path}")


def move_key():
    before = positions()
    nose = next(o for o in collection().objects if o["head_recon_point"] == "nose_tip")
    scan = bpy.context.scene.head_recon.scan_object
    # 6 mm to the subject's left in the front view, expressed in the scan's frame.
    step = scan.matrix_world.to_3x3().inverted() @ Vector((0.006, 0.0, 0.0))
    nose.location = nose.location + step
    bpy.context.view_layer.update()
    after = positions()
    moved = sorted(n for n in after if (Vector(after[n]) - Vector(before[n])).length > 1e-6)
    report["moved_with_nose_tip"] = moved
    bpy.ops.ed.undo_push(message="nose tip moved")


def undo_redo():
    scan_name = bpy.context.scene.head_recon.scan_object.name
    with override():
        bpy.ops.ed.undo()  # the move
        bpy.ops.ed.undo()  # stand up
        bpy.ops.ed.undo()  # the landmarks load
    present = bpy.data.collections.get(f"{scan_name} feature points")
    report["after_undo_empties"] = len(present.objects) if present else 0
    with override():
        bpy.ops.ed.redo()
        bpy.ops.ed.redo()
        bpy.ops.ed.redo()
    present = bpy.data.collections.get(f"{scan_name} feature points")
    report["after_redo_empties"] = len(present.objects) if present else 0


def side_view():
    _, area, _, _ = view3d()
    r3d = area.spaces.active.region_3d
    from head_recon.ui.ops_points import SIDE_VIEW
    r3d.view_rotation = SIDE_VIEW
    area.tag_redraw()


def write_report():
    with open(os.path.join(OUT_DIR, "points_report.json"), "w") as f:
        json.dump(report, f, indent=1, sort_keys=True)
    quit_blender()


def main():
    require_window()
    os.makedirs(OUT_DIR, exist_ok=True)
    make_sample()
    enable_addon()
    show_sidebar()
    run_steps([
        close_splash, show_tab, load_scan, lambda: None, lambda: screenshot("points_front.png"),
        move_key, lambda: None, lambda: screenshot("points_moved.png"),
        side_view, lambda: None, lambda: screenshot("points_side.png"),
        undo_redo, write_report], interval=0.7)


main()
