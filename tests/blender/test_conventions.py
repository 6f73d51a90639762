"""Blender's conventions: menus, a scan at real size, the result shown, shape-key targets, deleted scans, pins, and
messages that say what kind they are."""

import json

import bpy
import numpy as np
import pytest

from fit_scans import make_sample, scene_with_sample
from head_recon.blender import feature_empties, fit, fit_properties, pins, scan_import, viewport
from head_recon.core import feature_layout, fit_job, report_format, scan_units
from head_recon.core.errors import InputError
from head_recon.ui import menus, ops_fit


@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    return make_sample(tmp_path_factory.mktemp("conventions_sample"))


@pytest.fixture
def scene(addon, clean_scene, sample):
    yield from scene_with_sample(clean_scene, sample)


def test_operators_are_in_blenders_menus(addon):
    """F3 (menu search) finds what is in a menu: File > Import > Face Scan and Object > Head Recon."""
    imports = bpy.types.TOPBAR_MT_file_import._dyn_ui_initialize()
    objects = bpy.types.VIEW3D_MT_object._dyn_ui_initialize()
    assert menus._import_entry in imports and menus._object_entry in objects
    assert hasattr(bpy.types, "HEADRECON_MT_object")
    source = open(menus.__file__).read()
    for operator in ("import_scan", "place_feature_points", "load_landmarks", "save_landmarks", "stand_scan_up",
                     "fit_head", "add_generic_head", "split_front_side"):
        assert f'"head_recon.{operator}"' in source, operator
    addon.unregister()
    try:
        assert menus._import_entry not in bpy.types.TOPBAR_MT_file_import._dyn_ui_initialize()
    finally:
        addon.register()


@pytest.mark.parametrize("extent, unit", [(0.22, "m"), (1.2, "m"), (22.0, "cm"), (220.0, "mm"), (900.0, "mm")])
def test_scan_unit_is_told_from_its_size(extent, unit):
    V = np.array([[0.0, 0.0, 0.0], [extent, extent / 2, extent / 3]])
    assert scan_units.guess_unit(V) == unit
    with pytest.raises(InputError):
        scan_units.guess_unit(np.empty((0, 3)))
    with pytest.raises(InputError, match="one of m, cm, mm"):
        scan_units.metres_per_unit("inch")


def test_a_millimetre_scan_imports_at_real_size(scene, sample):
    scan = scene.head_recon.scan_object  # the sample is in mm
    bpy.context.view_layer.update()
    assert scan["head_recon_unit"] == "mm"
    assert 0.15 < max(scan.dimensions) < 0.4  # metres: a head
    metres = scan_import.import_scan(sample[0], scene.collection, unit="m")
    assert tuple(metres.scale) == (1.0, 1.0, 1.0)


def test_the_result_is_shown_selected_and_the_target_defaults_to_it(scene):
    options = scene.head_recon_fit
    assert bpy.ops.head_recon.fit_head() == {'FINISHED'}
    result = options.result_object
    scan = scene.head_recon.scan_object
    assert bpy.context.view_layer.objects.active == result and result.select_get() and not scan.select_get()
    assert scan.hide_get() and options.scan_display == 'HIDE'
    assert options.show_heat_map and viewport.heat_map_shown()
    assert all(space.shading.color_type == 'VERTEX' for _, space in viewport.view3d_spaces())
    options.show_heat_map = False
    assert not viewport.heat_map_shown()
    assert options.target_object == result  # the next expression goes onto the last result
    report = json.loads(result[fit.REPORT_PROP])
    assert report["heat_map_max_mm"] == options.heat_map_max_mm
    assert pins.legend_max_mm(result) == options.heat_map_max_mm
    # The shape-key picker lists results only.
    assert not fit_properties.is_result(None, scan) and fit_properties.is_result(None, result)
    options.target_object = None
    options.add_to_existing = True
    assert options.target_object == result


def test_a_deleted_scan_is_refused_and_its_points_removed(scene):
    settings = scene.head_recon
    scan = settings.scan_object
    collection = feature_empties.place_feature_points(scene, scan, feature_layout.layout_for())
    name = collection.name
    for obj in list(bpy.context.view_layer.objects):
        obj.select_set(obj == scan)
    bpy.context.view_layer.objects.active = scan
    assert bpy.ops.object.delete() == {'FINISHED'}
    assert feature_empties.deleted_scan_collections() == [collection]
    with pytest.raises(RuntimeError, match="no longer in the scene"):
        bpy.ops.head_recon.fit_head()
    assert feature_empties.remove_deleted_scans() == 1
    assert name not in bpy.data.collections and settings.scan_object is None
    assert not [o for o in bpy.data.objects if feature_empties.POINT_PROP in o]


def test_derived_points_hidden_until_asked_and_the_key_list_selects(scene):
    scan = scene.head_recon.scan_object
    scene.head_recon.landmarks_file = scene.head_recon_fit.landmarks_file
    assert bpy.ops.head_recon.place_feature_points() == {'FINISHED'}
    collection = feature_empties.points_collection(scan)
    def visible(kind):
        return sum(1 for o in collection.objects if o.get(feature_empties.KIND_PROP) == kind and o.visible_get())
    assert (visible("key"), visible("derived"), visible("back")) == (20, 0, 0)
    scene.head_recon.show_derived_points = True
    assert (visible("derived"), visible("back")) == (108, 10)
    scene.head_recon.show_derived_points = False
    assert bpy.ops.head_recon.select_point(name="mouth_corner_left") == {'FINISHED'}
    active = bpy.context.view_layer.objects.active
    assert active[feature_empties.POINT_PROP] == "mouth_corner_left" and active.select_get()
    assert [o for o in bpy.context.selected_objects] == [active]
    # The sample file lacks the ear tops: they are placed by estimate, and left to the fit unless moved.
    assert feature_empties.estimated_points(collection) == ["ear_top_left", "ear_top_right"]
    landmarks = feature_empties.landmarks_from_empties(collection)
    assert "ear_top_left" not in landmarks and "nose_tip" in landmarks
    # Pins are sized in pixels and coloured by region.
    assert pins.colour_of("eye_outer_corner_left") != pins.colour_of("mouth_corner_left")
    assert pins.short_label("eye_outer_corner_left") == "eye out L"


def test_an_error_naming_a_landmark_selects_it(scene):
    scan = scene.head_recon.scan_object
    feature_empties.place_feature_points(scene, scan, feature_layout.layout_for())
    assert ops_fit.select_named_point(bpy.context, "Landmark 'nose_tip' lies off the scan") == "nose_tip"
    assert bpy.context.view_layer.objects.active[feature_empties.POINT_PROP] == "nose_tip"
    assert ops_fit.select_named_point(bpy.context, "Nothing about a point") is None


def test_cancel_is_information_and_old_errors_are_cleared(scene):
    options = scene.head_recon_fit
    request = fit.request_from_scene(scene)
    job = fit.prepare(request)
    job.cancel()
    job.run()
    assert isinstance(job.error, fit_job.FitCancelled)
    operator_class = ops_fit.HEADRECON_OT_fit_head
    messages = []

    class Stand:  # the operator's _finish with its report recorded
        _request, _job = request, job

        def report(self, kind, text):
            messages.append((kind, text))

    assert operator_class._finish(Stand(), bpy.context) == {'CANCELLED'}
    assert messages == [({'INFO'}, "Fit cancelled before it started.")]
    assert not options.message_is_error and options.message.startswith("Fit cancelled")
    options.message, options.message_is_error = "An old error", True
    bpy.context.view_layer.objects.active = scene.head_recon.scan_object
    assert bpy.ops.head_recon.use_active_scan() == {'FINISHED'}
    assert options.message == "" and not options.message_is_error


def test_reports_count_points_as_the_panel_does(scene):
    scan = scene.head_recon.scan_object
    collection = feature_empties.place_feature_points(scene, scan, feature_layout.layout_for())
    assert feature_empties.count_text(collection) == "138 feature points (20 key, 108 derived, 10 back of head)"
    assert sum(feature_empties.counts(collection).values()) == len(collection.objects) == 138


def test_quality_warnings_cover_shape_key_reports(scene, sample):
    """A shape-key fit's own report is the one the panel shows for its key (with its own warnings)."""
    assert bpy.ops.head_recon.fit_head() == {'FINISHED'}
    result = scene.head_recon_fit.result_object
    reports = {"smile": {"scan_to_result": {"mean": 0.1, "p95": 0.4, "max": 2.0},
                         "flipped_triangles": {"after": 85, "before_repair": 90}, "scan_unit_mm": 1.0}}
    result.shape_key_add(name="Basis")
    result.shape_key_add(name="smile")
    result[fit.SHAPE_KEY_REPORTS_PROP] = json.dumps(reports)
    result.active_shape_key_index = 1
    from head_recon.ui.panel import shown_report
    obj, report, title = shown_report(bpy.context)
    assert obj == result and "smile" in title
    assert report_format.warnings(report, 1.0) == ["85 flipped triangles left after repair"]


def five_point_files(sample, directory):
    """The sample's five points (eye outer corners, nose tip, mouth corners) as a named file, as a list (subject's
    right first, MeshMonk's order) and as a list the other way round; and all its points by name."""
    with open(sample[1]) as f:
        truth = json.load(f)["points"]
    five = feature_layout.FIVE_POINTS
    named = directory / "five.json"
    named.write_text(json.dumps({"format": "head_recon.landmarks", "version": 1, "units": "mm",
                                 "points": {n: truth[n] for n in five}}))
    listed = directory / "five.txt"
    listed.write_text("\n".join(" ".join(str(c) for c in truth[n]) for n in five) + "\n")
    flipped = directory / "five_flipped.json"
    flipped.write_text(json.dumps([truth[n] for n in (five[1], five[0], five[2], five[4], five[3])]))
    return [str(named), str(listed), str(flipped)], truth


def test_five_points_stand_the_scan_up_and_place_the_rest(scene, sample, tmp_path):
    """A head in an unknown pose, five points: the scan is stood up from them, the other key points estimated and
    snapped onto the scan near where they are, and the fit from them is as good as from all."""
    files, truth = five_point_files(sample, tmp_path)
    scan = scene.head_recon.scan_object
    placed = []
    for path in files:
        scan.matrix_world = scan_import.Matrix.Rotation(1.5707963267948966, 4, 'X') @ scan_import.Matrix.Scale(0.001, 4)
        before = np.array(scan.matrix_world)
        assert bpy.ops.head_recon.load_landmarks(filepath=path) == {'FINISHED'}
        assert not np.allclose(np.array(scan.matrix_world), before), "the scan was not stood up"
        collection = feature_empties.points_collection(scan)
        points = feature_empties.landmarks_from_empties(collection)
        assert len(feature_empties.estimated_points(collection)) == 15
        # The ear tops (and any other estimate with no scan under it) are left to the fit.
        assert 16 <= len(points) <= 18 and "ear_top_left" not in points and "nasion" in points, sorted(points)
        placed.append(points)
    for other in placed[1:]:  # the same points whichever file and order
        assert max(np.linalg.norm(np.subtract(other[n], placed[0][n])) for n in other) < 1e-3
    errors = [np.linalg.norm(np.subtract(placed[0][n], truth[n])) for n in truth if n in placed[0]]
    assert np.median(errors) < 3.0 and max(errors) < 12.0, errors  # mm
    scene.head_recon_fit.landmark_source = 'EMPTIES'
    assert bpy.ops.head_recon.fit_head() == {'FINISHED'}
    report = json.loads(scene.head_recon_fit.result_object[fit.REPORT_PROP])
    assert report["scan_to_result"]["mean"] < 0.3 and report["scan_to_result"]["p95"] < 1.0, report["scan_to_result"]


def test_too_few_points_say_what_is_needed(scene, tmp_path):
    two = tmp_path / "two.json"
    two.write_text(json.dumps({"format": "head_recon.landmarks", "version": 1, "units": "mm",
                               "points": {"nose_tip": [0, 0, 0], "chin": [0, -60, 0]}}))
    with pytest.raises(RuntimeError, match="key points|registration landmarks"):
        bpy.ops.head_recon.load_landmarks(filepath=str(two))
