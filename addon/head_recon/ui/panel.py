"""The Head Recon tab in the 3D Viewport's sidebar (N panel): the main panel leads with what to do next and Fit Head."""

import textwrap

import bpy

from .. import core
from ..blender import feature_empties, fit
from ..core import feature_layout, report_format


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


def fold(layout, owner, prop, text):
    """A disclosure row (triangle + text) toggling the boolean `owner.prop`; returns whether it is open."""
    is_open = getattr(owner, prop)
    layout.prop(owner, prop, text=text, emboss=False, icon='DISCLOSURE_TRI_DOWN' if is_open else 'DISCLOSURE_TRI_RIGHT')
    return is_open


class SidebarPanel:
    """Mixin: a panel in the Head Recon tab of the 3D Viewport's sidebar."""

    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "Head Recon"


class SubPanel(SidebarPanel):
    """Mixin: a sub-panel of the Head Recon panel."""

    bl_parent_id = "HEADRECON_PT_main"


def shown_report(context):
    """(object, report dict, title) of the fit the panel reports on: the active object's if it is a result (its active
    shape key's when that was fitted), else the last result's; (None, None, "") when there is none."""
    from .panel_fit import parsed
    candidates = (context.active_object, context.scene.head_recon_fit.result_object)
    for obj in candidates:
        if obj is None or fit.REPORT_PROP not in obj:
            continue
        keys = obj.data.shape_keys
        key = obj.active_shape_key if keys is not None else None
        if key is not None and fit.SHAPE_KEY_REPORTS_PROP in obj and key != keys.reference_key:
            try:
                reports = parsed(obj[fit.SHAPE_KEY_REPORTS_PROP])
            except (TypeError, ValueError):
                reports = {}
            if key.name in reports:
                return obj, reports[key.name], f"{obj.name}, shape key '{key.name}'"
        try:
            return obj, parsed(obj[fit.REPORT_PROP]), obj.name
        except (TypeError, ValueError):
            continue
    return None, None, ""


class HEADRECON_PT_main(SidebarPanel, bpy.types.Panel):
    """Head Recon: the next step, Fit Head and the last fit's verdict"""

    bl_idname = "HEADRECON_PT_main"
    bl_label = "Head Recon"

    def draw(self, context):
        layout = self.layout
        width = wrap_width(context)
        ok, lines = core.native.status()
        state = context.window_manager.head_recon_fit_job

        if ok:
            row = layout.row(align=True)
            row.prop(state, "show_versions", text=lines[0], emboss=False,
                     icon='DISCLOSURE_TRI_DOWN' if state.show_versions else 'DISCLOSURE_TRI_RIGHT')
            if state.show_versions:
                column = layout.column(align=True)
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
        if not hasattr(context.scene, "head_recon_fit"):
            return
        self._draw_steps(context, layout, ok)
        self._draw_fit(context, layout, ok, width)

    @staticmethod
    def _draw_steps(context, layout, ok):
        """One line per step with its state, so the next thing to do is plain."""
        settings = context.scene.head_recon
        options = context.scene.head_recon_fit
        scan = settings.scan_object
        column = layout.column(align=True)
        if scan is None:
            column.operator("head_recon.import_scan", text="1. Import Face Scan", icon='IMPORT')
            return
        column.label(text=f"1. Scan: {scan.name}", icon='CHECKMARK')
        collection = feature_empties.points_collection(scan)
        if collection is None:
            row = column.row()
            row.enabled = ok
            row.operator("head_recon.place_feature_points", text="2. Place Feature Points", icon='EMPTY_AXIS')
            row = column.row()
            row.enabled = ok
            row.operator("head_recon.click_five_points", text="or Click Five Points", icon='RESTRICT_SELECT_OFF')
        else:
            kinds = feature_empties.counts(collection)
            check = len(feature_empties.review_points(collection))
            detail = f"{check} to check" if check else f"{kinds['key']} key"
            column.label(text=f"2. Points: {sum(kinds.values())} ({detail})", icon='CHECKMARK')
        if options.landmark_source == 'FILE':
            column.label(text="    (the fit reads the landmark file)", icon='BLANK1')

    @staticmethod
    def _draw_fit(context, layout, ok, width):
        options = context.scene.head_recon_fit
        state = context.window_manager.head_recon_fit_job
        scan = context.scene.head_recon.scan_object
        if state.running:
            row = layout.row(align=True)
            row.prop(state, "progress", text=state.stage.replace("_", " ") or "fitting", slider=True)
            row.operator("head_recon.cancel_fit", text="", icon='CANCEL')
            layout.label(text="Esc or the cross cancels", icon='INFO')
        else:
            row = layout.row()
            row.scale_y = 1.6
            row.enabled = ok and scan is not None
            if options.add_to_existing:
                label = "3. Add Shape Key"
            else:
                label = "3. Fit Head"
            row.operator("head_recon.fit_head", text=label, icon='MOD_SHRINKWRAP')

        if options.message:
            box = layout.box()
            box.alert = options.message_is_error
            label_wrapped(box, options.message, width, icon='ERROR' if options.message_is_error else 'INFO')

        obj, report, title = shown_report(context)
        if report is None:
            return
        unit_mm = report.get("scan_unit_mm", 1.0)
        over = report_format.warnings(report, unit_mm)
        box = layout.box()
        if over:
            box.alert = True
            label_wrapped(box, f"{title}: {len(over)} over target", width, icon='ERROR')
            box.alert = False
            for line in over:
                label_wrapped(box, line, width, icon='DOT')
        else:
            label_wrapped(box, f"{title}: every figure on target", width, icon='CHECKMARK')
        row = box.row(align=True)
        row.enabled = fit.HEAT_MAP_ATTRIBUTE in obj.data.attributes
        row.prop(options, "show_heat_map", icon='COLOR', toggle=True)
