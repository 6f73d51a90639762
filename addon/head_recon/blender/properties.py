"""The scene's Head Recon settings (`scene.head_recon`): what to fit, onto what, and how.

One PropertyGroup, in sections; add a section's fields next to its heading. Operators
read these and copy them into plain settings before calling core/.

A property that mirrors a fit option takes its default from the native FitOptions (the
C++ header's, fit_default()); without the native core, which the fit needs anyway, it
has Blender's default for its type.
"""

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty, StringProperty

from ..core import fit_job

_FIT_DEFAULTS = fit_job.native_defaults()


def fit_default(name):
    """{"default": FitOptions()' value of the FitSettings field `name`}, or {} without the native core."""
    return {} if _FIT_DEFAULTS is None else {"default": getattr(_FIT_DEFAULTS, name)}


def has_fit_defaults():
    """False when the properties were defined without the native core (Blender's defaults until a restart)."""
    return _FIT_DEFAULTS is not None


def is_mesh(_settings, obj):
    """PointerProperty poll: mesh objects only."""
    return obj.type == 'MESH'


def _is_scan(_settings, obj):
    return obj.type == 'MESH' and "head_recon_point" not in obj and "head_recon_fit_report" not in obj


def _show_derived_changed(_settings, context):
    from . import feature_empties
    feature_empties.on_show_derived_changed(context.scene, context.view_layer)


def _scan_changed(_settings, context):
    options = getattr(context.scene, "head_recon_fit", None)
    if options is not None and options.message_is_error:
        options.message, options.message_is_error = "", False  # an error about another scan


def _back_proportion_changed(settings, context):
    from . import feature_empties  # imported here: feature_empties imports this module
    feature_empties.on_back_proportion_changed(context.scene)


class HeadReconSettings(bpy.types.PropertyGroup):
    # --- Scan: the object the head is fitted to (never modified) ---
    scan_object: PointerProperty(
        name="Scan", type=bpy.types.Object, poll=_is_scan, update=_scan_changed,
        description="The face scan (mesh or point cloud) the head is fitted to; it is never modified")

    # --- Template: the base mesh and its feature-point JSON ---
    template_object: PointerProperty(
        name="Base Mesh", type=bpy.types.Object, poll=is_mesh,
        description="The head whose topology every result has (the generic head, or your own base mesh)")
    template_json: StringProperty(
        name="Template JSON", subtype='FILE_PATH', default="",
        description="Feature points of the base mesh (head_recon.template JSON); empty: the generic head's")

    # --- Feature points ---
    landmarks_file: StringProperty(
        name="Landmarks", subtype='FILE_PATH', default="",
        description="Optional landmark file (project JSON or iBUG-68) for the first guess of the key points")
    symmetric_eyes: BoolProperty(
        name="Symmetric Eyes", default=False,
        description="Moving one eye's points moves the other eye's mirror points too")
    show_derived_points: BoolProperty(
        name="Show Derived Points", default=False, update=_show_derived_changed,
        description="Show the 108 points derived from the key points and the 10 back-of-head points "
                    "(hidden: only the 20 key points are drawn and selectable)")
    show_point_labels: BoolProperty(
        name="Labels", default=True, description="Draw the key points' names beside their dots")
    back_of_head_proportion: FloatProperty(
        name="Back of Head", min=0.0, soft_max=2.0, update=_back_proportion_changed, **fit_default("back_of_head_proportion"),
        description="How far the back of the head follows the face's side-view proportion "
                    "(1: as measured, 0: the generic head's shape)")

    # --- Fit options ---
    mode: EnumProperty(
        name="Projection", **fit_default("mode"),
        items=(('normal', "Normal", "Fine fit along each vertex normal (better under the nose and chin)"),
               ('cylindrical', "Cylindrical", "Fine fit along rays from the head's vertical axis (thesis 3.7.2)")),
        description="How facial vertices are moved onto the scan")
    subdivision_levels: IntProperty(
        name="Subdivision", min=0, max=3, **fit_default("subdivision_levels"),
        description="Subdivision levels of the base mesh before the fine fit")


def attach():
    """Adds `scene.head_recon` (HeadReconSettings must be registered first)."""
    bpy.types.Scene.head_recon = PointerProperty(type=HeadReconSettings)


def detach():
    """Removes `scene.head_recon`."""
    if hasattr(bpy.types.Scene, "head_recon"):
        del bpy.types.Scene.head_recon
