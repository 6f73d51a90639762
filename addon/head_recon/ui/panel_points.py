"""Sub-panels of the Head Recon tab: the scan and base mesh, and the feature points."""

import bpy

from .. import core
from ..blender import feature_empties
from .panel import SubPanel


class HEADRECON_PT_scan(SubPanel, bpy.types.Panel):
    """The scan to fit and the base mesh whose topology the result has"""

    bl_idname = "HEADRECON_PT_scan"
    bl_label = "Scan and Base Mesh"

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

        if scan is None:
            layout.label(text="Pick or import a scan first", icon='INFO')
            return
        if collection is None:
            layout.label(text=f"No feature points on '{scan.name}' yet", icon='INFO')
            return

        kinds = {}
        for obj in collection.objects:
            kind = obj.get(feature_empties.KIND_PROP)
            kinds[kind] = kinds.get(kind, 0) + 1
        total = sum(kinds.get(k, 0) for k in (feature_empties.KEY, feature_empties.DERIVED, feature_empties.BACK))
        layout.label(text=f"{total} points, {kinds.get(feature_empties.KEY, 0)} key", icon='OUTLINER_COLLECTION')

        column = layout.column(align=True)
        column.prop(settings, "symmetric_eyes", icon='MOD_MIRROR')
        column.prop(settings, "back_of_head_proportion", slider=True)
        layout.operator("head_recon.stand_scan_up", icon='ORIENTATION_GLOBAL')
        row = layout.row(align=True)
        row.operator("head_recon.frame_feature_views", text="Front", icon='VIEW_ORTHO').view = 'FRONT'
        row.operator("head_recon.frame_feature_views", text="Side").view = 'SIDE'

        row = layout.row(align=True)
        row.operator("head_recon.load_landmarks", text="Load", icon='FILEBROWSER')
        row.operator("head_recon.save_landmarks", text="Save", icon='FILE_TICK')
