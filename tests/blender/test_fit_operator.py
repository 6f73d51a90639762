"""Fit Head inside Blender: the result object, the untouched scan, undo, and every failure path."""

import json

import bpy
import numpy as np
import pytest

from fit_scans import make_sample, scene_with_sample
from head_recon.blender import fit, scan_import, shape_keys
from head_recon.ui import ops_fit
from head_recon.core import feature_layout


@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    return make_sample(tmp_path_factory.mktemp("fit_sample"))


@pytest.fixture
def scene(addon, clean_scene, sample):
    """The registered add-on and a scene holding the imported sample scan as the scan, landmarks from the file."""
    yield from scene_with_sample(clean_scene, sample)


def mesh_arrays(obj):
    mesh = obj.data
    V = np.empty(len(mesh.vertices) * 3)
    mesh.vertices.foreach_get("co", V)
    return V.reshape(-1, 3)


def fit_ok(scene):
    assert bpy.ops.head_recon.fit_head() == {'FINISHED'}
    return scene.head_recon_fit.result_object


def test_result_has_the_template_topology_uvs_groups_and_report(scene):
    scan = scene.head_recon.scan_object
    before = mesh_arrays(scan)
    scan_mesh = scan.data
    bpy.context.view_layer.update()
    scan_name, scan_mesh_name, matrix = scan.name, scan_mesh.name, np.array(scan.matrix_world)

    obj = fit_ok(scene)

    template = feature_layout.layout_for().template
    core = fit.native.module()
    reference = core.subdivide(template.mesh, core.SubdivideOptions(levels=1)).mesh
    ref_F = np.asarray(reference.F)
    total, loop_vertex = shape_keys.face_vertex_lists(obj.data)
    assert len(obj.data.vertices) == len(reference.V)
    assert np.array_equal(total, (ref_F >= 0).sum(axis=1))
    assert np.array_equal(loop_vertex, ref_F[ref_F >= 0])
    assert obj.users_collection[0].name == f"{scan_name} result"
    assert np.allclose(np.array(obj.matrix_world), matrix, atol=1e-6)

    uv = obj.data.uv_layers.active
    assert uv is not None and len(uv.data) == len(obj.data.loops)
    UV = np.empty(len(uv.data) * 2)
    uv.data.foreach_get("uv", UV)
    assert np.allclose(UV.reshape(-1, 2), np.asarray(reference.UV)[np.asarray(reference.FUV)[ref_F >= 0]], atol=1e-6)

    names = {g.name for g in obj.vertex_groups}
    assert names == set(template.vertex_groups) | {fit.FITTED_GROUP}
    face = obj.vertex_groups["face"].index
    in_face = {v.index for v in obj.data.vertices if any(g.group == face and g.weight == 1.0 for g in v.groups)}
    assert set(int(i) for i in template.vertex_groups["face"]) <= in_face
    assert obj.data.materials[0] is not None

    report = json.loads(obj[fit.REPORT_PROP])
    assert report["topology_identical"] and report["vertices"] == len(obj.data.vertices)
    assert report["scan_unit_mm"] == 1.0  # the sample is in millimetres
    assert set(report["seconds"]) >= {"register", "fine_fit", "repair"}
    assert report["landmark_residuals"]

    # The heat map: distance 0 is blue, and it agrees with the stored distances.
    colours = np.empty(len(obj.data.vertices) * 4, dtype=np.float32)
    obj.data.color_attributes[fit.HEAT_MAP_ATTRIBUTE].data.foreach_get("color", colours)
    colours = colours.reshape(-1, 4)
    distance = np.empty(len(obj.data.vertices), dtype=np.float32)
    obj.data.attributes[fit.DISTANCE_ATTRIBUTE].data.foreach_get("value", distance)
    on_scan = distance < 0.01
    assert on_scan.sum() > 1000
    assert np.allclose(colours[on_scan, :3], [0.0, 0.0, 1.0], atol=0.03)
    fitted = obj.vertex_groups[fit.FITTED_GROUP].index
    far = distance > 2.0
    assert (colours[far & (distance >= 0), 0] >= 0.35 - 1e-6).all()  # red or grey, never blue

    # The scan object is only read.
    assert scan.data is scan_mesh and scan_mesh.name == scan_mesh_name
    assert np.array_equal(mesh_arrays(scan), before)
    assert scan.data.shape_keys is None and len(scan.vertex_groups) == 0
    assert fitted >= 0 and "successfully" not in scene.head_recon_fit.message
    assert scene.head_recon_fit.message.startswith(f"Fitted '{scan_name}'")
    assert not scene.head_recon_fit.message_is_error


def test_pin_key_points_setting_reaches_the_fit(scene):
    assert scene.head_recon_fit.pin_key_points is True  # the default
    pinned = json.loads(fit_ok(scene)[fit.REPORT_PROP])
    assert pinned["key_points_pinned"] > 0
    scene.head_recon_fit.pin_key_points = False
    free = json.loads(fit_ok(scene)[fit.REPORT_PROP])
    assert free["key_points_pinned"] == 0
    # Pinned, the given facial key points end nearer where they were placed.
    facial = [n for n in pinned["landmark_residuals"] if "ear" not in n and "jaw" not in n]
    assert sum(pinned["landmark_residuals"][n] for n in facial) < sum(free["landmark_residuals"][n] for n in facial)


def test_materials_follow_the_template_objects_faces(scene):
    layout = feature_layout.layout_for()
    template_object = scan_import.build_template_object(layout, scene.collection, name="FitTestBase")
    second = bpy.data.materials.new("FitTestSecond")
    template_object.data.materials.append(second)
    index = (np.arange(len(template_object.data.polygons)) % 2).astype(np.int32)
    template_object.data.polygons.foreach_set("material_index", index)
    scene.head_recon.template_object = template_object
    obj = fit_ok(scene)
    assert [m.name for m in obj.data.materials] == [m.name for m in template_object.data.materials]
    result_index = np.empty(len(obj.data.polygons), dtype=np.int32)
    obj.data.polygons.foreach_get("material_index", result_index)
    corners = (np.asarray(layout.template.mesh.F) >= 0).sum(axis=1)
    assert np.array_equal(result_index, np.repeat(index, corners))
    bpy.data.materials.remove(second)


def test_undo_restores_the_scene(scene):
    scan_name = scene.head_recon.scan_object.name
    before = mesh_arrays(scene.head_recon.scan_object)
    objects = set(o.name for o in bpy.data.objects)
    assert 'UNDO' in ops_fit.HEADRECON_OT_fit_head.bl_options
    bpy.ops.ed.undo_push(message="before fit")
    fit_ok(scene)
    assert f"{scan_name} head" in bpy.data.objects
    bpy.ops.ed.undo_push(message="Fit Head")  # background Blender records no step for operators run from Python
    assert bpy.ops.ed.undo() == {'FINISHED'}
    assert set(o.name for o in bpy.data.objects) == objects
    assert f"{scan_name} result" not in bpy.data.collections
    assert np.array_equal(mesh_arrays(bpy.data.objects[scan_name]), before)


def failing_fit(scene, match):
    objects = set(bpy.data.objects)
    with pytest.raises(RuntimeError, match=match):
        bpy.ops.head_recon.fit_head()
    assert set(bpy.data.objects) == objects, "a failed fit must leave the scene as it was"
    options = scene.head_recon_fit
    assert options.message_is_error
    return options.message


def test_no_scan(scene):
    scene.head_recon.scan_object = None
    assert "No scan" in failing_fit(scene, "No scan")


def test_scan_not_a_mesh(scene):
    empty = bpy.data.objects.new("NotAScan", None)
    scene.collection.objects.link(empty)
    scene.head_recon.scan_object = empty
    assert "not a mesh" in failing_fit(scene, "not a mesh")
    with pytest.raises(ValueError, match="not a mesh"):
        fit.fit_object(empty, landmarks_file="x.json")


def test_scan_with_no_extent_names_the_scan_object(scene):
    mesh = bpy.data.meshes.new("Flat")
    mesh.from_pydata([(0.1, 0.2, 0.3)] * 4, [], [(0, 1, 2), (0, 2, 3)])
    flat = bpy.data.objects.new("Flat Scan", mesh)
    scene.collection.objects.link(flat)
    scene.head_recon.scan_object = flat
    message = failing_fit(scene, "one point")
    assert "scan 'Flat Scan'" in message, message
    assert len(flat.data.vertices) == 4


def test_landmark_file_missing(scene, tmp_path):
    scene.head_recon_fit.landmarks_file = str(tmp_path / "nowhere.json")
    assert "nowhere.json" in failing_fit(scene, "not found")
    scene.head_recon_fit.landmarks_file = ""
    failing_fit(scene, "No landmark file")


def test_landmark_file_bad(scene, tmp_path):
    bad = tmp_path / "bad_landmarks.json"
    bad.write_text("{not json")
    scene.head_recon_fit.landmarks_file = str(bad)
    assert "bad_landmarks.json" in failing_fit(scene, "bad_landmarks.json")
    few = tmp_path / "few_landmarks.json"
    few.write_text(json.dumps({"format": "head_recon.landmarks", "version": 1, "units": "",
                               "points": {"nose_tip": [0.0, 0.0, 0.0]}}))
    scene.head_recon_fit.landmarks_file = str(few)
    assert "eye_outer_corner_left" in failing_fit(scene, "missing key points")


def test_no_feature_points(scene):
    scene.head_recon_fit.landmark_source = 'EMPTIES'
    assert "feature points" in failing_fit(scene, "no feature points")


def test_native_module_missing_gives_a_clear_message(scene, native):
    native.reset(module_name="_native_not_here")
    message = failing_fit(scene, "Native core not built")
    assert native.BUILD_COMMAND in message


def test_cancel_stops_the_fit_with_a_message(scene):
    request = fit.request_from_scene(scene)
    job = fit.prepare(request)
    stages = []

    def cancel_after_register(stage, fraction):
        stages.append(stage)
        if stage == "register":
            job.cancel()
        return not job.cancelled

    job._on_progress = cancel_after_register
    job.start()
    assert job.wait(120)
    assert stages[-1] == "register" and job.output is None
    assert isinstance(job.error, fit.fit_job.FitCancelled)
    objects = set(bpy.data.objects)
    with pytest.raises(fit.fit_job.FitCancelled, match="cancelled"):
        fit.finish(request, job)
    assert set(bpy.data.objects) == objects

    again = fit.prepare(request)
    again.start()
    again.cancel()
    assert again.wait(120)
    assert isinstance(again.error, fit.fit_job.FitCancelled) and again.output is None


def test_fit_from_feature_empties_is_as_good_as_from_the_file(scene, sample):
    """Empties placed from the landmark file, left as placed, give the fit the file's key
    points: the result is as close to the scan as the fit from the file itself."""
    from head_recon.blender import feature_empties
    from_file = json.loads(fit_ok(scene)["head_recon_fit_report"])
    scan = scene.head_recon.scan_object
    layout = feature_layout.layout_for()
    landmarks = feature_empties.read_landmark_file(sample[1], layout)
    feature_empties.place_feature_points(scene, scan, layout, landmarks=landmarks)
    scene.head_recon_fit.landmark_source = 'EMPTIES'
    from_empties = json.loads(fit_ok(scene)["head_recon_fit_report"])
    assert from_empties["scan_to_result"]["mean"] <= 1.1 * from_file["scan_to_result"]["mean"]
    assert from_empties["flipped_triangles"]["after"] == 0
