"""Renders the generic head with its feature points to out/renders/generic_*.png.

    blender -b --factory-startup -P blend_templates/render_generic.py [-- --out-dir DIR]
                                                                      [--no-points]

Views: front, side (from the subject's left), back, three_quarter, and close-ups of
the face, of the left ear and of the left eye (from the front and from 45 degrees). Key
feature points are drawn yellow, non-key points red, the 10 back-of-head points blue.
Workbench engine, so it runs headless without a GPU. The head is built from
generic_head.obj + generic_head.json, as make_blend.py does.
"""
import math
import os
import sys

import bpy
from mathutils import Vector

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import make_blend  # noqa: E402

COLOURS = {"key": (1.0, 0.85, 0.05, 1.0), "non_key": (0.9, 0.08, 0.05, 1.0),
           "back": (0.1, 0.35, 1.0, 1.0)}


def add_marker(name, location, colour, radius):
    mesh = bpy.data.meshes.get("HeadRecon_Marker")
    if mesh is None:
        bpy.ops.mesh.primitive_uv_sphere_add(segments=12, ring_count=6, radius=1.0)
        tmp = bpy.context.active_object
        mesh = tmp.data
        mesh.name = "HeadRecon_Marker"
        bpy.data.objects.remove(tmp, do_unlink=True)
    obj = bpy.data.objects.new(name, mesh)
    obj.location = location
    obj.scale = (radius, radius, radius)
    if not mesh.materials:
        mesh.materials.append(None)
    key = "HeadRecon_Marker_%.2f_%.2f_%.2f" % colour[:3]
    mat = bpy.data.materials.get(key) or bpy.data.materials.new(key)
    mat.diffuse_color = colour
    obj.material_slots[0].link = "OBJECT"
    obj.material_slots[0].material = mat
    bpy.context.scene.collection.objects.link(obj)
    return obj


def setup_scene(res):
    scene = bpy.context.scene
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.render.resolution_x = res
    scene.render.resolution_y = res
    scene.render.film_transparent = False
    shading = scene.display.shading
    shading.light = "STUDIO"
    shading.color_type = "MATERIAL"  # the skin and the eye sockets
    shading.show_cavity = True
    shading.cavity_type = "WORLD"
    shading.show_specular_highlight = True
    scene.display_settings.display_device = "sRGB"
    scene.world = bpy.data.worlds.new("HeadRecon_World")
    scene.world.color = (0.18, 0.2, 0.23)
    return scene


def camera(scene, location, target, ortho_scale):
    cam_data = bpy.data.cameras.new("HeadRecon_Camera")
    cam_data.type = "ORTHO"
    cam_data.ortho_scale = ortho_scale
    cam = bpy.data.objects.new("HeadRecon_Camera", cam_data)
    scene.collection.objects.link(cam)
    cam.location = location
    direction = Vector(target) - Vector(location)
    cam.rotation_euler = direction.to_track_quat("-Z", "Y").to_euler()
    scene.camera = cam
    return cam


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    out_dir = os.path.join(os.path.dirname(HERE), "out", "renders")
    if "--out-dir" in argv:
        out_dir = argv[argv.index("--out-dir") + 1]
    show_points = "--no-points" not in argv
    os.makedirs(out_dir, exist_ok=True)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = setup_scene(900)
    head = make_blend.build_object(with_empties=False)
    bpy.context.view_layer.update()
    import json
    template = json.loads(head["head_recon_template"])
    mw = head.matrix_world
    if show_points:
        for fp in template["feature_points"]:
            co = mw @ head.data.vertices[fp["vertex"]].co
            add_marker("FP_" + fp["name"], co, COLOURS["key" if fp["key"] else "non_key"],
                       0.0016 if fp["key"] else 0.0011)
        for bp in template["back_of_head_points"]:
            co = mw @ head.data.vertices[bp["vertex"]].co
            add_marker("BP_" + bp["name"], co, COLOURS["back"], 0.0014)

    # Blender frame: z up, face towards -y, subject's left towards +x.
    centre = (0.0, 0.0, -0.02)
    d = 1.0
    views = {
        "front": ((0.0, -d, -0.02), 0.36),
        "side": ((d, 0.0, -0.02), 0.36),
        "back": ((0.0, d, -0.02), 0.36),
        "three_quarter": ((d * math.sin(math.radians(40)), -d * math.cos(math.radians(40)),
                           0.05), 0.36),
    }
    for name, (loc, scale) in views.items():
        camera(scene, loc, centre, scale)
        scene.render.filepath = os.path.join(out_dir, "generic_%s.png" % name)
        bpy.ops.render.render(write_still=True)
    close = {
        "face_closeup": ((0.25, -d, 0.15), (0.0, 0.0, -0.005), 0.15),
        "ear_closeup": ((d, 0.25, 0.1), (0.075, 0.01, 0.0), 0.10),
        # the subject's left eye, from the front and from 45 degrees to its side
        "eye_closeup": ((0.030, -d, 0.015), (0.030, 0.0, 0.015), 0.05),
        "eye_closeup_oblique": ((0.030 + d * math.sin(math.radians(45)),
                                 -d * math.cos(math.radians(45)), 0.015 + 0.15),
                                (0.030, -0.075, 0.015), 0.05),
    }
    for name, (loc, target, scale) in close.items():
        camera(scene, loc, target, scale)
        scene.render.filepath = os.path.join(out_dir, "generic_%s.png" % name)
        bpy.ops.render.render(write_still=True)
    print("render_generic: wrote renders to", out_dir)


if __name__ == "__main__":
    main()
