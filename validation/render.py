"""Renders of a case: the scan and a distance heat map front and side, the result front,
side and back (bpy).

Uses the project's render set-up (scripts/render_fit.py's add_object and
blend_templates/render_generic.py's Workbench scene and orthographic camera). Inputs are
in the head frame (mm, y up, face +z); they are shown in metres, centred on a point
BEHIND_FACE_MM behind the centroid of the truth's landmarks (the middle of the head). The heat map colours every result vertex by its distance to the truth:
blue 0, green, yellow, red at HEAT_MAX_MM and beyond; grey off the face.
"""
import os
import sys

import bpy
import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
for _path in (os.path.join(REPO, "scripts"), os.path.join(REPO, "blend_templates")):
    if _path not in sys.path:
        sys.path.insert(0, _path)
import render_fit  # noqa: E402
import render_generic  # noqa: E402

HEAT_MAX_MM = 2.0
ORTHO_SCALE = 0.34
BEHIND_FACE_MM = 75.0  # the view centre lies this far behind the landmarks' centroid
# Blender frame: face -y, subject's left +x. The back is shot of the result only (a front
# scan has none, and the heat map is grey there).
VIEWS = {"front": (0.0, -1.0, 0.0), "side": (1.0, 0.0, 0.0), "back": (0.0, 1.0, 0.0)}
RESULT_ONLY_VIEWS = ("back",)


def heat_colours(d, facial, d_max=HEAT_MAX_MM):
    """#V by 4 RGBA: blue (0) -> cyan -> green -> yellow -> red (d_max and beyond); grey
    where facial is 0."""
    t = np.clip(np.asarray(d) / d_max, 0.0, 1.0)
    stops = np.array([[0.05, 0.15, 0.85], [0.0, 0.75, 0.9], [0.1, 0.8, 0.2], [0.95, 0.85, 0.1], [0.9, 0.1, 0.05]])
    x = t * (len(stops) - 1)
    i = np.minimum(x.astype(int), len(stops) - 2)
    f = (x - i)[:, None]
    rgb = stops[i] * (1 - f) + stops[i + 1] * f
    rgb[np.asarray(facial) != 1] = 0.55
    return np.column_stack([rgb, np.ones(len(rgb))])


def _object(name, V, F, colour, centre):
    return render_fit.add_object(name, (np.asarray(V) - centre) * 0.001, np.asarray(F), colour)


def _shoot(scene, objects, shown, path, view):
    for o in objects:
        o.hide_render = o is not shown
    render_generic.camera(scene, VIEWS[view], (0.0, 0.0, 0.0), ORTHO_SCALE)
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)


def render_case(out_dir, name, scan_V, scan_F, result_V, result_F, distances, facial, centre, resolution=600,
                landmarks=None):
    """Writes NAME_{scan,result,heat}_{front,side}.png and NAME_result_back.png to out_dir
    and returns the paths.
    scan_V/result_V in the head frame (mm); scan_F must have faces (render the
    reconstructed surface of a point cloud); distances: #result vertices (mm);
    landmarks (#L by 3, mm), when given, are drawn as yellow dots on the scan."""
    centre = np.asarray(centre, dtype=float) - np.array([0.0, 0.0, BEHIND_FACE_MM])
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = render_generic.setup_scene(resolution)
    scan = _object("Scan", scan_V, scan_F, (0.55, 0.7, 0.85, 1.0), centre)
    result = _object("Result", result_V, result_F, (0.82, 0.66, 0.57, 1.0), centre)
    heat = _object("Heat", result_V, result_F, (1.0, 1.0, 1.0, 1.0), centre)
    attribute = heat.data.color_attributes.new("distance", "FLOAT_COLOR", "POINT")
    attribute.data.foreach_set("color", heat_colours(distances, facial).astype(np.float32).ravel())
    heat.data.color_attributes.active_color = attribute
    shown = [] if landmarks is None else render_fit.to_blender((np.asarray(landmarks, dtype=float) - centre) * 0.001)
    markers = [render_generic.add_marker("Landmark%02d" % i, tuple(p), render_generic.COLOURS["key"], 0.0015)
               for i, p in enumerate(shown)]
    objects = (scan, result, heat)
    paths = []
    for what, obj in (("scan", scan), ("result", result), ("heat", heat)):
        scene.display.shading.color_type = "VERTEX" if what == "heat" else "OBJECT"
        for m in markers:
            m.hide_render = what != "scan"
        for view in VIEWS:
            if view in RESULT_ONLY_VIEWS and what != "result":
                continue
            path = os.path.join(out_dir, "%s_%s_%s.png" % (name, what, view))
            _shoot(scene, objects, obj, path, view)
            paths.append(path)
    return paths
