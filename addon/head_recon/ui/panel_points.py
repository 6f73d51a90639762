"""Sub-panels of the Head Recon tab: the scan and base mesh, and the feature points."""

import bpy

from .. import core
from ..blender import feature_empties


class HEADRECON_PT_scan(bpy.types.Panel):
    """The scan to fit and the base mesh whose topology the result has"""

    bl_idname = "HEADRECON_PT_scan"
    bl_label = "Scan and Base Mesh"
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "Head Recon"
    bl_parent_id = "HEADRECON_PT_main"

    def draw(self, context):
        settings = context.scene.head_recon
        layout = self.layout
        layout.enabled = core.native.available()

        column = layout.column(align=True)
        column.prop(settings, "scan_object", icon='OUTLINER_OB_MESH')
        row = column.row(align=True)
        row.operator("head_recon.import_scan", icon='IMPORT')
        row.operator("head_recon.use_active_scan", text="Use Active", icon='RESTRICT_SELECT_OFF')

        layout.separator()
        column = layout.column(align=True)
        column.prop(settings, "template_object")
        column.prop(settings, "template_json", text="JSON")
        row = column.row(align=True)
        row.operator("head_recon.add_generic_head", icon='USER')
        row.operator("head_recon.use_base_mesh", text="Use Active", icon='RESTRICT_SELECT_OFF')


class HEADRECON_PT_points(bpy.types.Panel):
    """Feature points as empties on the scan"""

    bl_idname = "HEADRECON_PT_points"
    bl_label = "Feature Points"
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "Head Recon"
    bl_parent_id = "HEADRECON_PT_main"

    def draw(self, context):
        settings = context.scene.head_recon
        layout = self.layout
        layout.enabled = core.native.available()
        scan = settings.scan_object
        collection = feature_empties.points_collection(scan) if scan is not None else None

        layout.prop(settings, "landmarks_file", text="First Guess")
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
        layout.label(text=f"{kinds.get(feature_empties.KEY, 0)} key, {kinds.get(feature_empties.DERIVED, 0)} derived, "
                          f"{kinds.get(feature_empties.BACK, 0)} back points", icon='OUTLINER_COLLECTION')

        column = layout.column(align=True)
        column.prop(settings, "symmetric_eyes", icon='MOD_MIRROR')
        column.prop(settings, "back_of_head_proportion", slider=True)
        row = layout.row(align=True)
        row.operator("head_recon.stand_scan_up", icon='ORIENTATION_GLOBAL')
        row.operator("head_recon.frame_feature_views", text="Front and Side", icon='VIEW_ORTHO')

        row = layout.row(align=True)
        row.operator("head_recon.load_landmarks", icon='FILEBROWSER')
        row.operator("head_recon.save_landmarks", icon='FILE_TICK')
