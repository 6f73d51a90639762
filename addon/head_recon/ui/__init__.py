"""Panels and operators. Depends on blender/ and core/."""

from . import operators, panel
from .operators import HEADRECON_OT_check_native, HEADRECON_OT_mesh_info, HeadReconOperator
from .panel import HEADRECON_PT_main

# Registered in this order, unregistered in reverse.
classes = (
    HEADRECON_OT_mesh_info,
    HEADRECON_OT_check_native,
    HEADRECON_PT_main,
)

__all__ = ["operators", "panel", "classes", "HeadReconOperator",
           "HEADRECON_OT_mesh_info", "HEADRECON_OT_check_native", "HEADRECON_PT_main"]
