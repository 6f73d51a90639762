"""Renders a fitted head (and the scan it was fitted to) to PNG: front, side, back.

    blender -b --factory-startup -P scripts/render_fit.py -- RESULT.obj [--scan SCAN.ply]
        [--out-dir DIR] [--prefix NAME]

The result has the template's topology, so it is brought into the template's frame by a
similarity fitted on all its vertices (head_recon._native.register_similarity against
the subdivided template); the scan follows the same transform. Workbench engine, so it
runs headless without a GPU. Writes NAME_{front,side,back}.png and, with --scan,
NAME_scan_{front,side}.png.
"""
import json
import math
import os
import sys

import bpy
import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(REPO, "addon"))
sys.path.insert(0, os.path.join(REPO, "blend_templates"))
from head_recon.blender.mesh import arrays_to_mesh  # noqa: E402
from head_recon.core import native  # noqa: E402
import render_generic  # noqa: E402


def to_blender(V):
    """Template frame (y up, face +z) to Blender's (z up, face -y)."""
    return np.column_stack([V[:, 0], -V[:, 2], V[:, 1]])


def add_object(name, V, F, colour):
    mesh = arrays_to_mesh(name, to_blender(V), F)
    mesh.polygons.foreach_set("use_smooth", np.ones(len(mesh.polygons), dtype=bool))
    obj = bpy.data.objects.new(name, mesh)
    obj.color = colour
    bpy.context.scene.collection.objects.link(obj)
    return obj


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if not argv:
        sys.exit(__doc__)
    result_path = argv[0]
    option = lambda key, default=None: argv[argv.index(key) + 1] if key in argv else default
    out_dir = option("--out-dir", os.path.join(REPO, "out", "renders"))
    prefix = option("--prefix", os.path.splitext(os.path.basename(result_path))[0])
    scan_path = option("--scan")
    os.makedirs(out_dir, exist_ok=True)

    core = native.module()
    result = core.load_mesh(result_path)
    template = json.load(open(os.path.join(REPO, "blend_templates", "generic_head.json")))
    generic = core.load_mesh(os.path.join(REPO, "blend_templates", template["mesh"]))
    levels = 0
    reference = generic
    while reference.V.shape[0] < result.V.shape[0] and levels < 3:
        levels += 1
        reference = core.subdivide(generic, core.SubdivideOptions(levels=levels)).mesh
    if reference.V.shape[0] != result.V.shape[0]:
        sys.exit("render_fit: %s does not have the template's topology" % result_path)
    to_generic = core.register_similarity(result.V, reference.V).transform

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = render_generic.setup_scene(800)
    head = add_object("Result", to_generic.apply(result.V), result.F, (0.82, 0.66, 0.57, 1.0))
    d, centre = 1.0, (0.0, 0.0, -0.02)
    views = {"front": (0.0, -d, -0.02), "side": (d, 0.0, -0.02), "back": (0.0, d, -0.02)}
    for name, loc in views.items():
        render_generic.camera(scene, loc, centre, 0.36)
        scene.render.filepath = os.path.join(out_dir, "%s_%s.png" % (prefix, name))
        bpy.ops.render.render(write_still=True)
    if scan_path:
        scan = core.load_mesh(scan_path)
        head.hide_render = True
        add_object("Scan", to_generic.apply(scan.V), scan.F, (0.55, 0.7, 0.85, 1.0))
        for name in ("front", "side"):
            render_generic.camera(scene, views[name], centre, 0.36)
            scene.render.filepath = os.path.join(out_dir, "%s_scan_%s.png" % (prefix, name))
            bpy.ops.render.render(write_still=True)
    print("render_fit: wrote %s_*.png to %s" % (prefix, out_dir))


if __name__ == "__main__":
    main()
