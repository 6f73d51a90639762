"""Builds blend_templates/generic_head.blend from generic_head.obj and generic_head.json.

    blender -b --factory-startup -P blend_templates/make_blend.py [-- --out PATH]

The text files are the source; the .blend is derived from them and can be rebuilt at
any time. The object "HeadRecon_Generic" keeps the OBJ's vertex order exactly, has the
UV map "UVMap", one vertex group per template region, a skin material (and an eye
material on the faces of the eye sockets behind the lid slits), smooth shading,
and the template (feature points, landmarks, mirror pairs) as the custom property
"head_recon_template" (the JSON text). Each feature point is also a child empty
"FP_<name>" parented to its vertex, so it follows the mesh when the mesh is edited.

Axes: the OBJ is y up / face +z; the object gets a +90 degree rotation about x so that
in Blender the head is z up and faces -y. Vertex coordinates stay as in the OBJ.
"""
import json
import math
import os
import sys

import bpy

HERE = os.path.dirname(os.path.abspath(__file__))
OBJECT_NAME = "HeadRecon_Generic"


def read_obj(path):
    """Positions, uvs and faces (vertex and uv indices, 0-based) of a polygon OBJ."""
    verts, uvs, faces = [], [], []
    with open(path) as fh:
        for line in fh:
            if line.startswith("v "):
                verts.append(tuple(float(x) for x in line.split()[1:4]))
            elif line.startswith("vt "):
                uvs.append(tuple(float(x) for x in line.split()[1:3]))
            elif line.startswith("f "):
                corners = [c.split("/") for c in line.split()[1:]]
                faces.append(([int(c[0]) - 1 for c in corners], [int(c[1]) - 1 for c in corners]))
    return verts, uvs, faces


def build_object(obj_path=None, json_path=None, with_empties=True):
    """Creates (or replaces) the generic head object in the current scene and returns it."""
    obj_path = obj_path or os.path.join(HERE, "generic_head.obj")
    json_path = json_path or os.path.join(HERE, "generic_head.json")
    verts, uvs, faces = read_obj(obj_path)
    with open(json_path) as fh:
        template = json.load(fh)

    old = bpy.data.objects.get(OBJECT_NAME)
    if old is not None:
        bpy.data.objects.remove(old, do_unlink=True)
    mesh = bpy.data.meshes.new(OBJECT_NAME)
    mesh.from_pydata(verts, [], [f[0] for f in faces])
    mesh.validate(clean_customdata=False)
    if len(mesh.vertices) != len(verts) or len(mesh.polygons) != len(faces):
        raise RuntimeError("mesh changed while loading: the OBJ is not a clean polygon mesh")
    uv_layer = mesh.uv_layers.new(name="UVMap")
    flat = []
    for poly, (_, fuv) in zip(mesh.polygons, faces):
        if poly.loop_total != len(fuv):
            raise RuntimeError("face corner count changed while loading")
        for t in fuv:
            flat.extend(uvs[t])
    uv_layer.data.foreach_set("uv", flat)
    mesh.polygons.foreach_set("use_smooth", [True] * len(mesh.polygons))
    mesh.update()

    obj = bpy.data.objects.new(OBJECT_NAME, mesh)
    bpy.context.scene.collection.objects.link(obj)
    obj.rotation_euler = (math.pi / 2.0, 0.0, 0.0)

    for name, ids in template["vertex_groups"].items():
        group = obj.vertex_groups.new(name=name)
        group.add(ids, 1.0, "REPLACE")

    mat = bpy.data.materials.get("HeadRecon_Skin") or bpy.data.materials.new("HeadRecon_Skin")
    mat.diffuse_color = (0.80, 0.62, 0.52, 1.0)
    mat.roughness = 0.6
    mesh.materials.append(mat)
    # the eye sockets behind the lid slits (the faces touching the eye_socket group)
    eye = bpy.data.materials.get("HeadRecon_Eye") or bpy.data.materials.new("HeadRecon_Eye")
    eye.diffuse_color = (0.86, 0.84, 0.80, 1.0)
    eye.roughness = 0.3
    mesh.materials.append(eye)
    socket = set(template["vertex_groups"].get("eye_socket", []))
    mesh.polygons.foreach_set("material_index",
                              [int(any(v in socket for v in f[0])) for f in faces])

    obj["head_recon_template"] = json.dumps(template, sort_keys=True)

    if with_empties:
        for fp in template["feature_points"]:
            empty = bpy.data.objects.new("FP_" + fp["name"], None)
            empty.empty_display_type = "SPHERE"
            empty.empty_display_size = 0.0015
            bpy.context.scene.collection.objects.link(empty)
            empty.parent = obj
            empty.parent_type = "VERTEX"
            empty.parent_vertices = [fp["vertex"]] * 3
            empty["head_recon_key"] = bool(fp["key"])
    return obj


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    out = os.path.join(HERE, "generic_head.blend")
    if "--out" in argv:
        out = argv[argv.index("--out") + 1]
    bpy.ops.wm.read_factory_settings(use_empty=True)
    build_object()
    bpy.ops.wm.save_as_mainfile(filepath=os.path.abspath(out), compress=True)
    print("make_blend: wrote", out)


if __name__ == "__main__":
    main()
