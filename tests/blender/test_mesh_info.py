"""The Mesh Info operator on real bpy objects, and its failure paths."""

import bpy
import numpy as np
import pytest

from head_recon.blender import mesh_to_arrays
from head_recon.core import describe_mesh


def snapshot(obj):
    V, F = mesh_to_arrays(obj)
    return obj.name, obj.data.name, tuple(map(tuple, obj.matrix_world)), V.copy(), F.copy(), obj.mode


def assert_unchanged(before, obj):
    after = snapshot(obj)
    assert before[:3] == after[:3] and before[5] == after[5]
    np.testing.assert_array_equal(before[3], after[3])
    np.testing.assert_array_equal(before[4], after[4])


def test_reports_counts_of_a_cube_and_leaves_it_alone(addon, clean_scene, capfd):
    bpy.ops.mesh.primitive_cube_add(size=2.0, location=(1.0, 2.0, 3.0))
    cube = bpy.context.active_object
    before = snapshot(cube)
    capfd.readouterr()
    assert bpy.ops.head_recon.mesh_info() == {'FINISHED'}
    out, _ = capfd.readouterr()
    assert f"{cube.name}: 8 vertices, 6 faces (12 triangles), closed, size 2 x 2 x 2" in out
    assert_unchanged(before, cube)


def test_describe_mesh_measures_world_space_bounds(addon, clean_scene):
    bpy.ops.mesh.primitive_cube_add(size=2.0, location=(1.0, 2.0, 3.0))
    info = describe_mesh(*mesh_to_arrays(bpy.context.active_object, world_space=True))
    assert (info.n_vertices, info.n_faces, info.n_quads, info.n_edges) == (8, 6, 6, 12)
    np.testing.assert_allclose(info.bbox_min, (0.0, 1.0, 2.0), atol=1e-6)
    np.testing.assert_allclose(info.bbox_max, (2.0, 3.0, 4.0), atol=1e-6)
    assert info.boundary_loops == 0 and info.components == 1 and info.euler_characteristic == 2


@pytest.mark.parametrize("make, loops", [
    (lambda: bpy.ops.mesh.primitive_grid_add(x_subdivisions=5, y_subdivisions=4), 1),
    (lambda: bpy.ops.mesh.primitive_torus_add(), 0),
    (lambda: bpy.ops.mesh.primitive_cylinder_add(vertices=12, end_fill_type='NOTHING'), 2),
    (lambda: bpy.ops.mesh.primitive_uv_sphere_add(segments=16, ring_count=8), 0),
])
def test_counts_boundary_loops(addon, clean_scene, make, loops):
    make()
    obj = bpy.context.active_object
    info = describe_mesh(*mesh_to_arrays(obj))
    assert info.boundary_loops == loops
    assert info.n_vertices == len(obj.data.vertices)
    assert info.n_faces == len(obj.data.polygons)


def assert_cancelled_with(message_part):
    """An ERROR report reaches a Python caller of bpy.ops as RuntimeError("Error: <message>")."""
    with pytest.raises(RuntimeError) as raised:
        bpy.ops.head_recon.mesh_info()
    text = str(raised.value)
    assert text.startswith("Error: ") and message_part in text
    # An exception escaping execute() would also arrive as RuntimeError, but as "Error: Python: Traceback ...".
    assert "Traceback" not in text and "Python:" not in text
    return text


def test_without_an_active_object_it_reports_and_cancels(addon, clean_scene):
    bpy.context.view_layer.objects.active = None
    assert_cancelled_with("No active object")


def test_on_a_camera_it_reports_and_cancels(addon, clean_scene):
    bpy.ops.object.camera_add()
    camera = bpy.context.active_object
    assert_cancelled_with(f"'{camera.name}' is not a mesh")
    assert camera.name in bpy.data.objects


def test_on_an_empty_mesh_it_reports_the_native_error(addon, clean_scene):
    obj = bpy.data.objects.new("Nothing", bpy.data.meshes.new("Nothing"))
    clean_scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    assert_cancelled_with("no vertices")
    assert obj.name in bpy.data.objects and len(obj.data.vertices) == 0


def test_without_the_native_core_it_says_how_to_build(addon, native, clean_scene):
    bpy.ops.mesh.primitive_cube_add()
    native.reset(module_name="_native_not_built")
    assert_cancelled_with("bash scripts/setup.sh")
