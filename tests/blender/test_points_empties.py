"""Feature points as empties: placing, the live follow, snapping, symmetric eyes, the back-of-head slider.

Empty locations are stored in single precision, so positions read back from them agree
with double-precision computations to about 1e-7 of the head's size (FLOAT32 below).
"""

import bpy
import numpy as np
import pytest

import head_recon
from head_recon.blender import feature_empties
from head_recon.core import feature_layout
from points_scans import placed, points_scene, scan_file, vertex_array  # noqa: F401 (fixtures)


@pytest.fixture
def layout():
    return feature_layout.layout_for()


FLOAT32 = 1e-7


def positions(scan, names):
    collection = feature_empties.points_collection(scan)
    empties = {o[feature_empties.POINT_PROP]: o for o in collection.objects}
    return np.array([tuple(empties[n].location) for n in names])


def empty(scan, name):
    collection = feature_empties.points_collection(scan)
    return next(o for o in collection.objects if o[feature_empties.POINT_PROP] == name)


def surface(scan):
    native = head_recon.core.native.module()
    V = vertex_array(scan)
    F = np.array([p.vertices[:] for p in scan.data.polygons], dtype=np.int32)
    return native.ScanSurface(V, F)


def test_place_creates_every_point_named_and_shaped_by_kind(placed, layout):
    collection = feature_empties.points_collection(placed)
    assert collection.name == f"{placed.name} feature points"
    assert collection.name in bpy.context.scene.collection.children
    kinds = {o[feature_empties.POINT_PROP]: o[feature_empties.KIND_PROP] for o in collection.objects}
    assert len(kinds) == 128 + 10
    assert {n for n, k in kinds.items() if k == "key"} == set(layout.key_names)
    assert {n for n, k in kinds.items() if k == "back"} == set(layout.back_names)
    assert sum(k == "derived" for k in kinds.values()) == 108
    key, derived = empty(placed, "nose_tip"), empty(placed, "philtrum" if "philtrum" in layout.index else
                                                    next(n for n in layout.names if not layout.key[layout.index[n]]))
    assert key.name == "nose_tip"
    assert key.empty_display_type != derived.empty_display_type
    assert key.empty_display_size > derived.empty_display_size
    assert tuple(key.color) != tuple(derived.color)
    assert all(o.parent == placed for o in collection.objects)


def test_first_guess_lands_on_the_scan_near_the_true_points(placed, layout, scan_file):
    truth = scan_file[3]
    P = positions(placed, layout.names)
    key = layout.key
    error = np.linalg.norm(P - truth, axis=1)
    # A guess from the bounds, aligned to the scan's points: the scan is of another face
    # (stretched 4 % wide, 2 % short, a fuller nose), so no similarity puts every key point
    # on its true place; within 4 mm (median) and 10 mm (front key points) of it. The
    # bounds alone are 25 mm off.
    front_keys = [i for i, n in enumerate(layout.names) if key[i] and layout.view[n] == feature_layout.FRONT]
    assert np.median(error[key]) < 0.004
    assert error[front_keys].max() < 0.010
    # Each one is on the scan wherever the scan has surface along its front view line (the
    # grid scan has holes where the depth jumps, at the inner eye corners and the silhouette).
    scan = surface(placed)
    seen = scan.cast_rays(P[front_keys] + [0.0, 0.0, 1.0], np.tile([0.0, 0.0, -1.0], (len(front_keys), 1))).hit
    assert seen.sum() >= len(front_keys) - 4
    assert scan.closest_points(P[front_keys][seen]).distances.max() < 1e-5


def test_place_never_touches_the_scan(points_scene, scan_file):
    bpy.ops.head_recon.import_scan(filepath=scan_file[0])
    scan = points_scene.head_recon.scan_object
    before, matrix = vertex_array(scan).copy(), scan.matrix_world.copy()
    bpy.ops.head_recon.place_feature_points()
    bpy.ops.head_recon.place_feature_points()  # again: replaces the empties
    assert len(feature_empties.points_collection(scan).objects) == 138
    assert np.array_equal(vertex_array(scan), before)
    assert scan.matrix_world == matrix and len(scan.data.polygons) == len(scan_file[2])


def test_place_without_a_scan_or_with_a_non_mesh_is_reported(points_scene):
    with pytest.raises(RuntimeError, match="No scan picked"):
        bpy.ops.head_recon.place_feature_points()
    bpy.ops.object.empty_add()
    points_scene.head_recon.scan_object = bpy.context.active_object
    objects = set(bpy.data.objects)
    with pytest.raises(RuntimeError, match="is not a mesh"):
        bpy.ops.head_recon.place_feature_points()
    assert set(bpy.data.objects) == objects


def test_moving_a_key_empty_moves_the_points_it_drives_by_eq_3_2(placed, layout):
    before = positions(placed, layout.names)
    nose = empty(placed, "nose_tip")
    nose.location.x += 0.004
    nose.location.y -= 0.003
    bpy.context.view_layer.update()
    after = positions(placed, layout.names)

    # The key empty itself stayed where it was put in the front view and snapped onto the scan.
    expected_xy = before[layout.index["nose_tip"], :2] + [0.004, -0.003]
    np.testing.assert_allclose(after[layout.index["nose_tip"], :2], expected_xy, atol=FLOAT32)
    assert surface(placed).closest_points(after[[layout.index["nose_tip"]]]).distances[0] < 1e-5

    # Driven non-key points: eq. 3.2 from the new key points, then snapped along their view.
    native = head_recon.core.native.module()
    driven = layout.driven_by(["nose_tip"])
    assert driven
    keys = {n: after[layout.index[n]] for n in layout.key_names}
    similarity = layout.registration(keys)
    generic = similarity.apply(np.array(list(keys.values())))
    expected = similarity.inverse().apply(
        native.derive_feature_points(layout.template, native.Landmarks(points=dict(zip(keys, generic)))))
    for name in driven:
        i = layout.index[name]
        if layout.view[name] == feature_layout.FRONT:  # the scan is in the view frame: x, y kept, z snapped
            np.testing.assert_allclose(after[i, :2], expected[i, :2], atol=FLOAT32, err_msg=name)
        assert np.linalg.norm(after[i] - before[i]) > 1e-5, name

    # The points it does not drive stayed put (key points other than the nose included).
    still = [layout.index[n] for n in layout.names if n not in driven and n != "nose_tip"]
    np.testing.assert_allclose(after[still], before[still], atol=1e-12)


def test_a_derived_empty_moved_by_hand_snaps_and_stays(placed, layout):
    name = next(n for n in layout.names if not layout.key[layout.index[n]] and layout.view[n] == feature_layout.FRONT
                and "lip" not in n)
    point = empty(placed, name)
    point.location.x += 0.002
    point.location.z += 0.05  # off the surface, towards the viewer
    bpy.context.view_layer.update()
    p = np.array(point.location)
    assert surface(placed).closest_points(p[None]).distances[0] < 1e-5
    others = positions(placed, layout.key_names)
    point_before = p.copy()
    bpy.context.view_layer.update()
    np.testing.assert_array_equal(np.array(point.location), point_before)
    np.testing.assert_array_equal(positions(placed, layout.key_names), others)
    # The fit gets it as placed, beside the key points; once a key point that drives it
    # moves, it is derived again and left to the fit.
    landmarks = feature_empties.landmarks_from_empties(bpy.context.scene)
    assert sorted(landmarks) == sorted(layout.key_names + [name])
    np.testing.assert_allclose(landmarks[name], point_before)
    driver = next(k for k in layout.key_names if name in layout.driven_by([k]))
    empty(placed, driver).location.x += 0.001
    bpy.context.view_layer.update()
    assert sorted(feature_empties.landmarks_from_empties(bpy.context.scene)) == sorted(layout.key_names)


def _mirror_check(placed, layout, symmetric):
    bpy.context.scene.head_recon.symmetric_eyes = symmetric
    partner_before = positions(placed, ["eye_outer_corner_right"])[0]
    corner = empty(placed, "eye_outer_corner_left")
    corner.location.x += 0.003
    corner.location.y += 0.002
    bpy.context.view_layer.update()
    P = positions(placed, layout.names)
    return P, partner_before


def test_symmetric_eyes_mirror_the_other_eye(placed, layout):
    P, partner_before = _mirror_check(placed, layout, symmetric=True)
    to_generic = layout.registration(dict(zip(layout.names, P)))
    g = to_generic.apply(P)
    left, right = g[layout.index["eye_outer_corner_left"]], g[layout.index["eye_outer_corner_right"]]
    # Reflected across the face's midplane (x = 0 in generic space), then snapped along the
    # front view (depth only): the front-view coordinates mirror.
    assert abs(left[0] + right[0]) < 5e-4 and abs(left[1] - right[1]) < 5e-4
    assert np.linalg.norm(P[layout.index["eye_outer_corner_right"]] - partner_before) > 1e-3


def test_without_symmetric_eyes_the_other_eye_stays(placed, layout):
    P, partner_before = _mirror_check(placed, layout, symmetric=False)
    np.testing.assert_allclose(P[layout.index["eye_outer_corner_right"]], partner_before, atol=1e-12)


def test_back_of_head_slider_scales_the_back_points_about_the_reference(placed, layout):
    settings = bpy.context.scene.head_recon
    P = positions(placed, layout.names)
    to_generic = layout.registration(dict(zip(layout.names, P)))
    reference = to_generic.apply(P[[layout.index["forehead_center"]]])[0]
    template_reference = layout.positions[layout.index["forehead_center"]]
    template_back = np.array([b.position for b in layout.template.back_points])

    def offsets(proportion):
        settings.back_of_head_proportion = proportion
        back = to_generic.apply(positions(placed, layout.back_names))
        return back[:, 1:] - reference[1:]  # side view (y, z)

    zero, one, half = offsets(0.0), offsets(1.0), offsets(0.5)
    # Proportion 0 keeps the generic's back shape around the reference.
    np.testing.assert_allclose(zero, template_back[:, 1:] - template_reference[1:], atol=FLOAT32)
    # Proportion 1 scales it by one ratio s for every back point; 0.5 by 1 + (s - 1) / 2.
    ratios = np.linalg.norm(one, axis=1) / np.linalg.norm(zero, axis=1)
    assert np.ptp(ratios) < 1e-6 and abs(ratios[0] - 1) > 1e-3
    np.testing.assert_allclose(np.linalg.norm(half, axis=1) / np.linalg.norm(zero, axis=1),
                               1 + 0.5 * (ratios[0] - 1), atol=1e-6)


def test_landmarks_from_empties_are_in_the_scan_frame(placed, layout):
    key = feature_empties.landmarks_from_empties(bpy.context.scene)
    assert sorted(key) == sorted(layout.key_names)
    everything = feature_empties.landmarks_from_empties(feature_empties.points_collection(placed), include_derived=True)
    assert len(everything) == 128
    # Moving the scan object moves its empties with it; the scan-frame positions stay.
    placed.location = (1.0, 2.0, 3.0)
    placed.rotation_euler = (0.3, 0.2, 0.1)
    bpy.context.view_layer.update()
    assert feature_empties.landmarks_from_empties(bpy.context.scene) == key
    world = empty(placed, "nose_tip").matrix_world.translation
    np.testing.assert_allclose(placed.matrix_world.inverted() @ world, key["nose_tip"], atol=1e-6)


def test_landmarks_from_empties_without_points_is_an_error(points_scene):
    with pytest.raises(head_recon.core.InputError, match="No scan picked"):
        feature_empties.landmarks_from_empties(points_scene)
    bpy.ops.mesh.primitive_ico_sphere_add()
    points_scene.head_recon.scan_object = bpy.context.active_object
    with pytest.raises(head_recon.core.InputError, match="no feature points"):
        feature_empties.landmarks_from_empties(points_scene)


def test_surface_cache_follows_an_edited_scan(placed, layout):
    first = feature_empties.scan_surface(placed)
    assert feature_empties.scan_surface(placed) is first
    placed.data.vertices.add(1)  # the mesh changed: a new surface
    assert feature_empties.scan_surface(placed) is not first


def test_stand_scan_up_turns_the_object_so_the_face_looks_to_the_front(points_scene, scan_file, layout, tmp_path):
    path, V, _, truth = scan_file
    bpy.ops.head_recon.import_scan(filepath=path)
    scan = points_scene.head_recon.scan_object
    scan.rotation_euler = (0.4, -1.1, 2.0)
    scan.location = (3.0, -2.0, 1.0)
    scan.scale = (1000.0, 1000.0, 1000.0)
    # A scan in another pose: feature points from the true key points in the scan's frame.
    collection = feature_empties.place_feature_points(
        points_scene, scan, layout, {n: truth[layout.index[n]] for n in layout.key_names})
    with pytest.raises(RuntimeError, match="Place or load"):
        points_scene.head_recon.scan_object = bpy.data.objects.new("other", bpy.data.meshes.new("other"))
        bpy.context.scene.collection.objects.link(points_scene.head_recon.scan_object)
        bpy.ops.head_recon.stand_scan_up()
    points_scene.head_recon.scan_object = scan
    before = vertex_array(scan).copy()
    assert bpy.ops.head_recon.stand_scan_up() == {'FINISHED'}
    bpy.context.view_layer.update()
    # The face looks to -y (Blender's front view), z up, at the template's size: the key
    # empties' world positions are the generic's key points stood up (another face: mm off).
    key_world = np.array([tuple(o.matrix_world.translation) for o in collection.objects
                          if o.get(feature_empties.KIND_PROP) == "key"])
    names = [o[feature_empties.POINT_PROP] for o in collection.objects if o.get(feature_empties.KIND_PROP) == "key"]
    template_world = layout.positions[[layout.index[n] for n in names]] @ feature_empties.VIEW_TO_WORLD.T
    assert np.median(np.linalg.norm(key_world - template_world, axis=1)) < 0.01
    front = np.array(scan.matrix_world.to_3x3().normalized()) @ [0.0, 0.0, 1.0]
    assert front @ [0.0, -1.0, 0.0] > 0.99
    np.testing.assert_array_equal(vertex_array(scan), before)


def test_place_on_a_point_cloud_snaps_onto_its_reconstruction(points_scene, scan_file, tmp_path, layout):
    from points_scans import write_mesh
    V = scan_file[1]
    bpy.ops.head_recon.import_scan(filepath=write_mesh(tmp_path / "cloud.ply", V))
    cloud = points_scene.head_recon.scan_object
    assert len(cloud.data.polygons) == 0
    assert bpy.ops.head_recon.place_feature_points() == {'FINISHED'}
    P = positions(cloud, layout.key_names)
    front = [i for i, n in enumerate(layout.key_names) if layout.view[n] == feature_layout.FRONT]
    # The key points of the front lie on the surface through the points: within 2 mm of a
    # scan point (the grid spacing), and the first guess is near the truth.
    nearest = np.sqrt(((P[front][:, None, :] - V[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
    assert np.median(nearest) < 0.002
    truth = scan_file[3][layout.key]
    assert np.median(np.linalg.norm(P - truth, axis=1)) < 0.004
