"""The Head Recon tab in the 3D Viewport's sidebar (N panel)."""

import textwrap

import bpy

from .. import core
from ..core import feature_layout


def wrap_width(context, pixels_per_character=8.5):
    """Characters that fit across the region at the current UI scale.

    About 8.5 px per character of the UI font (less for mostly lower-case text), less the
    box margins and an icon column.
    """
    region = getattr(context, "region", None)
    width = region.width if region is not None and region.width > 1 else 300
    scale = context.preferences.system.ui_scale if context.preferences else 1.0
    return max(16, int((width - 50 * scale) / (pixels_per_character * scale)))


def label_wrapped(layout, text, width, icon='NONE'):
    """`text` as labels of at most `width` characters; the icon on the first, a blank icon column below it."""
    column = layout.column(align=True)
    for index, line in enumerate(textwrap.wrap(text, width) or [""]):
        column.label(text=line, icon=icon if index == 0 else 'BLANK1' if icon != 'NONE' else 'NONE')


class SidebarPanel:
    """Mixin: a panel in the Head Recon tab of the 3D Viewport's sidebar."""

    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "Head Recon"


class SubPanel(SidebarPanel):
    """Mixin: a sub-panel of the Head Recon panel."""

    bl_parent_id = "HEADRECON_PT_main"


class HEADRECON_PT_main(SidebarPanel, bpy.types.Panel):
    """Head Recon: native core status and mesh tools"""

    bl_idname = "HEADRECON_PT_main"
    bl_label = "Head Recon"

    def draw(self, context):
        layout = self.layout
        width = wrap_width(context)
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
                label_wrapped(box, line, width, icon=icon)
            box.operator("head_recon.check_native", icon='FILE_REFRESH')

        missing = feature_layout.missing_template_message()
        if missing:
            box = layout.box()
            box.alert = True
            box.label(text="Generic head missing", icon='ERROR')
            box.alert = False
            label_wrapped(box, missing, width, icon='BLANK1')

        layout.separator()
        column = layout.column(align=True)
        column.label(text="Inspect", icon='VIEWZOOM')
        row = column.row()
        row.enabled = ok
        row.operator("head_recon.mesh_info", icon='INFO')
