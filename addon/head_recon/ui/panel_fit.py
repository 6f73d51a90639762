"""The Fit sub-panel: the fit's options, then the result: how it is shown, the heat map's legend in mm, the report
(quality first, stage timings folded away)."""

import functools
import json
import textwrap

import bpy

from .. import core
from ..blender import fit
from ..blender.fit_properties import keep_generic_items, scene_inputs
from ..core import report_format
from .panel import SubPanel, fold, label_wrapped, shown_report, wrap_width

# The heat map's ramp as Blender's colour-tag icons (blue, green, yellow, red) and grey for "no scan".
LEGEND_ICONS = ((0.0, 'SEQUENCE_COLOR_05'), (0.5, 'SEQUENCE_COLOR_04'), (0.75, 'SEQUENCE_COLOR_03'),
                (1.0, 'SEQUENCE_COLOR_01'))


@functools.lru_cache(maxsize=8)
def parsed(report_json):
    """json.loads, remembered: the panel redraws every 0.1 s during a fit. Callers must not change the dict."""
    return json.loads(report_json)


def _draw_rows(column, rows, width, factor=0.45):
    """(label, value[, over_target]) rows in two columns, none cut short in a `width`-character sidebar: a label too
    long for its column gets a row of its own, a value too long goes on over the next rows; a row over its target is
    drawn as an alert with a warning icon."""
    label_chars = max(4, int(width * factor))
    value_chars = max(4, width - label_chars - 3)
    for row in rows:
        label, value = row[0], row[1]
        over = len(row) > 2 and row[2]
        if len(label) > label_chars:
            column.label(text=label)
            label = ""
        for index, line in enumerate(textwrap.wrap(value, value_chars) or [""]):
            split = column.split(factor=factor, align=True)
            split.alert = over
            split.label(text=label if index == 0 else "")
            split.label(text=line, icon='ERROR' if over and index == 0 else 'NONE')


def draw_legend(layout, max_mm):
    """The heat map's colours with their distances in mm, one per line."""
    for fraction, icon in LEGEND_ICONS:
        more = " or more" if fraction == 1.0 else ""
        layout.label(text=f"{max_mm * fraction:.3g} mm{more}", icon=icon)
    layout.label(text="no scan there", icon='SEQUENCE_COLOR_09')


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
        column.prop(options, "max_fit_distance_mm", text="Max Fit Distance (mm)")
        column.prop(options, "pin_key_points")
        self._draw_left_out(context, column, options, scan)

        box = column.box()
        box.prop(options, "add_to_existing")
        if options.add_to_existing:
            box.prop(options, "target_object")
            box.prop(options, "align_to_basis")
        else:
            box.prop(options, "heat_map", text="Heat Map")
            row = box.row(align=True)
            row.enabled = options.heat_map
            row.prop(options, "heat_map_max_mm", text="Red at (mm)")
            box.label(text="Scan after the fit:")
            box.row(align=True).prop(options, "scan_display", expand=True)
        if scan is None:
            layout.label(text="Pick or import a scan first", icon='INFO')

        obj, report, title = shown_report(context)
        if report is not None:
            self._draw_report(context, layout, obj, report, title, width)

    @staticmethod
    def _draw_left_out(context, layout, options, scan):
        """The parts left out of the fit, folded: a vertex group of the scan, template groups kept as the generic."""
        count = len(options.keep_generic) + (1 if options.leave_out_group else 0)
        if not fold(layout, options, "show_left_out", "Leave Out of the Fit" + (f" ({count})" if count else "")):
            return
        box = layout.box()
        box.label(text="Scan group to leave out:")
        if scan is not None and scan.type == 'MESH':
            box.prop_search(options, "leave_out_group", scan, "vertex_groups", text="", icon='GROUP_VERTEX')
        else:
            box.label(text="Pick a scan first", icon='INFO')
        box.label(text="Keep as generic:")
        grid = box.grid_flow(columns=2, even_columns=True, align=True)
        for identifier, *_ in list(keep_generic_items(options, context)):
            grid.prop_enum(options, "keep_generic", identifier)

    @staticmethod
    def _draw_report(context, layout, obj, report, title, width):
        options = context.scene.head_recon_fit
        box = layout.box()
        label_wrapped(box, f"Report: {title}", width, icon='TEXT')
        if fit.HEAT_MAP_ATTRIBUTE in obj.data.attributes:
            box.prop(options, "show_heat_map", icon='COLOR', toggle=True)
            from ..blender import pins
            legend = box.column(align=True)
            legend.label(text="Distance to the scan:")
            draw_legend(legend, pins.legend_max_mm(obj))
        unit_mm = report.get("scan_unit_mm", 1.0)
        column = box.column(align=True)
        _draw_rows(column, report_format.quality(report, unit_mm), width)
        if fold(box, options, "show_timings", "Stage Timings"):
            column = box.column(align=True)
            _draw_rows(column, report_format.timings(report), width)
