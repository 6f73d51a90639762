"""bpy mesh <-> NumPy arrays: exact round trips, n-gon triangulation, world space, bad input."""

import bpy
import numpy as np
import pytest

from head_recon.blender import arrays_to_mesh, mesh_to_arrays, new_object
from head_recon.core.errors import InputError


def to_object(clean_scene, name, V, F, **kwargs):
    obj = new_object(name, arrays_to_mesh(name, V, F, **kwargs), clean_scene.collection)
    return obj


def test_cube_round_trips_exactly(clean_scene):
    bpy.ops.mesh.primitive_cube_add(size=2.0)
    cube = bpy.context.active_object
    V, F = mesh_to_arrays(cube)
    assert V.dtype == np.float64 and V.shape == (8, 3)
    assert F.dtype == np.int32 and F.shape == (6, 4) and (F >= 0).all()
    assert set(np.unique(np.abs(V))) == {1.0}
    V2, F2 = mesh_to_arrays(to_object(clean_scene, "CubeCopy", V, F))
    np.testing.assert_array_equal(V2, V)
    np.testing.assert_array_equal(F2, F)


def test_mixed_triangles_and_quads_round_trip_with_padding(clean_scene):
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0.5, 0]], dtype=np.float64)
    F = np.array([[0, 1, 2, 3], [1, 4, 2, -1]], dtype=np.int32)
    obj = to_object(clean_scene, "Mixed", V, F)
    assert [p.loop_total for p in obj.data.polygons] == [4, 3]
    assert len(obj.data.edges) == 6
    V2, F2 = mesh_to_arrays(obj)
    np.testing.assert_array_equal(V2, V)
    np.testing.assert_array_equal(F2, F)


def test_all_triangle_mesh_gives_three_columns(clean_scene):
    bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=2)
    V, F = mesh_to_arrays(bpy.context.active_object)
    assert F.shape == (80, 3) and V.shape == (42, 3)


def test_ngons_become_triangles_in_place(clean_scene):
    # A quad, an octagon (6 triangles), then a triangle.
    ring = [[np.cos(a), np.sin(a), 0.0] for a in np.linspace(0, 2 * np.pi, 8, endpoint=False)]
    V = np.array(ring + [[3, 0, 0], [4, 0, 0], [4, 1, 0], [3, 1, 0], [5, 0, 0]], dtype=np.float64)
    mesh = bpy.data.meshes.new("Ngon")
    mesh.from_pydata(V.tolist(), [], [[8, 9, 10, 11], list(range(8)), [9, 12, 10]])
    obj = new_object("Ngon", mesh, clean_scene.collection)
    _, F = mesh_to_arrays(obj)
    assert F.shape == (1 + 6 + 1, 4)
    np.testing.assert_array_equal(F[0], [8, 9, 10, 11])
    np.testing.assert_array_equal(F[7], [9, 12, 10, -1])
    octagon = F[1:7]
    assert (octagon[:, 3] == -1).all()
    assert set(octagon[:, :3].ravel()) == set(range(8))
    # The triangles tile the octagon: their areas add up to its area.
    a, b, c = (V[octagon[:, k]] for k in range(3))
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1).sum()
    np.testing.assert_allclose(area, 0.5 * 8 * np.sin(2 * np.pi / 8), rtol=1e-6)


def test_world_space_applies_the_object_transform(clean_scene):
    bpy.ops.mesh.primitive_cube_add(size=2.0, location=(5.0, 0.0, -1.0), rotation=(0.0, 0.0, np.pi / 4))
    cube = bpy.context.active_object
    cube.scale = (2.0, 2.0, 2.0)
    bpy.context.view_layer.update()
    local, _ = mesh_to_arrays(cube)
    world, _ = mesh_to_arrays(cube, world_space=True)
    expected = np.array([np.array(cube.matrix_world) @ np.append(v, 1.0) for v in local])[:, :3]
    np.testing.assert_allclose(world, expected, atol=1e-6)
    np.testing.assert_allclose(world.mean(axis=0), (5.0, 0.0, -1.0), atol=1e-6)
    np.testing.assert_allclose(world[:, 2].max() - world[:, 2].min(), 4.0, atol=1e-6)


def test_uvs_are_set_per_corner(clean_scene):
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=np.float64)
    F = np.array([[0, 1, 2, 3]], dtype=np.int32)
    UV = np.array([[0.0, 0.0], [0.5, 0.0], [0.5, 0.5], [0.0, 0.5]])
    FUV = np.array([[3, 2, 1, 0]], dtype=np.int32)
    obj = to_object(clean_scene, "Uv", V, F, uv=(UV, FUV))
    got = np.empty(8, dtype=np.float32)
    obj.data.uv_layers.active.data.foreach_get("uv", got)
    np.testing.assert_array_equal(got.reshape(-1, 2), UV[FUV[0]])


def test_a_large_grid_converts(clean_scene):
    n = 320  # 102,400 vertices
    x, y = np.meshgrid(np.arange(n, dtype=np.float64), np.arange(n, dtype=np.float64))
    V = np.column_stack([x.ravel(), y.ravel(), np.zeros(n * n)])
    i = np.arange(n - 1)
    corner = (i[None, :] + n * i[:, None]).ravel()
    F = np.column_stack([corner, corner + 1, corner + n + 1, corner + n]).astype(np.int32)
    obj = to_object(clean_scene, "Grid", V, F)
    assert len(obj.data.vertices) == n * n and len(obj.data.polygons) == (n - 1) ** 2
    V2, F2 = mesh_to_arrays(obj)
    np.testing.assert_array_equal(V2, V)
    np.testing.assert_array_equal(F2, F)


@pytest.mark.parametrize("V, F, message", [
    (np.zeros((3, 2)), np.array([[0, 1, 2]]), "#V by 3"),
    (np.array([[0, 0, np.nan], [1, 0, 0], [0, 1, 0]]), np.array([[0, 1, 2]]), "NaN"),
    (np.zeros((3, 3)), np.array([[0, 1, 3]]), "outside"),
    (np.zeros((3, 3)), np.array([[0, -1, 2]]), "outside"),
    (np.zeros((3, 3)), np.array([[0, 1]]), "#F by 3"),
])
def test_bad_arrays_are_rejected_before_anything_is_created(clean_scene, V, F, message):
    meshes = len(bpy.data.meshes)
    with pytest.raises(InputError, match=message):
        arrays_to_mesh("Bad", V, F)
    assert len(bpy.data.meshes) == meshes
