"""Scan in: importing scans and point clouds, picking a scan, the generic head and a user's base mesh."""

import json
import math

import bpy
import numpy as np
import pytest

from head_recon.core import feature_layout
from points_scans import points_scene, scan_file, vertex_array, write_mesh  # noqa: F401 (fixtures)


def test_import_mesh_scan_keeps_file_coordinates_and_stands_it_up(points_scene, scan_file):
    path, V, F, _ = scan_file
    assert bpy.ops.head_recon.import_scan(filepath=path) == {'FINISHED'}
    scan = points_scene.head_recon.scan_object
    assert scan is not None and scan.type == 'MESH'
    assert len(scan.data.vertices) == len(V) and len(scan.data.polygons) == len(F)
    np.testing.assert_allclose(vertex_array(scan), V, atol=1e-6)  # PLY stores float64; Blender float32
    assert tuple(scan.rotation_euler) == pytest.approx((math.pi / 2, 0, 0))
    assert bpy.context.view_layer.objects.active == scan
    assert not scan.modifiers


def test_import_without_y_up_leaves_the_object_unrotated(points_scene, scan_file):
    bpy.ops.head_recon.import_scan(filepath=scan_file[0], y_up=False)
    assert tuple(points_scene.head_recon.scan_object.rotation_euler) == (0.0, 0.0, 0.0)


def test_point_cloud_becomes_vertices_shown_as_points(points_scene, tmp_path, scan_file):
    V = scan_file[1][::7]
    path = write_mesh(tmp_path / "cloud.ply", V)
    assert bpy.ops.head_recon.import_scan(filepath=path) == {'FINISHED'}
    cloud = points_scene.head_recon.scan_object
    assert len(cloud.data.vertices) == len(V) and len(cloud.data.polygons) == 0
    (modifier,) = cloud.modifiers
    assert modifier.type == 'NODES'
    # Evaluated, the object is drawn as a point cloud with one point per vertex.
    depsgraph = bpy.context.evaluated_depsgraph_get()
    shown = [i.object for i in depsgraph.object_instances
             if i.object.type == 'POINTCLOUD' and i.object.original == cloud]
    assert shown, "the point cloud is not evaluated as points"
    assert len(shown[0].data.points) == len(V)
    np.testing.assert_allclose(vertex_array(cloud), V, atol=1e-6)


@pytest.mark.parametrize("content, suffix, message", [
    (None, ".ply", "cannot open"),
    ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n", ".ply", "face_scan"),
    ("solid x\n", ".xyz", "not an OBJ, PLY or STL"),
])
def test_unreadable_file_is_reported_and_adds_nothing(points_scene, tmp_path, content, suffix, message):
    path = tmp_path / ("face_scan" + suffix)
    if content is not None:
        path.write_text(content)
    objects, meshes = set(bpy.data.objects), set(bpy.data.meshes)
    with pytest.raises(RuntimeError, match=message):
        bpy.ops.head_recon.import_scan(filepath=str(path))
    assert set(bpy.data.objects) == objects and set(bpy.data.meshes) == meshes
    assert points_scene.head_recon.scan_object is None


def test_use_active_scan_takes_a_mesh_and_refuses_anything_else(points_scene):
    bpy.ops.mesh.primitive_ico_sphere_add()
    sphere = bpy.context.active_object
    assert bpy.ops.head_recon.use_active_scan() == {'FINISHED'}
    assert points_scene.head_recon.scan_object == sphere

    bpy.ops.object.empty_add()
    with pytest.raises(RuntimeError, match="is not a mesh"):
        bpy.ops.head_recon.use_active_scan()
    assert points_scene.head_recon.scan_object == sphere


def test_add_generic_head_builds_the_template_mesh(points_scene):
    assert bpy.ops.head_recon.add_generic_head() == {'FINISHED'}
    head = points_scene.head_recon.template_object
    layout = feature_layout.layout_for()
    with open(layout.json_path) as f:
        template = json.load(f)
    assert len(head.data.vertices) == template["counts"]["vertices"]
    assert len(head.data.polygons) == template["counts"]["faces"]
    np.testing.assert_allclose(vertex_array(head), np.asarray(layout.template.mesh.V), atol=1e-6)
    assert head.data.uv_layers.keys() == ["UVMap"]
    assert sorted(g.name for g in head.vertex_groups) == sorted(template["vertex_groups"])
    assert len(head.vertex_groups) == 13  # face, scalp, ears, neck, two lips, five lid groups, eye_socket, mouth_bag
    face = head.vertex_groups["face"].index
    in_face = {v.index for v in head.data.vertices if any(g.group == face for g in v.groups)}
    assert in_face == set(template["vertex_groups"]["face"])
    assert tuple(head.rotation_euler) == pytest.approx((math.pi / 2, 0, 0))
    assert points_scene.head_recon.template_json == layout.json_path


def test_use_base_mesh_checks_the_vertex_count(points_scene):
    layout = feature_layout.layout_for()
    bpy.ops.head_recon.add_generic_head()
    head = points_scene.head_recon.template_object
    points_scene.head_recon.property_unset("template_object")
    bpy.context.view_layer.objects.active = head
    assert bpy.ops.head_recon.use_base_mesh(filepath=layout.json_path) == {'FINISHED'}
    assert points_scene.head_recon.template_object == head

    bpy.ops.mesh.primitive_cube_add()
    cube = bpy.context.active_object
    with pytest.raises(RuntimeError, match="has 8 vertices"):
        bpy.ops.head_recon.use_base_mesh(filepath=layout.json_path)
    assert points_scene.head_recon.template_object == head
    bpy.context.view_layer.objects.active = head
    with pytest.raises(RuntimeError, match="not found"):
        bpy.ops.head_recon.use_base_mesh(filepath="/nonexistent/template.json")
    assert cube.name in bpy.data.objects
