"""An artist's first fit in a real Blender window, from the zip to a shape key and back, with a screenshot per step.

    BLENDER_USER_SCRIPTS=EMPTY_DIR xvfb-run -a -s "-screen 0 1600x1000x24" blender --factory-startup \
        --enable-event-simulate --window-geometry 0 0 1600 1000 -P tests/ui/walkthrough.py -- \
        --zip ADDON.zip --scan S --landmarks L --scan2 S2 --landmarks2 L2 --out DIR

The add-on comes only from the zip (Preferences > Add-ons > Install, i.e.
bpy.ops.preferences.addon_install, into the fresh user scripts folder); nothing of the
repository is on sys.path. Steps, each followed by a screenshot in DIR:

 1. 01_installed.png  the zip installed and enabled: the Head Recon tab says what to do first
 2. 02_imported.png   File > Import > Face Scan of a millimetre scan: real size, framed
 3. 03_points.png     the landmark file loaded onto the scan, the scan stood up; the key points
                      are coloured dots with names, nose_tip picked from the key-point list
 4. 04_fit.png        Fit Head (the modal operator): the result selected and framed, the scan as
                      wire, the heat map with its legend in mm, the verdict in the panel
 5. 05_clicking.png   a second expression (a smile) imported, the view turned to its face, Click
                      Five Points with three clicks made: white numbered dots, the prompt in the header
 6. 06_five_points.png the fifth click: the scan stood up from the five, the other key points estimated
 7. 07_shape_key.png  the smile fitted as a shape key of the result (its target by default), dialled to 1
 8. 08_undo.png       Ctrl+Z: the shape key is gone again

DIR/walkthrough.json records what each step found (rectangles in window pixels, origin
bottom-left). Exits 0 once everything is written, 1 at the first failing step.
"""

import json
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from window_steps import (arg, close_splash, fail, override, quit_blender, rectangle,  # noqa: E402
                          require_window, run_steps, say, screenshot as save_screenshot, show_sidebar, show_tab,
                          view3d)

ZIP, SCAN, LANDMARKS = arg("--zip"), arg("--scan"), arg("--landmarks")
SCAN2, LANDMARKS2, OUT = arg("--scan2"), arg("--landmarks2"), arg("--out")
facts = {"steps": {}}


def step(name, **found):
    facts["steps"].setdefault(name, {}).update(found)


def screenshot(name):
    def take():
        window, sidebar, viewport = save_screenshot(os.path.join(OUT, name))
        facts.setdefault("screenshots", {})[name] = {
            "sidebar": rectangle(sidebar), "viewport": [viewport.x, viewport.y, viewport.width - sidebar.width,
                                                        viewport.height]}
        say(f"wrote {name}")
    return take


def install():
    for obj in list(bpy.data.objects):  # the startup cube, camera and light
        bpy.data.objects.remove(obj)
    result = bpy.ops.preferences.addon_install(filepath=ZIP)
    import addon_utils
    addon_utils.modules_refresh()
    enabled = bpy.ops.preferences.addon_enable(module="head_recon")
    module = sys.modules.get("head_recon")
    if module is None:
        fail(f"head_recon is not importable after installing {ZIP}: {result} {enabled}")
    from head_recon.core import feature_layout
    entries = [getattr(f, "__name__", "") for f in bpy.types.TOPBAR_MT_file_import._dyn_ui_initialize()]
    step("install", result=sorted(result), enabled=sorted(enabled), file=module.__file__,
         template=feature_layout.default_template_path(), native=module.core.native.available(),
         import_menu="_import_entry" in entries, object_menu=hasattr(bpy.types, "HEADRECON_MT_object"))
    show_sidebar()


def import_scan():
    with override():
        result = bpy.ops.head_recon.import_scan('EXEC_DEFAULT', True, filepath=SCAN)
    scan = bpy.context.scene.head_recon.scan_object
    if scan is None:
        fail(f"Import Face Scan: {result}")
    bpy.context.view_layer.update()
    _, area, _, _ = view3d()
    area.spaces.active.shading.type = 'SOLID'
    area.spaces.active.overlay.show_floor = False
    step("import", result=sorted(result), unit=scan.get("head_recon_unit"), dimensions=list(scan.dimensions),
         view_distance=area.spaces.active.region_3d.view_distance)


def place_points():
    with override():
        loaded = bpy.ops.head_recon.load_landmarks('EXEC_DEFAULT', True, filepath=LANDMARKS)
        stood = bpy.ops.head_recon.stand_scan_up('EXEC_DEFAULT', True)
        picked = bpy.ops.head_recon.select_point('EXEC_DEFAULT', True, name="nose_tip")
    from head_recon.blender import feature_empties
    scan = bpy.context.scene.head_recon.scan_object
    collection = feature_empties.points_collection(scan)
    visible = {}
    for obj in collection.objects:
        if obj.visible_get():
            visible[obj["head_recon_kind"]] = visible.get(obj["head_recon_kind"], 0) + 1
    active = bpy.context.view_layer.objects.active
    step("points", results=[sorted(r) for r in (loaded, stood, picked)], visible=visible,
         counts=feature_empties.counts(collection), active=active.get("head_recon_point") if active else None)


def start_fit():
    bpy.context.scene.head_recon_fit.landmark_source = 'EMPTIES'
    with override():
        result = bpy.ops.head_recon.fit_head('INVOKE_DEFAULT')
    if result != {'RUNNING_MODAL'}:
        fail(f"Fit Head did not start modal: {result} ({bpy.context.scene.head_recon_fit.message})")


def fit_running():
    return bpy.context.window_manager.head_recon_fit_job.running  # True: poll again


def check_fit():
    scene = bpy.context.scene
    options = scene.head_recon_fit
    result = options.result_object
    if result is None:
        fail(f"no result: {options.message}")
    _, area, _, _ = view3d()
    shading = area.spaces.active.shading
    scan = scene.head_recon.scan_object
    step("fit", message=options.message, is_error=options.message_is_error, result=result.name,
         vertices=len(result.data.vertices), active=bpy.context.view_layer.objects.active == result,
         selected=[o.name for o in bpy.context.selected_objects], scan_hidden=scan.hide_get(),
         colour_type=shading.color_type, show_heat_map=options.show_heat_map,
         target=options.target_object.name if options.target_object else None)


def _smile_points():
    """The smile scan's five points (FIVE_POINTS order) in world space, from its landmark file."""
    from head_recon.core import feature_layout
    from mathutils import Vector
    scan = bpy.context.scene.head_recon.scan_object
    with open(LANDMARKS2) as f:
        points = json.load(f)["points"]
    return [scan.matrix_world @ Vector(points[n]) for n in feature_layout.FIVE_POINTS]


def import_expression():
    with override():
        bpy.ops.object.select_all(action='DESELECT')
        imported = bpy.ops.head_recon.import_scan('EXEC_DEFAULT', True, filepath=SCAN2)
    step("five", imported=sorted(imported))


def face_the_view():
    """Turns the view to look at the smile scan's face from the front (the artist orbits there)."""
    from mathutils import Matrix
    bpy.context.view_layer.update()
    right_eye, left_eye, nose, right_mouth, left_mouth = _smile_points()
    across = ((left_eye - right_eye) + (left_mouth - right_mouth)).normalized()
    up = ((right_eye + left_eye) / 2 - (right_mouth + left_mouth) / 2)
    out = across.cross(up).normalized()
    up = out.cross(across).normalized()
    rotation = Matrix((across, up, out)).transposed().to_quaternion()
    _, area, _, _ = view3d()
    r3d = area.spaces.active.region_3d
    r3d.view_perspective = 'ORTHO'
    r3d.view_rotation = rotation
    r3d.view_location = nose
    r3d.view_distance = 0.3
    area.tag_redraw()


def start_clicking():
    with override():
        result = bpy.ops.head_recon.click_five_points('INVOKE_DEFAULT')
    if result != {'RUNNING_MODAL'}:
        fail(f"Click Five Points did not start: {result}")


def click(index):
    def go():
        from bpy_extras.view3d_utils import location_3d_to_region_2d
        window, area, _, region = view3d()
        xy = location_3d_to_region_2d(region, area.spaces.active.region_3d, _smile_points()[index])
        x, y = int(region.x + xy[0]), int(region.y + xy[1])
        window.event_simulate(type='MOUSEMOVE', value='NOTHING', x=x, y=y)
        window.event_simulate(type='LEFTMOUSE', value='PRESS', x=x, y=y)
        window.event_simulate(type='LEFTMOUSE', value='RELEASE', x=x, y=y)
    return go


def check_five():
    from head_recon.blender import feature_empties
    scene = bpy.context.scene
    scan = scene.head_recon.scan_object
    collection = feature_empties.points_collection(scan)
    counts = feature_empties.counts(collection) if collection is not None else {}
    with open(LANDMARKS2) as f:
        truth = json.load(f)["points"]
    errors = {}
    if collection is not None:
        placed = feature_empties.landmarks_from_empties(collection)
        errors = {n: float(sum((a - b) ** 2 for a, b in zip(placed[n], truth[n])) ** 0.5) for n in truth if n in placed}
    step("five", counts=counts, errors_mm=errors, stood_up=abs(scan.matrix_world.to_euler().x - 1.5708) > 1e-3)


def add_expression():
    options = bpy.context.scene.head_recon_fit
    options.add_to_existing = True  # the target defaults to the last result
    step("shape_key", target=options.target_object.name if options.target_object else None)
    with override():
        result = bpy.ops.head_recon.fit_head('INVOKE_DEFAULT')
    if result != {'RUNNING_MODAL'}:
        fail(f"Add Shape Key did not start modal: {result} ({options.message})")


def check_shape_key():
    options = bpy.context.scene.head_recon_fit
    target = options.target_object
    keys = target.data.shape_keys.key_blocks if target is not None and target.data.shape_keys else []
    names = [k.name for k in keys]
    if len(names) < 2:
        fail(f"no shape key: {options.message}")
    keys[-1].value = 1.0
    with override():
        bpy.ops.ed.undo_push(message="dial the shape key in")
    step("shape_key", keys=names, message=options.message, is_error=options.message_is_error,
         active_key=target.active_shape_key.name if target.active_shape_key else None)
    facts["target"] = target.name


def undo():
    with override():
        bpy.ops.ed.undo()  # the key's value
        bpy.ops.ed.undo()  # the shape-key fit
    target = bpy.data.objects.get(facts["target"])
    keys = [k.name for k in target.data.shape_keys.key_blocks] if target and target.data.shape_keys else []
    step("undo", keys=keys, result_present=target is not None)


def finish():
    with open(os.path.join(OUT, "walkthrough.json"), "w") as f:
        json.dump(facts, f, indent=1)
    say(f"wrote {OUT}")
    quit_blender()


def main():
    require_window()
    if not all((ZIP, SCAN, LANDMARKS, SCAN2, LANDMARKS2, OUT)):
        fail("give --zip, --scan, --landmarks, --scan2, --landmarks2 and --out")
    os.makedirs(OUT, exist_ok=True)
    run_steps([close_splash, install, show_tab, lambda: None, screenshot("01_installed.png"),
               import_scan, lambda: None, screenshot("02_imported.png"),
               place_points, lambda: None, screenshot("03_points.png"),
               start_fit, fit_running, check_fit, lambda: None, screenshot("04_fit.png"),
               import_expression, face_the_view, lambda: None, start_clicking, lambda: None,
               click(0), lambda: None, click(1), lambda: None, click(2), lambda: None,
               screenshot("05_clicking.png"), click(3), lambda: None, click(4), lambda: None, lambda: None,
               check_five, screenshot("06_five_points.png"),
               add_expression, fit_running, check_shape_key, lambda: None, screenshot("07_shape_key.png"),
               undo, lambda: None, screenshot("08_undo.png"),
               finish], interval=0.5)


main()
