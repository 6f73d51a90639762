"""The feature points drawn over the 3D Viewport: key points as large coloured dots with their names, and the heat
map's legend in millimetres.

Empties draw as thin wire in Blender 3.4 (object colour is ignored on empties), so a
POST_PIXEL draw handler (gpu + blf, Blender 3.4 to 4.5) draws each visible key empty
of the panel's scan as a dot coloured by face region (eyes blue, brows orange, nose
green, mouth red, jaw and chin violet, ears cyan, forehead yellow), white-ringed when
selected, with its name beside it; derived points, when shown, are small grey dots.
The dots are sized in pixels, so they read the same at any zoom and scan size.

A key point to check (Detect Landmarks was unsure of it, feature_empties.REVIEW_PROP) has a
thick magenta ring and "(check)" in magenta; an estimated one (the landmarks lacked it,
ESTIMATED_PROP) is dimmer with "(est.)" in grey.
"""

import bpy
import blf
import gpu
import numpy as np
from bpy_extras.view3d_utils import location_3d_to_region_2d
from gpu_extras.batch import batch_for_shader

from ..core import report_format

# Face region of a point name (first match) -> dot colour (sRGB).
REGION_COLOURS = (
    ("brow", (1.0, 0.55, 0.1)),
    ("eye", (0.25, 0.6, 1.0)),
    ("lid", (0.25, 0.6, 1.0)),
    ("nose", (0.2, 0.85, 0.3)),
    ("nasion", (0.2, 0.85, 0.3)),
    ("mouth", (1.0, 0.25, 0.3)),
    ("lip", (1.0, 0.25, 0.3)),
    ("chin", (0.75, 0.45, 1.0)),
    ("jaw", (0.75, 0.45, 1.0)),
    ("ear", (0.1, 0.85, 0.85)),
    ("forehead", (1.0, 0.85, 0.15)),
)
OTHER_COLOUR = (0.9, 0.9, 0.9)
DERIVED_COLOUR = (0.75, 0.75, 0.75)
REVIEW_COLOUR = (1.0, 0.15, 0.85)  # the ring of a point to check: a colour no face region has
REVIEW_TEXT_COLOUR = (1.0, 0.5, 0.95, 1.0)
ESTIMATED_TEXT_COLOUR = (0.72, 0.72, 0.72, 0.95)
LABEL_COLOUR = (1.0, 1.0, 0.9, 0.95)
REVIEW_RING = 3.5  # pixels at UI scale 1
KEY_RADIUS = 7.0  # pixels at UI scale 1
DERIVED_RADIUS = 3.0
LABEL_SIZE = 12
SEGMENTS = 20

_handle = None
_shaders = {}
# Points clicked so far by Click Five Points: (world location, label), drawn white.
pending = []


def colour_of(name):
    """The dot colour (sRGB) of a feature point's name."""
    for word, colour in REGION_COLOURS:
        if word in name:
            return colour
    return OTHER_COLOUR


def label_of(name):
    """A short label: underscores as spaces, left and right as L and R ("eye outer corner L")."""
    words = name.split("_")
    words = ["L" if w == "left" else "R" if w == "right" else w for w in words]
    return " ".join(words)


_SHORT_WORDS = {"left": "L", "right": "R", "middle": "mid", "outer": "out", "inner": "in", "corner": "", "center": ""}


def short_label(name):
    """A label short enough for a two-column list in the sidebar ("eye out L", "upper lip", "brow mid R")."""
    words = [_SHORT_WORDS.get(w, w) for w in name.split("_")]
    return " ".join(w for w in words if w)


def _shader(kind):
    """A built-in 2D shader: kind 'UNIFORM_COLOR' or 'SMOOTH_COLOR' (Blender 3.4 also knows them as 2D_...)."""
    if kind not in _shaders:
        try:
            _shaders[kind] = gpu.shader.from_builtin(kind)
        except ValueError:
            _shaders[kind] = gpu.shader.from_builtin("2D_" + kind)
    return _shaders[kind]


def _disc(x, y, radius):
    angles = np.linspace(0.0, 2.0 * np.pi, SEGMENTS, endpoint=False)
    ring = np.column_stack([x + radius * np.cos(angles), y + radius * np.sin(angles)])
    centre = np.array([[x, y]])
    triangles = []
    for i in range(SEGMENTS):
        triangles += [centre[0], ring[i], ring[(i + 1) % SEGMENTS]]
    return triangles


def _draw_discs(discs):
    """discs: [(x, y, radius, rgba)] drawn in order with the uniform-colour shader."""
    shader = _shader("UNIFORM_COLOR")
    for x, y, radius, rgba in discs:
        batch = batch_for_shader(shader, 'TRIS', {"pos": _disc(x, y, radius)})
        shader.bind()
        shader.uniform_float("color", rgba)
        batch.draw(shader)


def _set_size(size, font=0):
    if bpy.app.version >= (4, 0, 0):
        blf.size(font, size)
    else:
        blf.size(font, size, 72)


def _text(x, y, text, size, rgba):
    font = 0
    _set_size(size, font)
    blf.color(font, *rgba)
    blf.enable(font, blf.SHADOW)
    blf.shadow(font, 3, 0.0, 0.0, 0.0, 0.9)
    blf.shadow_offset(font, 1, -1)
    blf.position(font, x, y, 0)
    blf.draw(font, text)
    blf.disable(font, blf.SHADOW)


def _points_to_draw(context):
    """[(empty, kind)] of the panel scan's visible key (and, when shown, derived) empties."""
    from . import feature_empties
    settings = getattr(context.scene, "head_recon", None)
    scan = settings.scan_object if settings is not None else None
    if scan is None:
        return []
    try:
        collection = feature_empties.points_collection(scan)
    except ReferenceError:
        return []
    if collection is None or not feature_empties.points_visible(context.view_layer, collection):
        return []
    out = []
    for obj in collection.objects:
        kind = obj.get(feature_empties.KIND_PROP)
        if kind == feature_empties.KEY or (kind == feature_empties.DERIVED and settings.show_derived_points):
            if obj.visible_get(view_layer=context.view_layer):
                out.append((obj, kind))
    return out


def _draw_pending(region, r3d, scale):
    discs, texts = [], []
    for location, label in pending:
        xy = location_3d_to_region_2d(region, r3d, location)
        if xy is None:
            continue
        x, y = float(xy[0]), float(xy[1])
        discs += [(x, y, (KEY_RADIUS + 2.0) * scale, (0.0, 0.0, 0.0, 0.9)), (x, y, KEY_RADIUS * scale, (1.0, 1.0, 1.0, 1.0))]
        texts.append((x + (KEY_RADIUS + 4.0) * scale, y - 4.0 * scale, label))
    gpu.state.blend_set('ALPHA')
    _draw_discs(discs)
    for x, y, text in texts:
        _text(x, y, text, int(LABEL_SIZE * scale), (1.0, 1.0, 1.0, 1.0))
    gpu.state.blend_set('NONE')


def _draw_points(context, region, r3d, scale):
    from . import feature_empties
    if pending:
        _draw_pending(region, r3d, scale)
    points = _points_to_draw(context)
    if not points:
        return
    labels = context.scene.head_recon.show_point_labels
    discs, texts = [], []
    for obj, kind in points:
        xy = location_3d_to_region_2d(region, r3d, obj.matrix_world.translation)
        if xy is None:
            continue
        x, y = float(xy[0]), float(xy[1])
        name = obj.get(feature_empties.POINT_PROP, obj.name)
        if kind == feature_empties.DERIVED:
            discs.append((x, y, DERIVED_RADIUS * scale, (0.0, 0.0, 0.0, 0.6)))
            discs.append((x, y, (DERIVED_RADIUS - 1.0) * scale, (*DERIVED_COLOUR, 0.9)))
            continue
        radius = KEY_RADIUS * scale
        selected = obj.select_get(view_layer=context.view_layer)
        estimated = bool(obj.get(feature_empties.ESTIMATED_PROP))  # dimmer: the fit estimates it unless moved
        review = not estimated and bool(obj.get(feature_empties.REVIEW_PROP))  # given, to be checked
        alpha = 0.45 if estimated else 1.0
        outer = radius + 2.0 * scale
        if review:
            outer = radius + REVIEW_RING * scale
            discs.append((x, y, outer + 1.0 * scale, (0.0, 0.0, 0.0, 0.8)))
        ring = (1.0, 1.0, 1.0, 1.0) if selected else (*REVIEW_COLOUR, 1.0) if review else (0.0, 0.0, 0.0, 0.8 * alpha)
        discs.append((x, y, outer, ring))
        if review and selected:
            discs.append((x, y, radius + 1.5 * scale, (*REVIEW_COLOUR, 1.0)))
        discs.append((x, y, radius, (*colour_of(name), alpha)))
        if labels or selected:
            segments = [(short_label(name), (1.0, 1.0, 1.0, 1.0) if selected else LABEL_COLOUR)]
            if estimated:
                segments.append((" (est.)", ESTIMATED_TEXT_COLOUR))
            elif review:
                segments.append((" (check)", REVIEW_TEXT_COLOUR))
            texts.append((x, y, outer + 3.0 * scale, segments))
    gpu.state.blend_set('ALPHA')
    _draw_discs(discs)
    size = int(LABEL_SIZE * scale)
    _set_size(size)
    dots = [(x - r, y - r, x + r, y + r) for x, y, r, _ in discs]
    labels = [(x, y, gap, [blf.dimensions(0, text)[0] for text, _ in segments], segments) for x, y, gap, segments in texts]
    for (x, y), widths, segments in zip(place_labels(labels, dots, size), (l[3] for l in labels), (l[4] for l in labels)):
        for (text, colour), width in zip(segments, widths):  # the name, then its mark in the mark's colour
            _text(x, y, text, size, colour)
            x += width
    gpu.state.blend_set('NONE')


def _overlaps(a, b):
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def place_labels(labels, dots, height):
    """Where each label's text starts (x, y baseline), in region pixels.

    labels: [(dot x, dot y, gap from the dot's centre, widths of the text's pieces, ...)]; dots: [(x0, y0, x1, y1)]
    of every dot drawn. A label goes beside its dot, away from the middle of the points on screen (so a left and a
    right point's labels do not meet), else on the other side, above or below: the first place that covers no other
    dot and no label placed before it (else the first place).
    """
    if not labels:
        return []
    middle = float(np.median([label[0] for label in labels]))
    placed, out = [], []
    for x, y, gap, widths, *_ in labels:
        width = sum(widths)
        away = (x - gap - width, y - 0.3 * height) if x < middle - gap else (x + gap, y - 0.3 * height)
        other = (x + gap, away[1]) if away[0] < x else (x - gap - width, away[1])
        places = (away, other, (x - 0.5 * width, y + gap), (x - 0.5 * width, y - gap - height))
        own = (x - 1.0, y - 1.0, x + 1.0, y + 1.0)
        best = places[0]
        for px, py in places:
            box = (px, py - 0.25 * height, px + width, py + height)
            if not any(_overlaps(box, other_box) for other_box in placed) and \
                    not any(_overlaps(box, dot) for dot in dots if not _overlaps(dot, own)):
                best = (px, py)
                break
        placed.append((best[0], best[1] - 0.25 * height, best[0] + width, best[1] + height))
        out.append(best)
    return out


def _linear_to_srgb(c):
    c = np.clip(np.asarray(c, dtype=np.float64), 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1.0 / 2.4) - 0.055)


def _heat_map_result(context):
    """The result whose heat map the viewport shows (active object, else the last result), or None."""
    from . import fit, viewport
    options = getattr(context.scene, "head_recon_fit", None)
    if options is None or not options.show_heat_map or not viewport.heat_map_shown(context.screen):
        return None
    for obj in (context.active_object, options.result_object):
        if obj is not None and obj.type == 'MESH' and fit.HEAT_MAP_ATTRIBUTE in obj.data.attributes:
            return obj
    return None


def legend_max_mm(obj):
    """The distance (mm) the result's heat map shows as red, as its report stored it (2 mm if it did not)."""
    import json
    from . import fit
    try:
        return float(json.loads(obj.get(fit.REPORT_PROP, "{}")).get("heat_map_max_mm", 2.0))
    except (TypeError, ValueError):
        return 2.0


def _draw_legend(context, region, scale):
    obj = _heat_map_result(context)
    if obj is None:
        return
    max_mm = legend_max_mm(obj)
    x0, y0 = 20.0 * scale, 70.0 * scale  # above the last operator's panel
    width, height = 220.0 * scale, 14.0 * scale
    ramp = _linear_to_srgb(report_format.RAMP)
    n = len(ramp) - 1
    positions, colours = [], []
    for i in range(n):
        xa, xb = x0 + width * i / n, x0 + width * (i + 1) / n
        ca, cb = (*ramp[i], 1.0), (*ramp[i + 1], 1.0)
        positions += [(xa, y0), (xb, y0), (xb, y0 + height), (xa, y0), (xb, y0 + height), (xa, y0 + height)]
        colours += [ca, cb, cb, ca, cb, ca]
    gpu.state.blend_set('ALPHA')
    back = _shader("UNIFORM_COLOR")
    pad = 6.0 * scale
    box = [(x0 - pad, y0 - 22 * scale), (x0 + width + 70 * scale, y0 - 22 * scale),
           (x0 + width + 70 * scale, y0 + height + 24 * scale), (x0 - pad, y0 - 22 * scale),
           (x0 + width + 70 * scale, y0 + height + 24 * scale), (x0 - pad, y0 + height + 24 * scale)]
    batch = batch_for_shader(back, 'TRIS', {"pos": box})
    back.bind()
    back.uniform_float("color", (0.0, 0.0, 0.0, 0.55))
    batch.draw(back)
    shader = _shader("SMOOTH_COLOR")
    batch = batch_for_shader(shader, 'TRIS', {"pos": positions, "color": colours})
    shader.bind()
    batch.draw(shader)
    grey = (*_linear_to_srgb(report_format.NO_SCAN_COLOUR[:3]), 1.0)
    gx = x0 + width + 12 * scale
    _draw_discs([(gx + 7 * scale, y0 + height / 2, 7 * scale, grey)])
    size = int(11 * scale)
    white = (1.0, 1.0, 1.0, 1.0)
    _text(x0, y0 + height + 8 * scale, "Distance to the scan", size, white)
    for fraction in (0.0, 0.5, 1.0):
        value = max_mm * fraction
        text = f"{value:.3g} mm" if fraction == 1.0 else f"{value:.3g}"
        _text(x0 + width * fraction - (18 * scale if fraction == 1.0 else 0), y0 - 16 * scale, text, size, white)
    _text(gx + 18 * scale, y0 + 2 * scale, "no scan", size, white)
    gpu.state.blend_set('NONE')


def draw():
    """The POST_PIXEL callback of every 3D Viewport's main region; never raises (a failing draw prints once)."""
    context = bpy.context
    region, r3d = context.region, getattr(context.space_data, "region_3d", None)
    if region is None or r3d is None or getattr(context.space_data, "type", "") != 'VIEW_3D':
        return
    scale = context.preferences.system.ui_scale if context.preferences else 1.0
    try:
        _draw_points(context, region, r3d, scale)
        _draw_legend(context, region, scale)
    except Exception as exc:  # a draw callback must not raise on every redraw
        global _handle
        print(f"Head Recon: the points could not be drawn: {type(exc).__name__}: {exc}")
        remove()


def install():
    """Adds the draw handler (no-op in background Blender, which draws nothing)."""
    global _handle
    if _handle is None and not bpy.app.background:
        _handle = bpy.types.SpaceView3D.draw_handler_add(draw, (), 'WINDOW', 'POST_PIXEL')


def remove():
    global _handle
    if _handle is not None:
        bpy.types.SpaceView3D.draw_handler_remove(_handle, 'WINDOW')
        _handle = None
