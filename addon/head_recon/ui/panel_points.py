"""Sub-panels of the Head Recon tab: the scan and base mesh, and the feature points."""

import bpy

from .. import core
from ..blender import feature_empties
from .panel import SubPanel


class HEADRECON_PT_scan(SubPanel, bpy.types.Panel):
    """The scan to fit and the base mesh whose topology the result has"""

    bl_idname = "HEADRECON_PT_scan"
    bl_label = "Scan and Base Mesh"
    bl_options = {'DEFAULT_CLOSED'}  # the main panel shows the scan; this is for changing it

    def draw(self, context):
        settings = context.scene.head_recon
        layout = self.layout
        layout.enabled = core.native.available()

        column = layout.column(align=True)
        column.label(text="Scan")
        column.prop(settings, "scan_object", text="")
        row = column.row(align=True)
        row.operator("head_recon.import_scan", text="Import", icon='IMPORT')
        row.operator("head_recon.use_active_scan", text="Use Active", icon='RESTRICT_SELECT_OFF')

        layout.separator()
        column = layout.column(align=True)
        column.label(text="Base Mesh")
        column.prop(settings, "template_object", text="")
        column.prop(settings, "template_json", text="")
        row = column.row(align=True)
        row.operator("head_recon.add_generic_head", text="Generic", icon='USER')
        row.operator("head_recon.use_base_mesh", text="Use Active", icon='RESTRICT_SELECT_OFF')
        layout.operator("head_recon.mesh_info", icon='INFO')


class HEADRECON_PT_points(SubPanel, bpy.types.Panel):
    """Feature points as empties on the scan"""

    bl_idname = "HEADRECON_PT_points"
    bl_label = "Feature Points"

    def draw(self, context):
        settings = context.scene.head_recon
        layout = self.layout
        layout.enabled = core.native.available()
        scan = settings.scan_object
        collection = feature_empties.points_collection(scan) if scan is not None else None

        column = layout.column(align=True)
        column.label(text="Landmarks (optional)")
        column.prop(settings, "landmarks_file", text="")
        row = layout.row()
        row.scale_y = 1.4
        row.enabled = scan is not None
        row.operator("head_recon.place_feature_points", icon='EMPTY_AXIS')
        row = layout.row(align=True)
        row.enabled = scan is not None
        row.operator("head_recon.detect_landmarks", text="Detect Landmarks", icon='SHADERFX')
        row.operator("head_recon.click_five_points", text="Click Five Points", icon='RESTRICT_SELECT_OFF')

        if scan is None:
            layout.label(text="Pick or import a scan first", icon='INFO')
            return
        if collection is None:
            layout.label(text="No feature points yet", icon='INFO')
            return

        kinds = feature_empties.counts(collection)
        layout.label(text=f"{sum(kinds.values())} points: {kinds['key']} key + {kinds['derived'] + kinds['back']}",
                     icon='OUTLINER_COLLECTION')
        visible = feature_empties.points_visible(context.view_layer, collection)
        row = layout.row(align=True)
        row.operator("head_recon.show_points", text="Hide" if visible else "Show",
                     icon='HIDE_OFF' if visible else 'HIDE_ON').show = not visible
        row.prop(settings, "show_point_labels", toggle=True)
        row.prop(settings, "show_derived_points", text="Derived", toggle=True)

        self._draw_key_list(layout, collection, context)

        column = layout.column(align=True)
        column.prop(settings, "symmetric_eyes", icon='MOD_MIRROR')
        column.prop(settings, "back_of_head_proportion", slider=True)
        layout.operator("head_recon.stand_scan_up", icon='ORIENTATION_GLOBAL')
        row = layout.row(align=True)
        row.operator("head_recon.frame_feature_views", text="Front", icon='VIEW_ORTHO').view = 'FRONT'
        row.operator("head_recon.frame_feature_views", text="Side").view = 'SIDE'
        row.operator("head_recon.split_front_side", text="Split")

        row = layout.row(align=True)
        row.operator("head_recon.load_landmarks", text="Load", icon='FILEBROWSER')
        row.operator("head_recon.save_landmarks", text="Save", icon='FILE_TICK')

    @staticmethod
    def _draw_key_list(layout, collection, context):
        """The 20 key points as buttons: a click selects the point and centres the view on it."""
        from ..blender import pins
        names = sorted(o[feature_empties.POINT_PROP] for o in collection.objects
                       if o.get(feature_empties.KIND_PROP) == feature_empties.KEY)
        active = context.active_object
        active_name = active.get(feature_empties.POINT_PROP) if active is not None else None
        box = layout.box()
        box.label(text="Key Points", icon='PIVOT_INDIVIDUAL')
        grid = box.grid_flow(row_major=True, columns=2, even_columns=True, align=True)
        for name in names:
            grid.operator("head_recon.select_point", text=pins.short_label(name),
                          depress=name == active_name).name = name
