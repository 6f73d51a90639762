"""Add as Shape Key: a second fit onto an earlier result, topology checked first."""

import math

import bpy
import numpy as np
import pytest
from mathutils import Matrix

from fit_scans import make_sample, scene_with_sample
from head_recon.blender import fit, scan_import, shape_keys


@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    return make_sample(tmp_path_factory.mktemp("shape_key_sample"))


@pytest.fixture
def scene(addon, clean_scene, sample):
    yield from scene_with_sample(clean_scene, sample)


def positions(data):
    V = np.empty(len(data) * 3)
    data.foreach_get("co", V)
    return V.reshape(-1, 3)


def second_scan(scene, sample, name, turn_degrees):
    """Another scan object of the same file (mm, imported at real size), turned about z and moved 3 cm in the world."""
    other = scan_import.import_scan(sample[0], scene.collection)
    other.name = name
    other.matrix_world = Matrix.Translation((0.03, -0.01, 0.005)) @ Matrix.Rotation(math.radians(turn_degrees), 4, 'Z') \
        @ other.matrix_world
    bpy.context.view_layer.update()
    return other


def test_shape_key_from_a_moved_scan_aligns_to_the_basis(scene, sample):
    assert bpy.ops.head_recon.fit_head() == {'FINISHED'}
    result = scene.head_recon_fit.result_object
    basis = positions(result.data.vertices)
    other = second_scan(scene, sample, "expression_b", 25.0)

    options = scene.head_recon_fit
    options.add_to_existing, options.target_object, options.align_to_basis = True, result, True
    scene.head_recon.scan_object = other
    objects = set(bpy.data.objects)
    assert bpy.ops.head_recon.fit_head() == {'FINISHED'}
    assert set(bpy.data.objects) == objects, "a shape key adds no object"
    keys = result.data.shape_keys.key_blocks
    assert [k.name for k in keys] == ["Basis", "expression_b"]
    assert np.allclose(positions(keys["Basis"].data), basis)
    # The same surface, rigidly moved: once aligned the key is the basis (float32 precision, mm).
    assert np.abs(positions(keys["expression_b"].data) - basis).max() < 1e-3
    assert keys["expression_b"].value == 0.0
    assert "expression_b" in result[fit.SHAPE_KEY_REPORTS_PROP]

    # Without alignment the key keeps the world placement: the basis turned and moved as the scan was.
    options.align_to_basis = False
    assert bpy.ops.head_recon.fit_head() == {'FINISHED'}
    key = result.data.shape_keys.key_blocks[-1]
    assert key.name == "expression_b.001"
    move = np.array(result.matrix_world.inverted() @ other.matrix_world)  # result's frame is the first scan's
    expected = basis @ move[:3, :3].T + move[:3, 3]
    assert np.abs(positions(key.data) - expected).max() < 1e-2


def test_topology_mismatch_is_refused_and_the_target_kept(scene):
    scene.head_recon.subdivision_levels = 0
    assert bpy.ops.head_recon.fit_head() == {'FINISHED'}
    coarse = scene.head_recon_fit.result_object
    before = positions(coarse.data.vertices)
    scene.head_recon.subdivision_levels = 1
    options = scene.head_recon_fit
    options.add_to_existing, options.target_object = True, coarse
    with pytest.raises(RuntimeError, match="topology differs"):
        bpy.ops.head_recon.fit_head()
    assert coarse.data.shape_keys is None
    assert np.array_equal(positions(coarse.data.vertices), before)
    assert options.message_is_error and "topology differs" in options.message


def test_same_counts_other_faces_is_a_mismatch(scene):
    mesh = bpy.data.meshes.new("quads")
    mesh.from_pydata([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (2, 0, 0), (2, 1, 0)], [],
                     [(0, 1, 2, 3), (1, 4, 5, 2)])
    obj = bpy.data.objects.new("quads", mesh)
    scene.collection.objects.link(obj)
    V = positions(mesh.vertices)
    shape_keys.check_same_topology(obj, V, np.array([[0, 1, 2, 3], [1, 4, 5, 2]]))
    with pytest.raises(ValueError, match="other faces"):
        shape_keys.check_same_topology(obj, V, np.array([[0, 1, 2, 3], [4, 5, 2, 1]]))
    with pytest.raises(ValueError, match="topology differs"):
        shape_keys.check_same_topology(obj, V[:5], np.array([[0, 1, 2, 3]]))
    key = shape_keys.add_shape_key(obj, "moved", V + 1.0)
    assert [k.name for k in mesh.shape_keys.key_blocks] == ["Basis", "moved"]
    assert np.allclose(positions(key.data), V + 1.0)
    assert np.allclose(positions(mesh.shape_keys.key_blocks["Basis"].data), V)
