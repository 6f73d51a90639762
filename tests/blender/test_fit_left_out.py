"""Parts left out of the fit: a vertex group of the scan (hair, a cap, a collar, props) and
template groups kept as the generic. The scan object is never changed."""

import json

import bpy
import numpy as np
import pytest

from fit_scans import scene_with_sample
from head_recon.blender import fit, fit_properties
from head_recon.core import fit_job, native
from head_recon.core.errors import InputError


@pytest.fixture
def scene(addon, clean_scene, fit_sample):
    yield from scene_with_sample(clean_scene, fit_sample)


def vertices(obj):
    V = np.empty(len(obj.data.vertices) * 3)
    obj.data.vertices.foreach_get("co", V)
    return V.reshape(-1, 3)


def add_cap(scan, depth_mm=5.0):
    """Turns the top fifth of the scan (along its principal 'up', the axis from the landmarks'
    mouth to their eyes) into a 5 mm thick cap, and puts it in the vertex group "cap"; returns
    the cap's vertex ids."""
    V = vertices(scan)
    with open(bpy.context.scene.head_recon_fit.landmarks_file) as f:
        points = {k: np.array(v) for k, v in json.load(f)["points"].items()}
    mouth = 0.5 * (points["mouth_corner_left"] + points["mouth_corner_right"])
    eyes = 0.5 * (points["eye_outer_corner_left"] + points["eye_outer_corner_right"])
    up = (eyes - mouth) / np.linalg.norm(eyes - mouth)
    height = V @ up
    cap = np.flatnonzero(height > np.percentile(height, 80))
    scan.data.update()
    normals = np.empty(len(V) * 3)
    scan.data.vertices.foreach_get("normal", normals)
    normals = normals.reshape(-1, 3)
    outward = np.sign(((V[cap] - V.mean(axis=0)) * normals[cap]).sum(axis=1, keepdims=True))
    V[cap] += depth_mm * outward * normals[cap]
    scan.data.vertices.foreach_set("co", V.ravel())
    scan.data.update()
    group = scan.vertex_groups.new(name="cap")
    group.add([int(i) for i in cap], 1.0, 'REPLACE')
    return cap


def distances_to(core, points, V, F):
    surface = core.ScanSurface(np.asarray(V, dtype=np.float64), np.asarray(F, dtype=np.int32))
    return np.asarray(surface.closest_points(np.asarray(points, dtype=np.float64)).distances)


def test_a_scan_group_left_out_is_not_followed_and_the_scan_stays_as_it_was(scene):
    scan = scene.head_recon.scan_object
    cap = add_cap(scan)
    before = vertices(scan)
    core = native.module()
    F = np.array([list(p.vertices) for p in scan.data.polygons if len(p.vertices) == 3], dtype=np.int32)
    cap_faces = F[np.isin(F, cap).all(axis=1)]

    assert bpy.ops.head_recon.fit_head() == {'FINISHED'}
    followed = scene.head_recon_fit.result_object
    scene.head_recon_fit.leave_out_group = "cap"
    assert bpy.ops.head_recon.fit_head() == {'FINISHED'}
    left = scene.head_recon_fit.result_object
    assert left != followed

    report = json.loads(left[fit.REPORT_PROP])
    assert report["scan_left_out"]["group"] == "cap"
    assert report["scan_left_out"]["vertices"] == len(cap)
    assert "scan_left_out" not in json.loads(followed[fit.REPORT_PROP])
    # The result's vertices under the cap: on it when it is fitted, about its thickness
    # below it when it is left out.
    near = distances_to(core, vertices(followed), vertices(scan), cap_faces) < 3.0
    assert near.sum() > 50
    on_cap = distances_to(core, vertices(followed)[near], vertices(scan), cap_faces)
    under = distances_to(core, vertices(left)[near], vertices(scan), cap_faces)
    print("cap: followed %.2f mm, left out %.2f mm (median)" % (np.median(on_cap), np.median(under)))
    assert np.median(on_cap) < 1.0
    assert np.median(under) > 3.0
    # The scan object: the same vertices, the group still there.
    assert np.array_equal(vertices(scan), before)
    assert "cap" in scan.vertex_groups


def test_an_unknown_group_is_named_and_nothing_is_added(scene):
    scene.head_recon.scan_object.vertex_groups.new(name="hair")
    scene.head_recon_fit.leave_out_group = "collar"
    objects = set(bpy.data.objects)
    with pytest.raises(RuntimeError, match="no vertex group 'collar'"):
        bpy.ops.head_recon.fit_head()
    assert "'hair'" in scene.head_recon_fit.message and scene.head_recon_fit.message_is_error
    assert set(bpy.data.objects) == objects


def test_a_scan_left_out_whole_is_refused(scene):
    scan = scene.head_recon.scan_object
    group = scan.vertex_groups.new(name="all")
    group.add(list(range(len(scan.data.vertices))), 1.0, 'REPLACE')
    with pytest.raises(InputError, match="nothing is left to fit"):
        fit.fit_object(scan, landmarks_file=scene.head_recon_fit.landmarks_file, leave_out_group="all")


def test_the_mask_takes_weights_of_a_half_and_more():
    mesh = bpy.data.meshes.new("MaskTest")
    mesh.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0)], [], [(0, 1, 3), (0, 3, 2)])
    obj = bpy.data.objects.new("MaskTest", mesh)
    group = obj.vertex_groups.new(name="g")
    group.add([0], 1.0, 'REPLACE')
    group.add([1], 0.5, 'REPLACE')
    group.add([2], 0.49, 'REPLACE')
    assert fit.left_out_mask(obj, "g").tolist() == [True, True, False, False]
    bpy.data.objects.remove(obj)
    bpy.data.meshes.remove(mesh)


def in_fitted_group(obj, names):
    """How many of the result's vertices in the template groups `names` are also in its fitted_to_scan group."""
    fitted, wanted = obj.vertex_groups[fit.FITTED_GROUP].index, {obj.vertex_groups[n].index for n in names}
    return sum(1 for v in obj.data.vertices
               if any(g.group == fitted for g in v.groups) and any(g.group in wanted for g in v.groups))


def test_keep_as_generic_reaches_the_native_fit(scene):
    options = scene.head_recon_fit
    names = {item[0] for item in fit_properties.keep_generic_items(options, bpy.context)}
    assert names == {"ears", "neck", "scalp"}  # the generic's groups that are neither inside nor facial
    assert fit_properties.keep_generic_items(options, bpy.context) is fit_properties.keep_generic_items(
        options, bpy.context)  # the same strings every time, as Blender needs
    fitted = fit_ok(scene)
    options.keep_generic = {"scalp", "neck"}
    settings = fit_properties.fit_settings(scene)
    assert settings.keep_generic == ("neck", "scalp")
    assert list(settings.options().inherit_groups) == ["neck", "scalp"]
    kept = fit_ok(scene)
    report = json.loads(kept[fit.REPORT_PROP])
    assert report["topology_identical"] and report["kept_generic"] == ["neck", "scalp"]
    # Fitted where the scan has surface by default; kept as the generic when asked.
    assert in_fitted_group(fitted, ["scalp", "neck"]) > 100
    assert in_fitted_group(kept, ["scalp", "neck"]) == 0
    # A group the template does not have is named before any work, with the ones it has.
    objects = set(bpy.data.objects)
    with pytest.raises(InputError, match="'beard'.*it has: ears, neck, scalp"):
        fit.fit_object(scene.head_recon.scan_object, landmarks_file=options.landmarks_file, keep_generic="beard")
    assert set(bpy.data.objects) == objects
    assert fit_job.FitSettings().options().inherit_groups == []


def test_a_group_with_nothing_in_it_is_named(scene):
    scan = scene.head_recon.scan_object
    group = scan.vertex_groups.new(name="faint")
    group.add([0, 1, 2], 0.2, 'REPLACE')
    with pytest.raises(InputError, match="'faint'.*no vertex of weight 0.5"):
        fit.fit_object(scan, landmarks_file=scene.head_recon_fit.landmarks_file, leave_out_group="faint")


def fit_ok(scene):
    assert bpy.ops.head_recon.fit_head() == {'FINISHED'}
    return scene.head_recon_fit.result_object
