"""The Fit's own settings and results (`scene.head_recon_fit`) and the running fit's progress (`window_manager.head_recon_fit_job`).

What to fit onto what (scan, base mesh, template JSON, projection, subdivision) lives in
`scene.head_recon`, registered with these; the fields here are the Fit's additions.
"""

import bpy
from bpy.props import (BoolProperty, EnumProperty, FloatProperty, PointerProperty,
                       StringProperty)

from ..core import fit_job
from .properties import fit_default, is_mesh


class HeadReconFitSettings(bpy.types.PropertyGroup):
    # --- Inputs ---
    landmark_source: EnumProperty(
        name="Landmarks", default='EMPTIES',
        items=(('EMPTIES', "Feature Points", "The scan's feature-point empties"),
               ('FILE', "File", "A landmark file (project JSON, iBUG-68/51, ljson, npy, csv) in the scan's frame")),
        description="Where the fit's landmarks come from")
    landmarks_file: StringProperty(
        name="Landmark File", subtype='FILE_PATH', default="",
        description="Landmark file in the scan's own frame, used when Landmarks is File")
    max_fit_distance: FloatProperty(
        name="Max Fit Distance", min=0.0005, soft_max=0.03, precision=4, **fit_default("max_fit_distance"),
        description="Farthest a vertex is moved onto the scan by the fine fit, in template units (metres for the generic head)")
    pin_key_points: BoolProperty(
        name="Pin Key Points", **fit_default("pin_key_points"),
        description="Put the vertex of every facial key point you placed at that point's closest spot on the scan, "
                    "instead of where the fine fit's projection takes it")

    # --- Output ---
    add_to_existing: BoolProperty(
        name="Add to Existing Result", default=False,
        description="Add the fit as a shape key of an earlier result (same topology) instead of a new object")
    target_object: PointerProperty(
        name="Result", type=bpy.types.Object, poll=is_mesh,
        description="The earlier result the fit is added to as a shape key")
    align_to_basis: BoolProperty(
        name="Align to Basis", default=True,
        description="Remove the head's rigid motion relative to the target's basis, so the shape key holds "
                    "only the change of shape")
    heat_map: BoolProperty(
        name="Fit-Error Heat Map", default=True,
        description="Colour attribute \"fit_error\": each vertex's distance to the scan, blue (0) to red")
    heat_map_max_mm: FloatProperty(
        name="Red At", default=2.0, min=0.01, soft_max=10.0, precision=2,
        description="Distance to the scan in millimetres shown as red in the heat map")

    # --- Last fit (written by the Fit operator, read by the panel) ---
    message: StringProperty(name="Message", default="")
    message_is_error: BoolProperty(default=False)
    result_object: PointerProperty(name="Last Result", type=bpy.types.Object)


class HeadReconFitJob(bpy.types.PropertyGroup):
    """The fit running in this window manager (not saved in the .blend)."""

    running: BoolProperty(default=False)
    stage: StringProperty(default="")
    progress: FloatProperty(name="Progress", default=0.0, min=0.0, max=1.0, subtype='FACTOR')
    cancel_requested: BoolProperty(default=False)


classes = (HeadReconFitSettings, HeadReconFitJob)


def attach():
    """Adds `scene.head_recon_fit` and `window_manager.head_recon_fit_job` (the classes must be registered first)."""
    bpy.types.Scene.head_recon_fit = PointerProperty(type=HeadReconFitSettings)
    bpy.types.WindowManager.head_recon_fit_job = PointerProperty(type=HeadReconFitJob)


def detach():
    for owner, name in ((bpy.types.Scene, "head_recon_fit"), (bpy.types.WindowManager, "head_recon_fit_job")):
        if hasattr(owner, name):
            delattr(owner, name)


def scene_inputs(scene):
    """(scan, template_object, template_json, mode, subdivision_levels) from `scene.head_recon`."""
    settings = scene.head_recon
    return (settings.scan_object, settings.template_object, bpy.path.abspath(settings.template_json),
            settings.mode, settings.subdivision_levels)


def fit_settings(scene):
    """The fit options the panel's settings hold (`scene.head_recon`, `scene.head_recon_fit`) as FitSettings."""
    _, _, _, mode, levels = scene_inputs(scene)
    return fit_job.FitSettings(subdivision_levels=levels, mode=mode,
                               max_fit_distance=scene.head_recon_fit.max_fit_distance,
                               back_of_head_proportion=scene.head_recon.back_of_head_proportion,
                               pin_key_points=scene.head_recon_fit.pin_key_points)
