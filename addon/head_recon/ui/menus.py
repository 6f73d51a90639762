"""Menu entries, so the operators are where Blender users look and F3 (menu search) finds them:
File > Import > Face Scan, and Object > Head Recon."""

import bpy


class HEADRECON_MT_object(bpy.types.Menu):
    """Head Recon's steps, in the order they are used"""

    bl_idname = "HEADRECON_MT_object"
    bl_label = "Head Recon"

    def draw(self, context):
        layout = self.layout
        layout.operator("head_recon.import_scan", icon='IMPORT')
        layout.operator("head_recon.use_active_scan")
        layout.operator("head_recon.add_generic_head")
        layout.separator()
        layout.operator("head_recon.place_feature_points", icon='EMPTY_AXIS')
        layout.operator("head_recon.click_five_points")
        layout.operator("head_recon.load_landmarks")
        layout.operator("head_recon.save_landmarks")
        layout.operator("head_recon.stand_scan_up")
        layout.operator("head_recon.frame_feature_views")
        layout.operator("head_recon.split_front_side")
        layout.separator()
        layout.operator("head_recon.fit_head", icon='MOD_SHRINKWRAP')
        layout.operator("head_recon.cancel_fit")
        if hasattr(context.scene, "head_recon_fit"):
            layout.prop(context.scene.head_recon_fit, "show_heat_map")
        layout.separator()
        layout.operator("head_recon.mesh_info")


def _import_entry(self, _context):
    self.layout.operator("head_recon.import_scan", text="Face Scan (.obj, .ply, .stl)")


def _object_entry(self, _context):
    self.layout.separator()
    self.layout.menu(HEADRECON_MT_object.bl_idname)


classes = (HEADRECON_MT_object,)
_ENTRIES = (("TOPBAR_MT_file_import", _import_entry), ("VIEW3D_MT_object", _object_entry))


def add():
    """Appends the entries to Blender's menus (the menu class must be registered first)."""
    for menu, entry in _ENTRIES:
        getattr(bpy.types, menu).append(entry)


def remove():
    for menu, entry in _ENTRIES:
        getattr(bpy.types, menu).remove(entry)
