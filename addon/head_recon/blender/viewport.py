"""The 3D Viewports as the add-on sets them: framing objects, the heat map's shading, the scan beside the result.

Works on every screen in the file (bpy.data.screens), so a .blend written in the
background opens framed and shaded the same way as in a window.
"""

import bpy
from mathutils import Euler, Vector

FRONT_VIEW = Euler((1.5707963267948966, 0.0, 0.0)).to_quaternion()  # numpad 1
SIDE_VIEW = Euler((1.5707963267948966, 0.0, 1.5707963267948966)).to_quaternion()  # numpad 3
# Solid shading's colour: the active colour attribute (the heat map) or the material's.
HEAT_MAP_COLOUR_TYPE = 'VERTEX'
PLAIN_COLOUR_TYPE = 'MATERIAL'


def view3d_spaces(screen=None):
    """[(area, space)] of the 3D Viewports of `screen`, or of every screen in the file."""
    screens = [screen] if screen is not None else list(bpy.data.screens)
    return [(area, area.spaces.active) for s in screens for area in s.areas if area.type == 'VIEW_3D']


def bounds(objects):
    """(centre, size) of the objects' world bounding boxes: size is the largest diagonal, 1 for no objects."""
    corners = [obj.matrix_world @ Vector(c) for obj in objects for c in obj.bound_box]
    if not corners:
        return Vector(), 1.0
    lo = Vector([min(c[i] for c in corners) for i in range(3)])
    hi = Vector([max(c[i] for c in corners) for i in range(3)])
    return (lo + hi) / 2.0, ((hi - lo).length or 1.0)


def frame(objects, views=None, screen=None, ortho=True):
    """Points the 3D Viewports at the objects: front view in the first, side view in the second (or one rotation per
    viewport from `views`), the whole bounding box in view.

    Relationship lines are hidden there: every feature-point empty is a child of its scan,
    and the lines to the scan's origin would cross the face.
    """
    centre, size = bounds(objects)
    views = list(views) if views is not None else [FRONT_VIEW, SIDE_VIEW]
    for index, (area, space) in enumerate(view3d_spaces(screen)):
        r3d = space.region_3d
        if r3d is None:
            continue
        r3d.view_perspective = 'ORTHO' if ortho else 'PERSP'
        r3d.view_rotation = views[min(index, len(views) - 1)]
        r3d.view_location = centre
        r3d.view_distance = 0.8 * size
        space.overlay.show_relationship_lines = False
        space.clip_start = min(space.clip_start, size / 100.0)
        area.tag_redraw()


def focus(location, size, screen=None):
    """Centres the 3D Viewports on a world location, no farther out than 1.5 `size` (the view keeps its rotation)."""
    for area, space in view3d_spaces(screen):
        r3d = space.region_3d
        if r3d is None:
            continue
        r3d.view_location = location
        r3d.view_distance = min(r3d.view_distance, 1.5 * size)
        area.tag_redraw()


def show_heat_map(on, screen=None):
    """Solid shading coloured by the active colour attribute (the fit's heat map) in the 3D Viewports, or by material."""
    for area, space in view3d_spaces(screen):
        shading = space.shading
        if on:
            shading.type = 'SOLID'
            shading.color_type = HEAT_MAP_COLOUR_TYPE
        elif shading.color_type == HEAT_MAP_COLOUR_TYPE:
            shading.color_type = PLAIN_COLOUR_TYPE
        area.tag_redraw()


def heat_map_shown(screen=None):
    """True when a 3D Viewport shows solid shading by colour attribute."""
    return any(space.shading.type == 'SOLID' and space.shading.color_type == HEAT_MAP_COLOUR_TYPE
               for _, space in view3d_spaces(screen))


def set_scan_display(scan, how):
    """'WIRE': the scan drawn as wire (the result reads through it), 'HIDE': hidden, 'KEEP': as it was."""
    if scan is None or how == 'KEEP':
        return
    if how == 'WIRE':
        scan.display_type = 'WIRE'
        scan.hide_set(False)
    elif how == 'HIDE':
        scan.hide_set(True)


def select_only(view_layer, obj):
    """Selects `obj` alone and makes it active."""
    for other in view_layer.objects:
        if other.select_get():
            other.select_set(False)
    if obj.name in view_layer.objects:
        obj.hide_set(False)
        obj.select_set(True)
    view_layer.objects.active = obj
