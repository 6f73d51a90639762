"""Landmark files in and out of the empties, and undo of the feature-point operators."""

import json

import bpy
import numpy as np
import pytest

from head_recon.blender import feature_empties
from head_recon.core import feature_layout
from points_scans import placed, points_scene, scan_file, vertex_array  # noqa: F401 (fixtures)

FLOAT32 = 1e-7  # empty locations are single precision


@pytest.fixture
def layout():
    return feature_layout.layout_for()


def positions(scan, names):
    collection = feature_empties.points_collection(scan)
    empties = {o[feature_empties.POINT_PROP]: o for o in collection.objects}
    return np.array([tuple(empties[n].location) for n in names])


def write_landmarks(path, points, units=""):
    with open(path, "w") as f:
        json.dump({"format": "head_recon.landmarks", "version": 1, "units": units,
                   "points": {n: [float(c) for c in p] for n, p in points.items()}}, f)
    return str(path)


def test_place_from_a_landmark_file_puts_the_key_points_exactly(points_scene, scan_file, layout, tmp_path):
    path, _, _, truth = scan_file
    bpy.ops.head_recon.import_scan(filepath=path)
    keys = {n: truth[layout.index[n]] for n in layout.key_names}
    points_scene.head_recon.landmarks_file = write_landmarks(tmp_path / "keys.json", keys)
    assert bpy.ops.head_recon.place_feature_points() == {'FINISHED'}
    scan = points_scene.head_recon.scan_object
    np.testing.assert_allclose(positions(scan, layout.key_names), truth[layout.key], atol=FLOAT32)
    # The derived points follow from the true key points: near their true places (another face).
    derived = ~layout.key
    error = np.linalg.norm(positions(scan, layout.names)[derived] - truth[derived], axis=1)
    assert np.median(error) < 0.004


def test_json_round_trip_restores_every_point(placed, layout, tmp_path):
    saved = positions(placed, layout.names)
    path = str(tmp_path / "points.json")
    assert bpy.ops.head_recon.save_landmarks(filepath=path) == {'FINISHED'}
    with open(path) as f:
        data = json.load(f)
    assert data["format"] == "head_recon.landmarks" and len(data["points"]) == 128
    nose = next(o for o in feature_empties.points_collection(placed).objects if o.name == "nose_tip")
    nose.location.x += 0.01
    bpy.context.view_layer.update()
    assert np.abs(positions(placed, layout.names) - saved).max() > 1e-3
    assert bpy.ops.head_recon.load_landmarks(filepath=path) == {'FINISHED'}
    np.testing.assert_allclose(positions(placed, layout.names), saved, atol=FLOAT32)


def test_ibug68_round_trip(placed, layout, tmp_path):
    saved = positions(placed, layout.names)
    path = str(tmp_path / "points_ibug.json")
    assert bpy.ops.head_recon.save_landmarks(filepath=path, file_format='IBUG68') == {'FINISHED'}
    with open(path) as f:
        data = json.load(f)
    assert len(data) == 68 and all(len(p) == 3 for p in data)
    mapping = layout.template.ibug68
    np.testing.assert_allclose(data[30], saved[layout.index[mapping[30]]], atol=1e-12)
    assert mapping[30] == "nose_tip"

    assert bpy.ops.head_recon.load_landmarks(filepath=path) == {'FINISHED'}
    after = positions(placed, layout.names)
    given = [layout.index[mapping[i]] for i in range(68)]
    np.testing.assert_allclose(after[given], saved[given], atol=FLOAT32)
    # forehead_center and the ear tops are not iBUG points: estimated from template proportions.
    for name in ("forehead_center", "ear_top_left"):
        assert np.linalg.norm(after[layout.index[name]] - saved[layout.index[name]]) < 0.02


def test_landmark_file_missing_points_changes_nothing(placed, layout, tmp_path):
    before_points = positions(placed, layout.names)
    before_scan = vertex_array(placed).copy()
    objects = set(bpy.data.objects)
    keys = {n: before_points[layout.index[n]] for n in ("nose_tip", "chin")}
    path = write_landmarks(tmp_path / "two.json", keys)
    with pytest.raises(RuntimeError, match="two.json"):
        bpy.ops.head_recon.load_landmarks(filepath=path)
    bpy.context.scene.head_recon.landmarks_file = path
    with pytest.raises(RuntimeError, match="two.json"):
        bpy.ops.head_recon.place_feature_points()
    assert set(bpy.data.objects) == objects
    np.testing.assert_array_equal(positions(placed, layout.names), before_points)
    np.testing.assert_array_equal(vertex_array(placed), before_scan)


@pytest.mark.parametrize("content, message", [
    (None, "cannot open|not found|No such"),
    ("{ not json", "bad.json"),
    ('{"format": "head_recon.landmarks", "version": 1, "points": {"not_a_point": [0, 0, 0]}}', "not_a_point"),
])
def test_unreadable_landmark_file_is_reported(placed, layout, tmp_path, content, message):
    path = tmp_path / "bad.json"
    if content is not None:
        path.write_text(content)
    before = positions(placed, layout.names)
    with pytest.raises(RuntimeError, match=message):
        bpy.ops.head_recon.load_landmarks(filepath=str(path))
    np.testing.assert_array_equal(positions(placed, layout.names), before)


def test_save_without_points_is_reported(points_scene, scan_file, tmp_path):
    bpy.ops.head_recon.import_scan(filepath=scan_file[0])
    with pytest.raises(RuntimeError, match="No feature points"):
        bpy.ops.head_recon.save_landmarks(filepath=str(tmp_path / "x.json"))
    assert not (tmp_path / "x.json").exists()


@pytest.fixture
def undo_scene(addon, tmp_path):
    """The add-on with default settings, for tests that undo: cleans up by name (undo replaces every datablock)."""
    before = {kind: set(getattr(bpy.data, kind).keys()) for kind in ("objects", "meshes", "collections", "node_groups")}
    active = bpy.context.view_layer.objects.active
    active_name = active.name if active is not None else None
    for name in ("scan_object", "landmarks_file", "symmetric_eyes", "back_of_head_proportion"):
        bpy.context.scene.head_recon.property_unset(name)
    yield bpy.context.scene
    bpy.context.scene.head_recon.scan_object = None
    for kind, names in before.items():
        data = getattr(bpy.data, kind)
        for name in set(data.keys()) - names:
            data.remove(data[name])
    bpy.context.view_layer.objects.active = bpy.data.objects.get(active_name) if active_name else None


# An operator called from Python pushes its undo step only when called with undo=True
# (the third positional argument), and then only if its bl_options hold 'UNDO'.

def test_undo_removes_placed_points_and_keeps_the_scan(undo_scene, scan_file):
    bpy.ops.head_recon.import_scan(filepath=scan_file[0])
    scan_name = undo_scene.head_recon.scan_object.name
    before = vertex_array(bpy.data.objects[scan_name]).copy()
    bpy.ops.ed.undo_push(message="scan imported")
    assert bpy.ops.head_recon.place_feature_points('EXEC_DEFAULT', True) == {'FINISHED'}
    assert bpy.data.collections.get(f"{scan_name} feature points") is not None
    bpy.ops.ed.undo()
    assert bpy.data.collections.get(f"{scan_name} feature points") is None
    assert not [o for o in bpy.data.objects if feature_empties.POINT_PROP in o]
    scan = bpy.data.objects[scan_name]
    np.testing.assert_array_equal(vertex_array(scan), before)
    assert bpy.context.scene.head_recon.scan_object == scan
    bpy.ops.ed.redo()
    assert len(bpy.data.collections[f"{scan_name} feature points"].objects) == 138


def test_undo_after_moving_a_key_restores_the_driven_points(undo_scene, scan_file, layout):
    bpy.ops.ed.undo_push(message="start")
    bpy.ops.head_recon.import_scan('EXEC_DEFAULT', True, filepath=scan_file[0])
    bpy.ops.head_recon.place_feature_points('EXEC_DEFAULT', True)
    scan_name = undo_scene.head_recon.scan_object.name
    before = positions(bpy.data.objects[scan_name], layout.names)
    nose = bpy.data.objects["nose_tip"]
    nose.location.x += 0.005
    bpy.context.view_layer.update()
    bpy.ops.ed.undo_push(message="moved")
    assert np.abs(positions(bpy.data.objects[scan_name], layout.names) - before).max() > 1e-3
    bpy.ops.ed.undo()
    bpy.context.view_layer.update()
    np.testing.assert_array_equal(positions(bpy.data.objects[scan_name], layout.names), before)
    # The live follow still works on the restored data.
    bpy.data.objects["nose_tip"].location.x += 0.005
    bpy.context.view_layer.update()
    assert np.abs(positions(bpy.data.objects[scan_name], layout.names) - before).max() > 1e-3
    # Undo the placement, then the import.
    bpy.ops.ed.undo()
    assert scan_name in bpy.data.objects and bpy.data.collections.get(f"{scan_name} feature points") is None
    bpy.ops.ed.undo()
    assert scan_name not in bpy.data.objects


def test_every_points_operator_pushes_an_undo_step(addon):
    from head_recon.ui import ops_points
    for operator in ops_points.classes:
        if operator.bl_idname not in ("head_recon.frame_feature_views", "head_recon.split_front_side"):  # views only
            assert operator.bl_options >= {'REGISTER', 'UNDO'}, operator.bl_idname
