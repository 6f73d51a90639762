"""Panels and operators. Depends on blender/ and core/."""

from . import menus, operators, ops_fit, ops_points, panel, panel_fit, panel_points
from ..blender import fit_properties, pins, viewport  # noqa: F401  (pins: the draw handler register() adds)
from ..blender.properties import HeadReconSettings
from .operators import HEADRECON_OT_check_native, HEADRECON_OT_mesh_info, HeadReconOperator
from .panel import HEADRECON_PT_main

# Registered in this order, unregistered in reverse.
classes = (
    HeadReconSettings,
    HEADRECON_OT_mesh_info,
    HEADRECON_OT_check_native,
    HEADRECON_PT_main,
    *ops_points.classes,
    panel_points.HEADRECON_PT_scan,
    panel_points.HEADRECON_PT_points,
    *fit_properties.classes,
    *ops_fit.classes,
    panel_fit.HEADRECON_PT_fit,
    *menus.classes,
)

__all__ = ["operators", "panel", "classes", "HeadReconOperator",
           "HEADRECON_OT_mesh_info", "HEADRECON_OT_check_native", "HEADRECON_PT_main"]
