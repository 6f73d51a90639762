"""The Head Recon tab in the 3D Viewport's sidebar (N panel)."""

import textwrap

import bpy

from .. import core


def _wrap_width(context):
    """Characters that fit across the region at the current UI scale."""
    region = getattr(context, "region", None)
    width = region.width if region is not None and region.width > 1 else 300
    scale = context.preferences.system.ui_scale if context.preferences else 1.0
    # About 8.5 px per character of the UI font, less the box margins and an icon column.
    return max(16, int((width - 50 * scale) / (8.5 * scale)))


def _label_wrapped(layout, text, width, icon='NONE'):
    column = layout.column(align=True)
    for index, line in enumerate(textwrap.wrap(text, width) or [""]):
        column.label(text=line, icon=icon if index == 0 else 'BLANK1' if icon != 'NONE' else 'NONE')


class HEADRECON_PT_main(bpy.types.Panel):
    """Head Recon: native core status and mesh tools"""

    bl_idname = "HEADRECON_PT_main"
    bl_label = "Head Recon"
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "Head Recon"

    def draw(self, context):
        layout = self.layout
        width = _wrap_width(context)
        ok, lines = core.native.status()

        if ok:
            column = layout.column(align=True)
            column.label(text=lines[0], icon='CHECKMARK')
            for line in lines[1:]:
                column.label(text=line, icon='BLANK1')
        else:
            box = layout.box()
            box.alert = True
            box.label(text=lines[0], icon='ERROR')
            box.alert = False
            for line in lines[1:]:
                icon = 'CONSOLE' if core.native.BUILD_COMMAND in line else 'BLANK1'
                _label_wrapped(box, line, width, icon=icon)
            box.operator("head_recon.check_native", icon='FILE_REFRESH')

        layout.separator()
        column = layout.column(align=True)
        column.label(text="Inspect", icon='VIEWZOOM')
        row = column.row()
        row.enabled = ok
        row.operator("head_recon.mesh_info", icon='INFO')
