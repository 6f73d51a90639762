"""The Fit's own settings and results (`scene.head_recon_fit`) and the running fit's progress (`window_manager.head_recon_fit_job`).

What to fit onto what (scan, base mesh, template JSON, projection, subdivision) lives in
`scene.head_recon`, registered with these; the fields here are the Fit's additions.
"""

import bpy
from bpy.props import (BoolProperty, EnumProperty, FloatProperty, PointerProperty,
                       StringProperty)

from ..core import fit_job, report_format
from . import viewport
from .properties import fit_default

REPORT_PROP = "head_recon_fit_report"  # a result object's report (blender.fit writes it)


def is_result(_settings, obj):
    """PointerProperty poll: the add-on's results (mesh objects with a fit report) only."""
    return obj.type == 'MESH' and REPORT_PROP in obj


def _add_to_existing_changed(options, _context):
    if options.add_to_existing and options.target_object is None:
        last = options.result_object
        if last is not None and REPORT_PROP in last and last.users_collection:
            options.target_object = last


def _show_heat_map_changed(options, _context):
    viewport.show_heat_map(options.show_heat_map)  # every workspace's 3D Viewports


def _template_mm(context):
    """Millimetres per template unit (the generic head's are metres)."""
    units = "m"
    try:
        from ..core import feature_layout
        units = getattr(feature_layout.layout_for(bpy.path.abspath(context.scene.head_recon.template_json)).template,
                        "units", "m") or "m"
    except Exception:  # the template cannot be loaded: the panel says why elsewhere
        pass
    return report_format.TEMPLATE_UNITS_IN_MM.get(units, 1000.0)


def _get_max_fit_distance_mm(options):
    return options.max_fit_distance * _template_mm(bpy.context)


def _set_max_fit_distance_mm(options, value):
    options.max_fit_distance = value / _template_mm(bpy.context)


# The template's groups inside the head (no scanner sees them) and the facial ones (the
# surface the fit is for): not offered to keep as the generic.
INTERIOR_GROUPS = ("mouth_bag", "eye_socket")  # FitOptions' interior groups (fit_steps.cpp kInteriorGroups)
FACIAL_GROUPS = ("face", "upper_lip", "lower_lip", "eyelids")
_KEEP_GENERIC_ITEMS = {}  # template JSON -> its items; Blender needs a dynamic enum's strings kept alive


def keep_generic_groups(template):
    """The vertex groups of `template` (a native HeadTemplate) one may keep as the generic, sorted:
    every group but the interior and facial ones and their parts (upper_eyelid_left, ...)."""
    excluded = INTERIOR_GROUPS + FACIAL_GROUPS
    return sorted(name for name in template.vertex_groups
                  if name not in excluded and not any(part in name for part in ("eyelid", "_lip")))


def keep_generic_items(options, context):
    """Flags of keep_generic_groups() of the scene's template (none when it cannot be read), the same list
    object for the same template so Blender's references to its strings stay valid."""
    scene = getattr(options, "id_data", None)
    scene = scene if hasattr(scene, "head_recon") else getattr(context, "scene", None)
    template_json = bpy.path.abspath(scene.head_recon.template_json) if scene is not None else ""
    items = _KEEP_GENERIC_ITEMS.get(template_json)
    if items is None:
        try:
            from ..core import feature_layout
            names = keep_generic_groups(feature_layout.layout_for(template_json).template)
        except Exception:  # no native core or no template: nothing to offer; the panel says why elsewhere
            return []
        items = [(name, name.replace("_", " ").title(),
                  f"Keep the template's '{name}' as the generic wherever the scan has surface "
                  "(hair, a cap or a collar over it)", 1 << i) for i, name in enumerate(names[:31])]
        _KEEP_GENERIC_ITEMS[template_json] = items
    return items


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
    max_fit_distance_mm: FloatProperty(
        name="Max Fit Distance", min=0.5, soft_max=30.0, precision=1, unit='NONE',
        get=_get_max_fit_distance_mm, set=_set_max_fit_distance_mm,
        description="Farthest a vertex is moved onto the scan by the fine fit, in millimetres on the face")
    pin_key_points: BoolProperty(
        name="Pin Key Points", **fit_default("pin_key_points"),
        description="Put the vertex of every facial key point you placed at that point's closest spot on the scan, "
                    "instead of where the fine fit's projection takes it")

    leave_out_group: StringProperty(
        name="Leave Out", default="",
        description="A vertex group of the scan left out of the fit (its vertices of weight 0.5 and more): "
                    "hair, a cap, a collar, props. The scan itself is not changed")
    keep_generic: EnumProperty(
        name="Keep as Generic", items=keep_generic_items, options={'ENUM_FLAG'},
        description="Parts of the head kept as the generic wherever the scan has surface")

    # --- Output ---
    add_to_existing: BoolProperty(
        name="Add as Shape Key", default=False, update=_add_to_existing_changed,
        description="Add the fit as a shape key of an earlier result (same topology) instead of a new object")
    target_object: PointerProperty(
        name="Result", type=bpy.types.Object, poll=is_result,
        description="The earlier result the fit is added to as a shape key (default: the last result)")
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

    scan_display: EnumProperty(
        name="Scan After Fit", default='HIDE',
        items=(('HIDE', "Hide", "Hide the scan: the result's heat map shows how far it is"),
               ('WIRE', "Wire", "Draw the scan as wire over the result"),
               ('KEEP', "Keep", "Leave the scan as it is")),
        description="How the scan is shown once the result is there")
    show_heat_map: BoolProperty(
        name="Show Heat Map", default=False, update=_show_heat_map_changed,
        description="Shade the 3D Viewport by the result's fit_error colours (Solid, Attribute colour); off: by material")
    show_left_out: BoolProperty(name="Leave Out of the Fit", default=False,
                                description="Show the parts of the scan and of the head left out of the fit")
    show_timings: BoolProperty(name="Stage Timings", default=False,
                               description="Show how long each stage of the fit took")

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
    show_versions: BoolProperty(name="Library Versions", default=False,
                                description="Show the versions of the libraries the native core was built with")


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
                               pin_key_points=scene.head_recon_fit.pin_key_points,
                               keep_generic=tuple(sorted(scene.head_recon_fit.keep_generic)) or None)
