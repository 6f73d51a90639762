"""Scans and base meshes into the scene, through the native reader.

Vertex coordinates stay exactly as in the file, so the object's local frame is the
file's frame (landmark files refer to it). A y-up file gets the object rotation that
stands it up in Blender (+90 degrees about x: y up becomes z up, the face looks to -y,
towards Blender's front view), as make_blend.py does for the generic head.
"""

import math
import os

import bpy
import numpy as np
from mathutils import Matrix

from ..core import native, scan_units
from ..core.errors import InputError
from .mesh import arrays_to_mesh, new_object, smooth_mesh

SCAN_EXTENSIONS = (".obj", ".ply", ".stl")
POINTS_NODE_GROUP = "HeadRecon_ShowPoints"
SKIN_MATERIAL = "HeadRecon_Skin"


def _points_node_group(radius):
    """A geometry node group turning a mesh's vertices into points, so a point cloud draws in object mode."""
    group = bpy.data.node_groups.new(POINTS_NODE_GROUP, 'GeometryNodeTree')
    if hasattr(group, "interface"):  # Blender 4.0+
        group.interface.new_socket("Geometry", in_out='INPUT', socket_type='NodeSocketGeometry')
        group.interface.new_socket("Geometry", in_out='OUTPUT', socket_type='NodeSocketGeometry')
    else:
        group.inputs.new('NodeSocketGeometry', "Geometry")
        group.outputs.new('NodeSocketGeometry', "Geometry")
    source = group.nodes.new('NodeGroupInput')
    to_points = group.nodes.new('GeometryNodeMeshToPoints')
    sink = group.nodes.new('NodeGroupOutput')
    to_points.inputs["Radius"].default_value = radius
    source.location, to_points.location, sink.location = (-300, 0), (0, 0), (300, 0)
    group.links.new(source.outputs[0], to_points.inputs["Mesh"])
    group.links.new(to_points.outputs["Points"], sink.inputs[0])
    return group


def show_as_points(obj):
    """Displays a vertices-only mesh object as points (a Geometry Nodes modifier; the mesh data is untouched)."""
    V = np.empty(len(obj.data.vertices) * 3)
    obj.data.vertices.foreach_get("co", V)
    V = V.reshape(-1, 3)
    extent = float(np.linalg.norm(V.max(axis=0) - V.min(axis=0))) if len(V) else 1.0
    modifier = obj.modifiers.new("HeadRecon Points", 'NODES')
    modifier.node_group = _points_node_group(max(extent, 1e-9) / 800.0)
    return modifier


def skin_material():
    """The shared skin material of base meshes and results, created on first use."""
    material = bpy.data.materials.get(SKIN_MATERIAL)
    if material is None:
        material = bpy.data.materials.new(SKIN_MATERIAL)
        material.diffuse_color = (0.80, 0.62, 0.52, 1.0)
    return material


def import_scan(path, collection, y_up=True, unit="auto"):
    """A new object holding the scan in `path` (.obj, .ply or .stl), linked into `collection`.

    unit ('m', 'cm', 'mm', or 'auto': told from the scan's size, core.scan_units) is the
    file's length unit: the object is scaled to metres, so the scan shows at real size
    (the mesh keeps the file's coordinates; custom property "head_recon_unit"). A file
    without faces becomes a vertices-only mesh shown as points. Raises InputError naming
    the file for a missing, unsupported or unreadable file; nothing is created then.
    """
    if os.path.splitext(path)[1].lower() not in SCAN_EXTENSIONS:
        raise InputError(f"{path}: not an OBJ, PLY or STL file.")
    scan = native.call("load_mesh", path)
    try:
        unit = scan_units.guess_unit(scan.V) if unit == "auto" else unit
        metres = scan_units.metres_per_unit(unit)
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None
    name = os.path.splitext(os.path.basename(path))[0]
    F = scan.F
    mesh = arrays_to_mesh(name, scan.V, F)
    if len(scan.C) == len(scan.V) and len(scan.V):
        layer = mesh.color_attributes.new("Col", 'FLOAT_COLOR', 'POINT')
        rgba = np.column_stack([scan.C, np.ones(len(scan.C))]).astype(np.float32)
        layer.data.foreach_set("color", rgba.ravel())
    obj = new_object(name, mesh, collection)
    # matrix_world rather than rotation and scale, so it is right before the next depsgraph update too.
    stand_up = Matrix.Rotation(math.pi / 2.0, 4, 'X') if y_up else Matrix.Identity(4)
    obj.matrix_world = stand_up @ Matrix.Scale(metres, 4)
    obj["head_recon_source"] = os.path.abspath(path)
    obj["head_recon_unit"] = unit
    if len(F) == 0:
        show_as_points(obj)
    return obj


def build_template_object(layout, collection, name="HeadRecon_Generic"):
    """A new object of a template's base mesh (V, faces, UV map "UVMap", vertex groups, skin material), z up.

    `layout` is a core FeatureLayout. The template JSON path is kept in the custom
    property "head_recon_template_json".
    """
    template = layout.template
    mesh_data = template.mesh
    mesh = smooth_mesh(name, mesh_data.V, mesh_data.F, mesh_data.UV, mesh_data.FUV)
    mesh.materials.append(skin_material())
    obj = new_object(name, mesh, collection)
    obj.rotation_euler = (math.pi / 2.0, 0.0, 0.0)
    for group_name, ids in template.vertex_groups.items():
        group = obj.vertex_groups.new(name=group_name)
        group.add([int(i) for i in ids], 1.0, 'REPLACE')
    obj["head_recon_template_json"] = layout.json_path
    return obj


def check_base_mesh(obj, layout):
    """Raises InputError unless `obj` is a mesh with the template's vertex count (its own base mesh)."""
    if obj is None or obj.type != 'MESH':
        raise InputError("Pick a mesh object as the base mesh.")
    expected = len(layout.template.mesh.V)
    if len(obj.data.vertices) != expected:
        raise InputError(f"'{obj.name}' has {len(obj.data.vertices)} vertices but the template "
                         f"{os.path.basename(layout.json_path)} describes {expected}: pick its own base mesh.")
