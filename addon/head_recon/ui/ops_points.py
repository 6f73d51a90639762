"""Operators for the scan, the base mesh and the feature-point empties."""

import os

import bpy
from bpy.props import BoolProperty, EnumProperty, StringProperty
from mathutils import Vector

from ..blender import feature_empties, scan_import, viewport
from ..core import feature_layout
from ..core.errors import HeadReconError, InputError
from .operators import HeadReconOperator, active_mesh_object, clear_error, set_message


def _settings(context):
    return context.scene.head_recon


def _layout(context):
    return feature_layout.layout_for(bpy.path.abspath(_settings(context).template_json))


def _picked_scan(context):
    scan = _settings(context).scan_object
    if scan is None:
        raise InputError("No scan picked: import a scan or pick one in the Head Recon panel.")
    if scan.type != 'MESH':
        raise InputError(f"The scan '{scan.name}' is not a mesh ({scan.type.lower()}).")
    return scan


def _select_only(context, obj):
    for other in context.view_layer.objects:
        other.select_set(False)
    obj.select_set(True)
    context.view_layer.objects.active = obj


def _use_base_mesh(context, obj, layout):
    settings = _settings(context)
    settings.template_object = obj
    settings.template_json = layout.json_path


def _points_of(scan, what_to_do):
    """The scan's feature-point collection; InputError saying `what_to_do` when it has none."""
    collection = feature_empties.points_collection(scan)
    if collection is None:
        raise InputError(what_to_do)
    return collection


def _place_points(context, read_landmarks, stand_up=False):
    """Places the feature points on the picked scan from read_landmarks(scan, layout) (None: a first guess).

    With few points (five: most key points estimated), or with stand_up, the scan is stood up from the points given
    first.

    Returns (scan, layout, landmarks, collection).
    """
    scan = _picked_scan(context)
    layout = _layout(context)
    landmarks = read_landmarks(scan, layout)
    if landmarks is not None and (stand_up or feature_empties.needs_standing_up(landmarks, layout)):
        # Few points (five): the face's pose comes from them; the rest is estimated and snapped in the views.
        given = {n: p for n, p in landmarks.items() if n not in landmarks.estimated}
        feature_empties.stand_up_from(scan, layout, given)
        context.view_layer.update()
    collection = feature_empties.place_feature_points(context.scene, scan, layout, landmarks)
    return scan, layout, landmarks, collection


class _UndoOperator(HeadReconOperator):
    """An operator that changes the scene: one undo step each time it runs."""

    bl_options = {'REGISTER', 'UNDO'}


class _FileOperator(_UndoOperator):
    filepath: StringProperty(subtype='FILE_PATH', options={'SKIP_SAVE'})

    def invoke(self, context, _event):
        context.window_manager.fileselect_add(self)
        return {'RUNNING_MODAL'}

    def path(self):
        if not self.filepath:
            raise InputError("No file chosen.")
        return bpy.path.abspath(self.filepath)


UNIT_NAMES = {"m": "metres", "cm": "centimetres", "mm": "millimetres"}


class HEADRECON_OT_import_scan(_FileOperator):
    """Import a face scan (OBJ, PLY or STL mesh or point cloud) at real size, use it as the scan and frame it"""

    bl_idname = "head_recon.import_scan"
    bl_label = "Import Face Scan"

    filter_glob: StringProperty(default="*.obj;*.ply;*.stl", options={'HIDDEN'})
    y_up: BoolProperty(name="Y Up", default=True,
                       description="The file is y up (most scanners): stand it up in Blender (z up)")
    unit: EnumProperty(
        name="Unit", default='AUTO',
        items=(('AUTO', "Automatic", "Tell the unit from the scan's size (a head is about 0.2 m across)"),
               ('MM', "Millimetres", "The file's coordinates are millimetres"),
               ('CM', "Centimetres", "The file's coordinates are centimetres"),
               ('M', "Metres", "The file's coordinates are metres")),
        description="The length unit of the file's coordinates; the scan is scaled to show at real size")

    def run(self, context):
        unit = "auto" if self.unit == 'AUTO' else self.unit.lower()
        obj = scan_import.import_scan(self.path(), context.scene.collection, y_up=self.y_up, unit=unit)
        _settings(context).scan_object = obj
        _select_only(context, obj)
        context.view_layer.update()
        frame_views(context, obj, views=[FRONT_VIEW])
        kind = "points" if len(obj.data.polygons) == 0 else f"{len(obj.data.polygons)} faces"
        how = " (told from its size)" if self.unit == 'AUTO' else ""
        self.report({'INFO'}, f"Imported '{obj.name}': {len(obj.data.vertices)} vertices, {kind}, "
                              f"in {UNIT_NAMES[obj['head_recon_unit']]}{how}")
        return {'FINISHED'}


class HEADRECON_OT_use_active_scan(_UndoOperator):
    """Use the active mesh object as the scan"""

    bl_idname = "head_recon.use_active_scan"
    bl_label = "Use Active as Scan"

    def run(self, context):
        obj = active_mesh_object(context)
        if feature_empties.POINT_PROP in obj:
            raise InputError(f"'{obj.name}' is a feature point, not a scan.")
        _settings(context).scan_object = obj
        self.report({'INFO'}, f"Scan: '{obj.name}'")
        return {'FINISHED'}


class HEADRECON_OT_add_generic_head(_UndoOperator):
    """Add the base mesh of the template (the generic head unless another template JSON is set) and use it"""

    bl_idname = "head_recon.add_generic_head"
    bl_label = "Add Generic Head"

    def run(self, context):
        layout = _layout(context)
        obj = scan_import.build_template_object(layout, context.scene.collection)
        _use_base_mesh(context, obj, layout)
        self.report({'INFO'}, f"Added '{obj.name}' ({len(obj.data.vertices)} vertices, "
                              f"{len(obj.vertex_groups)} vertex groups)")
        return {'FINISHED'}


class HEADRECON_OT_use_base_mesh(_FileOperator):
    """Use the active mesh as the base mesh, with its feature-point JSON (head_recon.template)"""

    bl_idname = "head_recon.use_base_mesh"
    bl_label = "Use Active as Base Mesh"

    filter_glob: StringProperty(default="*.json", options={'HIDDEN'})

    def run(self, context):
        obj = active_mesh_object(context)
        path = self.path()
        layout = feature_layout.layout_for(path)
        scan_import.check_base_mesh(obj, layout)
        _use_base_mesh(context, obj, layout)
        self.report({'INFO'}, f"Base mesh: '{obj.name}' with {os.path.basename(path)}")
        return {'FINISHED'}


FRONT_VIEW = viewport.FRONT_VIEW  # numpad 1
SIDE_VIEW = viewport.SIDE_VIEW  # numpad 3


def frame_views(context, obj, views=(FRONT_VIEW, SIDE_VIEW)):
    """Front view in the first 3D viewport, side view (numpad 3) in the second (or `views`: one rotation per 3D
    viewport in order, the last for the rest), framing the object, in the window's screen."""
    if context.screen is None:
        return
    viewport.frame([obj], views=views, screen=context.screen)


class HEADRECON_OT_place_feature_points(_UndoOperator):
    """Create the feature-point empties on the scan: key points from the landmark file if one is set, else a first guess from the scan's bounds"""

    bl_idname = "head_recon.place_feature_points"
    bl_label = "Place Feature Points"

    def run(self, context):
        landmarks_file = _settings(context).landmarks_file

        def read_landmarks(scan, layout):
            if not landmarks_file:
                return None
            return feature_empties.read_landmark_file(bpy.path.abspath(landmarks_file), layout, scan)

        scan, layout, landmarks, collection = _place_points(context, read_landmarks)
        frame_views(context, scan)
        source = "the landmark file" if landmarks is not None else "a first guess from the scan's shape"
        self.report({'INFO'}, f"Placed {feature_empties.count_text(collection)} on '{scan.name}' from {source}")
        return {'FINISHED'}


def detection_message(scan, layout, landmarks, collection, result, names=False):
    """What Detect Landmarks found: the key points detected, the feature points placed, how many are marked (check)
    or estimated (with their short names if `names`) and the landmark JSON's full path."""
    from ..blender import pins
    detection = result.doc["detection"]
    how = detection["method"]

    def listed(points):
        return f": {', '.join(pins.short_label(n) for n in sorted(points))}" if names else ""
    keys = len(layout.key_names)
    parts = [f"Detected {keys - len(landmarks.estimated)} of {keys} key points on '{scan.name}' ({how}, "
             f"{detection['seconds'].get('total', 0.0):.1f} s), placed {sum(feature_empties.counts(collection).values())} "
             f"feature points"]
    if landmarks.review:
        parts.append(f"{len(landmarks.review)} marked (check){listed(landmarks.review)}"
                     + ("" if names else ": look at them and move any that is off"))
    else:
        parts.append("none to check")
    if landmarks.estimated:
        parts.append(f"{len(landmarks.estimated)} not found, estimated (est.){listed(landmarks.estimated)}")
    if how != "mediapipe":
        parts.append("no face was seen: every point is a guess from the scan's shape")
    parts.append(f"saved {result.json_path}")
    return "; ".join(parts)


class HEADRECON_OT_detect_landmarks(_UndoOperator):
    """Find the face on the scan and place every key point at once (MediaPipe's face landmarks, rendered views cast back onto the scan), standing the scan up from them; points it is unsure of are marked (check)"""

    bl_idname = "head_recon.detect_landmarks"
    bl_label = "Detect Landmarks"

    def run(self, context):
        try:
            return self._detect(context)
        except (HeadReconError, ValueError, RuntimeError) as exc:
            set_message(context, f"Detect Landmarks: {exc}", True)
            raise

    def _detect(self, context):
        from ..blender import detect
        found = {}

        def read_landmarks(scan, layout):
            found["result"] = detect.detect_on_scan(scan, layout)
            return found["result"].points

        scan, layout, landmarks, collection = _place_points(context, read_landmarks, stand_up=True)
        result = found["result"]
        _settings(context).landmarks_file = result.json_path
        frame_views(context, scan)
        message = (scan, layout, landmarks, collection, result)
        set_message(context, detection_message(*message))  # the panel's box: the names are in the viewport
        self.report({'WARNING'} if result.doc["detection"]["method"] != "mediapipe" else {'INFO'},
                    detection_message(*message, names=True))
        return {'FINISHED'}


class HEADRECON_OT_frame_feature_views(HeadReconOperator):
    """Frame the scan orthographically: front view (numpad 1) in the first 3D viewport and side view (numpad 3) in a second, or one of them"""

    bl_idname = "head_recon.frame_feature_views"
    bl_label = "Front and Side Views"
    bl_options = {'REGISTER'}

    view: EnumProperty(
        name="View", default='BOTH',
        items=(('BOTH', "Front and Side", "Front view in the first 3D viewport, side view in the second"),
               ('FRONT', "Front", "Front view (numpad 1) in every 3D viewport"),
               ('SIDE', "Side", "Side view from the subject's left (numpad 3) in every 3D viewport")))

    def run(self, context):
        scan = _picked_scan(context)
        if self.view == 'BOTH':
            frame_views(context, scan)
        else:
            rotation = FRONT_VIEW if self.view == 'FRONT' else SIDE_VIEW
            frame_views(context, scan, views=[rotation])
        return {'FINISHED'}


class HEADRECON_OT_stand_scan_up(_UndoOperator):
    """Turn, move and scale the scan object (not its mesh) so that its face, registered by the key points, stands like the generic head in the front and side views"""

    bl_idname = "head_recon.stand_scan_up"
    bl_label = "Stand Scan Up"

    def run(self, context):
        scan = _picked_scan(context)
        collection = _points_of(scan, "Place or load the feature points first: the key points give the face's pose.")
        scale = feature_empties.stand_scan_up(collection)
        context.view_layer.update()
        frame_views(context, scan)
        self.report({'INFO'}, f"'{scan.name}' stands up, scaled by {scale:.4g}")
        return {'FINISHED'}


class HEADRECON_OT_load_landmarks(_FileOperator):
    """Move the feature points to a landmark file's points (project JSON, iBUG-68/51 JSON, ljson, npy, csv) in the scan's frame"""

    bl_idname = "head_recon.load_landmarks"
    bl_label = "Load Landmarks"

    filter_glob: StringProperty(default="*.json;*.ljson;*.npy;*.csv;*.txt", options={'HIDDEN'})

    def run(self, context):
        _, _, points, collection = _place_points(
            context, lambda scan, layout: feature_empties.read_landmark_file(self.path(), layout, scan))
        _settings(context).landmarks_file = self.filepath
        self.report({'INFO'}, f"Loaded {len(points)} points from {os.path.basename(self.path())}: "
                              f"{feature_empties.count_text(collection)}")
        return {'FINISHED'}


class HEADRECON_OT_save_landmarks(_FileOperator):
    """Save the feature points (scan frame) as the project's landmark JSON or as an iBUG-68 JSON list"""

    bl_idname = "head_recon.save_landmarks"
    bl_label = "Save Landmarks"

    filter_glob: StringProperty(default="*.json", options={'HIDDEN'})
    file_format: EnumProperty(
        name="Format", default='JSON',
        items=(('JSON', "Head Recon JSON", "The 128 face feature points by name (the back of the head follows them)"),
               ('IBUG68', "iBUG-68", "The 68 iBUG points as a JSON list of [x, y, z]")))

    def run(self, context):
        path = self.path()
        if not path.lower().endswith(".json"):
            path += ".json"
        collection = _points_of(_picked_scan(context), "No feature points to save: press Place Feature Points first.")
        feature_empties.save_landmark_file(path, collection, self.file_format)
        self.report({'INFO'}, f"Saved {os.path.basename(path)}")
        return {'FINISHED'}


FIVE_PROMPTS = ("the subject's RIGHT eye, outer corner", "the subject's LEFT eye, outer corner", "the nose tip",
                "the RIGHT mouth corner", "the LEFT mouth corner")


def _view_under_mouse(context, event):
    """(region, region_3d, x, y in the region) of the 3D Viewport main region under the mouse, or None."""
    for area in context.screen.areas:
        if area.type != 'VIEW_3D':
            continue
        for region in area.regions:
            if region.type == 'WINDOW' and region.x <= event.mouse_x < region.x + region.width \
                    and region.y <= event.mouse_y < region.y + region.height:
                return region, area.spaces.active.region_3d, event.mouse_x - region.x, event.mouse_y - region.y
    return None


def scan_point_under(scan, region, r3d, xy):
    """The scan's surface point (local frame) under region pixel `xy`, or None."""
    from bpy_extras import view3d_utils
    origin = view3d_utils.region_2d_to_origin_3d(region, r3d, xy)
    direction = view3d_utils.region_2d_to_vector_3d(region, r3d, xy)
    to_local = scan.matrix_world.inverted()
    local_origin = to_local @ origin
    local_direction = (to_local.to_3x3() @ direction).normalized()
    hit, location, _, _ = scan.ray_cast(local_origin, local_direction)
    return tuple(location) if hit else None


class HEADRECON_OT_click_five_points(bpy.types.Operator):
    """Click five points on the scan: the subject's right then left eye outer corner, the nose tip, the right then left mouth corner. The scan is stood up from them and the other feature points are estimated and snapped onto it. Backspace takes a click back, Esc cancels"""

    bl_idname = "head_recon.click_five_points"
    bl_label = "Click Five Points"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        return context.screen is not None and any(a.type == 'VIEW_3D' for a in context.screen.areas)

    def _prompt(self, context):
        text = (f"Head Recon: click {FIVE_PROMPTS[len(self._points)]} ({len(self._points) + 1} of 5)"
                "   Backspace: back   Esc: cancel   (the view can be turned and zoomed meanwhile)")
        for area in context.screen.areas:
            if area.type == 'VIEW_3D':
                area.header_text_set(text)
                area.tag_redraw()

    def _end(self, context):
        from ..blender import pins
        pins.pending.clear()
        for area in context.screen.areas:
            if area.type == 'VIEW_3D':
                area.header_text_set(None)
                area.tag_redraw()

    def invoke(self, context, _event):
        try:
            scan = _picked_scan(context)
        except InputError as exc:
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}
        if len(scan.data.polygons) == 0:
            self.report({'ERROR'}, f"'{scan.name}' is a point cloud: load a five-point landmark file instead.")
            return {'CANCELLED'}
        self._scan_name = scan.name
        self._points = []
        from ..blender import pins
        pins.pending.clear()
        self._prompt(context)
        context.window_manager.modal_handler_add(self)
        return {'RUNNING_MODAL'}

    def modal(self, context, event):
        from ..blender import pins
        scan = bpy.data.objects.get(self._scan_name)
        if scan is None or event.type in {'ESC', 'RIGHTMOUSE'} and event.value == 'PRESS':
            self._end(context)
            self.report({'INFO'}, "Five points cancelled.")
            return {'CANCELLED'}
        if event.type == 'BACK_SPACE' and event.value == 'PRESS' and self._points:
            self._points.pop()
            pins.pending.pop()
            self._prompt(context)
            return {'RUNNING_MODAL'}
        if event.type != 'LEFTMOUSE' or event.value != 'PRESS':
            return {'PASS_THROUGH'}  # navigation goes on
        view = _view_under_mouse(context, event)
        if view is None:
            return {'PASS_THROUGH'}  # a click in the sidebar or elsewhere
        region, r3d, x, y = view
        point = scan_point_under(scan, region, r3d, (x, y))
        if point is None:
            self.report({'WARNING'}, "That click missed the scan: click on its surface.")
            return {'RUNNING_MODAL'}
        self._points.append(point)
        pins.pending.append((scan.matrix_world @ Vector(point), str(len(self._points))))
        if len(self._points) < 5:
            self._prompt(context)
            return {'RUNNING_MODAL'}
        self._end(context)
        try:
            count = place_from_five(context, scan, self._points)
        except (HeadReconError, ValueError, RuntimeError) as exc:
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}
        clear_error(context)
        self.report({'INFO'}, f"Stood '{scan.name}' up from five points; {count}")
        return {'FINISHED'}


def place_from_five(context, scan, points):
    """Stands the scan up from five clicked points (scan frame, FIVE_POINTS order; left and right swapped if
    clicked the other way round), estimates and snaps the other feature points; returns the count text."""
    from ..blender.mesh import mesh_to_arrays
    V, _ = mesh_to_arrays(scan)
    named = feature_layout.five_points_facing(points, V.mean(axis=0))

    def read(_scan, layout):
        completed, estimated = layout.estimate_key_points(named)
        out = feature_empties.LandmarkPoints(completed)
        out.estimated = estimated
        return out

    _, _, _, collection = _place_points(context, read)
    frame_views(context, scan)
    return feature_empties.count_text(collection)


class HEADRECON_OT_select_point(HeadReconOperator):
    """Select this feature point and centre the view on it (G moves it along the view; it snaps onto the scan)"""

    bl_idname = "head_recon.select_point"
    bl_label = "Select Feature Point"
    bl_options = {'REGISTER', 'UNDO'}

    name: StringProperty(name="Point", description="The feature point's name, e.g. nose_tip")

    def run(self, context):
        scan = _picked_scan(context)
        collection = _points_of(scan, "No feature points yet: press Place Feature Points first.")
        obj = feature_empties.select_point(context.view_layer, collection, self.name)
        size = feature_empties.face_size(collection)
        if context.screen is not None and size > 0:
            viewport.focus(obj.matrix_world.translation, size, screen=context.screen)
        return {'FINISHED'}


class HEADRECON_OT_show_points(HeadReconOperator):
    """Show or hide the scan's feature points"""

    bl_idname = "head_recon.show_points"
    bl_label = "Show Feature Points"
    bl_options = {'REGISTER', 'UNDO'}

    show: BoolProperty(name="Show", default=True)

    def run(self, context):
        collection = _points_of(_picked_scan(context), "No feature points yet: press Place Feature Points first.")
        feature_empties.set_points_visible(context.view_layer, collection, self.show)
        return {'FINISHED'}


class HEADRECON_OT_split_front_side(HeadReconOperator):
    """Split the 3D Viewport in two, front view (numpad 1) on the left and side view (numpad 3) on the right, both framing the scan"""

    bl_idname = "head_recon.split_front_side"
    bl_label = "Split Front and Side"
    bl_options = {'REGISTER'}

    @classmethod
    def poll(cls, context):
        return context.screen is not None and any(a.type == 'VIEW_3D' for a in context.screen.areas)

    def run(self, context):
        scan = _picked_scan(context)
        areas = [a for a in context.screen.areas if a.type == 'VIEW_3D']
        if len(areas) == 1:
            area = areas[0]
            region = next(r for r in area.regions if r.type == 'WINDOW')
            with context.temp_override(window=context.window, screen=context.screen, area=area, region=region):
                bpy.ops.screen.area_split(direction='VERTICAL', factor=0.5)
        frame_views(context, scan)
        return {'FINISHED'}


classes = (
    HEADRECON_OT_import_scan,
    HEADRECON_OT_use_active_scan,
    HEADRECON_OT_add_generic_head,
    HEADRECON_OT_use_base_mesh,
    HEADRECON_OT_place_feature_points,
    HEADRECON_OT_detect_landmarks,
    HEADRECON_OT_frame_feature_views,
    HEADRECON_OT_stand_scan_up,
    HEADRECON_OT_load_landmarks,
    HEADRECON_OT_save_landmarks,
    HEADRECON_OT_select_point,
    HEADRECON_OT_show_points,
    HEADRECON_OT_click_five_points,
    HEADRECON_OT_split_front_side,
)
