"""The Fit sub-panel: landmarks, options, Fit Head with its progress and Cancel, the last message and the report."""

import functools
import json
import textwrap

import bpy

from .. import core
from ..blender import fit
from ..blender.fit_properties import scene_inputs
from ..core import report_format
from .panel import SubPanel, label_wrapped, wrap_width


@functools.lru_cache(maxsize=4)
def _parsed(report_json):
    """json.loads, remembered: the panel redraws every 0.1 s during a fit. Callers must not change the dict."""
    return json.loads(report_json)


def _shown_report(context):
    """(object, report dict) of the active object if it is a result, else of the last result; (None, None) if none."""
    candidates = (context.active_object, context.scene.head_recon_fit.result_object)
    for obj in candidates:
        if obj is not None and fit.REPORT_PROP in obj:
            try:
                return obj, _parsed(obj[fit.REPORT_PROP])
            except (TypeError, ValueError):
                continue
    return None, None


def _draw_rows(column, rows, width, factor=0.45):
    """(label, value) rows in two columns, none cut short in a `width`-character sidebar: a label too long for its
    column gets a row of its own, a value too long for its column goes on over the next rows."""
    label_chars = max(4, int(width * factor))
    value_chars = max(4, width - label_chars - 1)
    for label, value in rows:
        if len(label) > label_chars:
            column.label(text=label)
            label = ""
        for index, line in enumerate(textwrap.wrap(value, value_chars) or [""]):
            split = column.split(factor=factor, align=True)
            split.label(text=label if index == 0 else "")
            split.label(text=line)


class HEADRECON_PT_fit(SubPanel, bpy.types.Panel):
    """Fit the base mesh to the scan and read how well it fits"""

    bl_idname = "HEADRECON_PT_fit"
    bl_label = "Fit"

    def draw(self, context):
        layout = self.layout
        options = context.scene.head_recon_fit
        state = context.window_manager.head_recon_fit_job
        width = wrap_width(context, pixels_per_character=7.0)
        ok = core.native.available()

        column = layout.column()
        column.enabled = ok and not state.running
        scan = scene_inputs(context.scene)[0]
        column.prop(options, "landmark_source", expand=True)
        if options.landmark_source == 'FILE':
            column.prop(options, "landmarks_file", text="")
        column.prop(options, "max_fit_distance")
        column.prop(options, "pin_key_points")

        box = column.box()
        box.prop(options, "add_to_existing")
        if options.add_to_existing:
            box.prop(options, "target_object")
            box.prop(options, "align_to_basis")
        else:
            row = box.row(align=True)
            row.prop(options, "heat_map", text="Heat Map")
            sub = row.row(align=True)
            sub.enabled = options.heat_map
            sub.prop(options, "heat_map_max_mm", text="Red")

        if state.running:
            row = layout.row(align=True)
            row.prop(state, "progress", text=state.stage.replace("_", " ") or "fitting", slider=True)
            row.operator("head_recon.cancel_fit", text="", icon='CANCEL')
            layout.label(text="ESC or the cross cancels", icon='INFO')
        else:
            row = layout.row()
            row.scale_y = 1.5
            row.enabled = ok and scan is not None
            label = "Add Shape Key" if options.add_to_existing else "Fit Head"
            row.operator("head_recon.fit_head", text=label, icon='MOD_SHRINKWRAP')
            if scan is None:
                layout.label(text="Pick or import a scan first", icon='INFO')

        if options.message:
            box = layout.box()
            box.alert = options.message_is_error
            label_wrapped(box, options.message, width, icon='ERROR' if options.message_is_error else 'CHECKMARK')

        obj, report = _shown_report(context)
        if report is not None:
            self._draw_report(layout, obj, report, width)

    @staticmethod
    def _draw_report(layout, obj, report, width):
        box = layout.box()
        label_wrapped(box, f"Report: {obj.name}", width, icon='TEXT')
        column = box.column(align=True)
        _draw_rows(column, report_format.summary(report, report.get("scan_unit_mm", 1.0)), width)
        if fit.HEAT_MAP_ATTRIBUTE in obj.data.attributes:
            label_wrapped(box, f"Heat map: attribute {fit.HEAT_MAP_ATTRIBUTE}", width, icon='COLOR')
