"""The Fit in Blender: scan object and landmarks in, a result object (or a shape key of one) out.

For scripts, inside Blender or `blender -b`:

    from head_recon.blender import fit
    head = fit.fit_object(bpy.data.objects["scan"], landmarks_file="/path/landmarks.json")
    head = fit.fit_scan_file("/path/scan.ply", "/path/landmarks.json", add_to=head)  # a shape key

The operator runs the same steps with the native fit on a worker thread: prepare()
copies what the fit needs out of bpy into a FitJob, finish() turns the job's output
into objects on the main thread. The scan object is only read.
"""

import dataclasses
import json
import os

import bpy
import numpy as np

from ..core import fit_job, native, report_format, scan_parts
from ..core.errors import InputError
from . import scan_import, shape_keys, viewport
from .fit_properties import REPORT_PROP, keep_generic_groups
from .mesh import mesh_to_arrays, new_object, smooth_mesh

SHAPE_KEY_REPORTS_PROP = "head_recon_shape_key_reports"
RESULT_OF_PROP = "head_recon_result_of"
HEAT_MAP_ATTRIBUTE = "fit_error"
DISTANCE_ATTRIBUTE = "fit_error_mm"
FITTED_GROUP = "fitted_to_scan"


@dataclasses.dataclass
class FitRequest:
    """What one fit needs from Blender (all plain values and objects, read on the main thread)."""

    scan: object
    landmarks: dict = None           # name -> (x, y, z) in the scan's local frame, or
    landmarks_file: str = ""         # a landmark file in the scan's frame
    template_json: str = ""          # empty: the generic head's
    template_object: object = None   # materials come from it when given
    settings: fit_job.FitSettings = dataclasses.field(default_factory=fit_job.FitSettings)
    heat_map: bool = True
    heat_map_max_mm: float = 2.0
    add_to: object = None            # an earlier result: add the fit to it as a shape key
    align_to_basis: bool = True
    shape_key_name: str = ""         # default: the scan object's name
    collection: object = None        # where a new result goes; default "<scan> result" in the scene
    scene: object = None
    scan_source: str = ""            # the scan's file, named in errors about it; default the object
    leave_out_group: str = ""        # a vertex group of the scan left out of the fit (hair, cap, collar, props)


def _layout(template_json):
    from ..core import feature_layout  # loaded lazily: needs the native core
    return feature_layout.layout_for(template_json or "")


def check_scan(scan):
    """Raises InputError unless `scan` is a mesh object with vertices."""
    if scan is None:
        raise InputError("No scan: pick the scan mesh (or import one) first.")
    if getattr(scan, "type", None) != 'MESH':
        kind = getattr(scan, "type", type(scan).__name__)
        raise InputError(f"The scan '{getattr(scan, 'name', scan)}' is not a mesh ({str(kind).lower()}).")
    if len(scan.data.vertices) == 0:
        raise InputError(f"The scan '{scan.name}' has no vertices.")


def _native_landmarks(request, layout):
    if request.landmarks is not None:
        return fit_job.landmarks_from_dict(request.landmarks, source=request.scan.name)
    if request.landmarks_file:
        path = bpy.path.abspath(request.landmarks_file)
        if not os.path.isfile(path):
            raise InputError(f"Landmark file not found: {path}")
        return fit_job.load_landmarks(path, layout.template)
    raise InputError("No landmarks: place the feature points on the scan or choose a landmark file.")


def prepare(request):
    """A FitJob for `request`, not started; raises InputError (or NativeModuleMissing) before any work.

    Reads the scan's mesh in its local frame (without request.leave_out_group's part), the
    landmarks and the template; checks the Keep as Generic names and a shape-key target up
    front by its vertex count (its faces are checked in finish()). The job measures the
    result's distances on the scan surface the feature points cached for the scan, if any,
    instead of building that surface again; with a part left out, on what was fitted.
    """
    native.module()
    check_scan(request.scan)
    options = request.settings.options()  # an unknown projection mode fails here, before any work
    layout = _layout(request.template_json)
    if request.add_to is not None:
        if request.add_to.type != 'MESH':
            raise InputError(f"The shape-key target '{request.add_to.name}' is not a mesh.")
        if request.add_to == request.scan:
            raise InputError("The shape-key target is the scan itself: pick an earlier result.")
    landmarks = _native_landmarks(request, layout)
    bpy.context.view_layer.update()  # world matrices of objects moved since the last redraw
    check_keep_generic(request.settings.keep_generic, layout.template)
    V, F = mesh_to_arrays(request.scan)
    scan_name = request.scan_source or f"scan '{request.scan.name}'"
    left_out = 0
    if request.leave_out_group:
        mask = left_out_mask(request.scan, request.leave_out_group)
        V, F, _ = scan_parts.without(V, F, mask, scan_name)
        left_out = int(mask.sum())
    core = native.module()
    with native.translated_errors():
        scan_mesh = core.Mesh(V, F if len(F) else np.empty((0, 3), dtype=np.int32))
    from . import feature_empties  # loaded lazily: needs the native core
    # The surface the feature points cached is the whole scan's: with a part left out the
    # result is measured on what was fitted.
    surface = None if left_out else feature_empties.cached_surface(request.scan)
    return fit_job.FitJob(scan_mesh, landmarks, layout.template, request.settings, measure_surface=surface,
                          options=options, scan_name=scan_name, left_out=left_out)


def check_keep_generic(names, template):
    """Raises InputError naming the groups `template` has when a Keep as Generic name is not one of them."""
    unknown = [n for n in names or () if n not in template.vertex_groups]
    if unknown:
        raise InputError(f"Keep as Generic names {', '.join(repr(n) for n in unknown)}, which the template has "
                         f"no vertex group of; it has: {', '.join(keep_generic_groups(template))}.")


def left_out_mask(scan, group_name):
    """#V booleans: the scan's vertices in its vertex group `group_name` (weight 0.5 or more).

    Raises InputError naming the scan's groups when it has none of that name, and when no
    vertex of the group has weight 0.5 or more (nothing would be left out). A Python loop over
    the vertices' groups: a second or so on a million-vertex scan, before the fit starts.
    """
    group = scan.vertex_groups.get(group_name)
    if group is None:
        names = ", ".join(f"'{g.name}'" for g in scan.vertex_groups) or "none"
        raise InputError(f"The scan '{scan.name}' has no vertex group '{group_name}' to leave out "
                         f"(its groups: {names}).")
    mask = np.zeros(len(scan.data.vertices), dtype=bool)
    index = group.index
    for v in scan.data.vertices:
        for g in v.groups:
            if g.group == index and g.weight >= 0.5:
                mask[v.index] = True
    if not mask.any():
        raise InputError(f"The vertex group '{group_name}' of the scan '{scan.name}' has no vertex of weight 0.5 "
                         "or more: assign the part to leave out to it (Edit Mode, or Weight Paint).")
    return mask


def _result_collection(request):
    if request.collection is not None:
        return request.collection
    scene = request.scene or bpy.context.scene
    name = f"{request.scan.name} result"
    for collection in bpy.data.collections:
        if collection.get(RESULT_OF_PROP) == request.scan.name and collection.name in scene.collection.children:
            return collection
    collection = bpy.data.collections.new(name)
    collection[RESULT_OF_PROP] = request.scan.name
    scene.collection.children.link(collection)
    return collection


def _add_materials(mesh, template_object, face_parent, template_faces):
    source = template_object.data if template_object is not None and template_object.type == 'MESH' else None
    materials = [m for m in source.materials] if source is not None else []
    if not materials:
        mesh.materials.append(scan_import.skin_material())
        return
    for material in materials:
        mesh.materials.append(material)
    if len(source.polygons) == template_faces:
        index = np.empty(len(source.polygons), dtype=np.int32)
        source.polygons.foreach_get("material_index", index)
        mesh.polygons.foreach_set("material_index", index[face_parent].astype(np.int32))


def _add_vertex_groups(obj, groups, fitted):
    for name, weights in groups.items():
        group = obj.vertex_groups.new(name=name)
        for weight in np.unique(weights[weights > 0]):
            group.add(np.flatnonzero(weights == weight).tolist(), float(weight), 'REPLACE')
    group = obj.vertex_groups.new(name=FITTED_GROUP)
    group.add(np.flatnonzero(np.asarray(fitted) != 0).tolist(), 1.0, 'REPLACE')


def add_heat_map(mesh, distances_mm, max_mm, fitted):
    """Colour attribute "fit_error" (per vertex, blue 0 .. red max_mm) and float attribute "fit_error_mm" on a bpy mesh."""
    for name in (HEAT_MAP_ATTRIBUTE, DISTANCE_ATTRIBUTE):
        old = mesh.attributes.get(name)
        if old is not None:
            mesh.attributes.remove(old)
    rgba = report_format.heat_map_colours(distances_mm, max_mm, fitted)
    layer = mesh.color_attributes.new(HEAT_MAP_ATTRIBUTE, 'FLOAT_COLOR', 'POINT')
    layer.data.foreach_set("color", rgba.astype(np.float32).ravel())
    mesh.color_attributes.active_color = layer
    if hasattr(mesh.color_attributes, "render_color_index"):
        mesh.color_attributes.render_color_index = mesh.color_attributes.active_color_index
    distance = mesh.attributes.new(DISTANCE_ATTRIBUTE, 'FLOAT', 'POINT')
    finite = np.where(np.isfinite(distances_mm), distances_mm, -1.0)
    distance.data.foreach_set("value", finite.astype(np.float32))
    return layer


def _unit_mm(output, layout):
    return report_format.scan_unit_mm(output.report, getattr(layout.template, "units", "m"))


def _report_extra(request, left_out):
    """The report's additions: the scan's name, the part of it left out of the fit (the group's
    vertices) and the template groups kept as the generic."""
    extra = {"scan": request.scan.name}
    if left_out:
        extra["scan_left_out"] = {"group": request.leave_out_group, "vertices": left_out}
    if request.settings.keep_generic:
        extra["kept_generic"] = list(request.settings.keep_generic)
    return extra


def build_result(request, output, left_out=0):
    """A new object from a finished fit: the template's subdivided topology, UVs, vertex groups, materials, report.

    left_out: the scan vertices left out of the fit (request.leave_out_group), for the report.
    """
    layout = _layout(request.template_json)
    scan = request.scan
    name = f"{scan.name} head"
    mesh = smooth_mesh(name, output.V, output.F, output.UV, output.FUV)
    _add_materials(mesh, request.template_object, output.face_parent, len(layout.template.mesh.F))
    unit_mm = _unit_mm(output, layout)
    if request.heat_map:
        add_heat_map(mesh, output.distances * unit_mm, request.heat_map_max_mm, output.fitted)
    obj = new_object(name, mesh, _result_collection(request))
    obj.matrix_world = scan.matrix_world.copy()
    _add_vertex_groups(obj, output.groups, output.fitted)
    extra = _report_extra(request, left_out)
    if request.heat_map:
        extra["heat_map_max_mm"] = request.heat_map_max_mm
    obj[REPORT_PROP] = report_format.to_json(output.report, unit_mm, extra)
    obj[RESULT_OF_PROP] = scan.name
    return obj


def add_to_result(request, output, left_out=0):
    """Adds a finished fit to request.add_to as a shape key named after the scan; returns the key.

    The fit is placed in the target's frame through both objects' world matrices, then,
    with align_to_basis, moved rigidly onto the Basis. Raises InputError if the target's
    topology is not the fit's.
    """
    target, scan = request.add_to, request.scan
    shape_keys.check_same_topology(target, output.V, output.F)
    to_target = np.array(target.matrix_world.inverted() @ scan.matrix_world, dtype=np.float64)
    V = output.V @ to_target[:3, :3].T + to_target[:3, 3]
    if request.align_to_basis:
        V = shape_keys.rigidly_aligned(V, shape_keys.basis_positions(target))
    key = shape_keys.add_shape_key(target, request.shape_key_name or scan.name, V)
    reports = json.loads(target.get(SHAPE_KEY_REPORTS_PROP, "{}"))
    reports[key.name] = report_format.to_dict(output.report, _unit_mm(output, _layout(request.template_json)),
                                              _report_extra(request, left_out))
    target[SHAPE_KEY_REPORTS_PROP] = json.dumps(reports, sort_keys=True)
    return key


def finish(request, job):
    """The result object (or, with add_to, the target object) of a finished job; raises the job's error."""
    if not job.done:
        raise RuntimeError("finish: the fit has not finished")
    if job.error is not None:
        raise job.error
    left_out = job.left_out
    if request.add_to is not None:
        add_to_result(request, job.output, left_out)
        return request.add_to
    return build_result(request, job.output, left_out)


def fit_object(scan, landmarks=None, landmarks_file="", template_json="", template_object=None,
               subdivision_levels=None, mode=None, max_fit_distance=None, pin_key_points=None, heat_map=True,
               heat_map_max_mm=2.0,
               add_to=None, align_to_basis=True, shape_key_name="", collection=None, scene=None,
               scan_source="", leave_out_group="", keep_generic=None):
    """Fits the template to a scan object, synchronously; returns the new result object, or `add_to` with a new shape key.

    landmarks (name -> xyz in the scan's local frame) or landmarks_file gives the
    landmarks. The fit options left None keep the native defaults (fit_job.FitSettings).
    leave_out_group names a vertex group of the scan left out of the fit (hair, a cap, a
    collar, props: the scan object itself is not changed); keep_generic (template vertex
    group names) keeps those parts of the head as the generic wherever the scan has surface.
    The shape key is named shape_key_name, else after the scan. scan_source (the
    scan's file) is named in errors about the scan, else the scan object is. The scan is
    not modified. Raises InputError (bad scan, landmarks,
    template, or a shape-key target of another topology), SolverFailed, or
    NativeModuleMissing; nothing is added to the scene then.
    """
    request = FitRequest(
        scan=scan, landmarks=landmarks, landmarks_file=landmarks_file, template_json=template_json,
        template_object=template_object,
        settings=fit_job.FitSettings(subdivision_levels=subdivision_levels, mode=mode,
                                     max_fit_distance=max_fit_distance, pin_key_points=pin_key_points,
                                     keep_generic=_names(keep_generic)),
        heat_map=heat_map, heat_map_max_mm=heat_map_max_mm, add_to=add_to, align_to_basis=align_to_basis,
        shape_key_name=shape_key_name, collection=collection, scene=scene, scan_source=scan_source,
        leave_out_group=leave_out_group)
    job = prepare(request)
    job.run()
    return finish(request, job)


def _names(names):
    """A tuple of group names from one name or a sequence of them; None for none."""
    if not names:
        return None
    return (names,) if isinstance(names, str) else tuple(names)


def fit_scan_file(scan_path, landmarks_path, y_up=True, scene=None, unit="auto", **options):
    """Imports a scan file (.obj, .ply, .stl) and fits it with fit_object(landmarks_file=landmarks_path, **options).

    unit is the scan file's length unit ('m', 'cm', 'mm'; 'auto': told from its size).
    Returns the result object (or the shape-key target, with a key named after the file
    unless shape_key_name is given). The imported scan object stays in the scene; it is
    removed again if the fit fails. Raises InputError naming the file for a missing or
    unreadable file.
    """
    scene = scene or bpy.context.scene
    if not os.path.isfile(scan_path):
        raise InputError(f"Scan file not found: {scan_path}")
    if not os.path.isfile(landmarks_path):
        raise InputError(f"Landmark file not found: {landmarks_path}")
    scan = scan_import.import_scan(scan_path, scene.collection, y_up=y_up, unit=unit)
    options.setdefault("shape_key_name", os.path.splitext(os.path.basename(scan_path))[0])
    try:
        return fit_object(scan, landmarks_file=landmarks_path, scene=scene, scan_source=scan_path, **options)
    except Exception:
        mesh = scan.data
        bpy.data.objects.remove(scan, do_unlink=True)
        if mesh.users == 0:
            bpy.data.meshes.remove(mesh)
        raise


def in_scene(obj, scene):
    """True when `obj` is an object of `scene` (not deleted, not only kept by a pointer)."""
    return obj is not None and scene.objects.get(obj.name) == obj


def present(scene, view_layer, obj, request, screen=None):
    """Shows a finished fit: the result (or the shape-key target, its new key active) selected alone and framed, the
    scan drawn as `scene.head_recon_fit.scan_display` says, the heat map shading on when the result has one, and the
    panel's last result and shape-key target set. `screen`: the window's (None: every screen in the file)."""
    options = scene.head_recon_fit
    options.result_object = obj
    if request.add_to is None or options.target_object is None:
        options.target_object = obj  # the next expression goes onto the last result
    if request.add_to is not None:
        obj.active_shape_key_index = len(obj.data.shape_keys.key_blocks) - 1
    if in_scene(request.scan, scene) and request.scan != obj:
        viewport.set_scan_display(request.scan, options.scan_display)
    from . import feature_empties
    collection = feature_empties.points_collection(request.scan)
    if collection is not None:
        feature_empties.set_points_visible(view_layer, collection, False)
    viewport.select_only(view_layer, obj)
    view_layer.update()
    viewport.frame([obj], screen=screen, views=[viewport.FRONT_VIEW])
    heat_map = HEAT_MAP_ATTRIBUTE in obj.data.attributes
    if options.show_heat_map != heat_map:
        options.show_heat_map = heat_map  # its update sets the shading
    else:
        viewport.show_heat_map(heat_map)


def request_from_scene(scene):
    """The FitRequest the panel's settings describe (`scene.head_recon` and `scene.head_recon_fit`).

    Raises InputError when there is no scan, or the landmarks come from feature points
    the scan does not have.
    """
    from . import fit_properties
    options = scene.head_recon_fit
    scan, template_object, template_json, _, _ = fit_properties.scene_inputs(scene)
    check_scan(scan)
    if not in_scene(scan, scene):
        raise InputError(f"The scan '{scan.name}' is no longer in the scene (deleted?): import or pick a scan.")
    if options.add_to_existing and (options.target_object is None or not in_scene(options.target_object, scene)):
        last = options.result_object
        options.target_object = last if last is not None and in_scene(last, scene) and REPORT_PROP in last else None
    request = FitRequest(
        scan=scan, template_json=template_json, template_object=template_object,
        settings=fit_properties.fit_settings(scene),
        heat_map=options.heat_map, heat_map_max_mm=options.heat_map_max_mm,
        add_to=options.target_object if options.add_to_existing else None,
        align_to_basis=options.align_to_basis, scene=scene, leave_out_group=options.leave_out_group)
    if options.add_to_existing and options.target_object is None:
        raise InputError("Add as Shape Key is on but there is no result to add it to: fit a head first, "
                         "or pick an earlier result.")
    if options.landmark_source == 'FILE':
        if not options.landmarks_file:
            raise InputError("No landmark file chosen: pick one, or take the landmarks from the feature points.")
        request.landmarks_file = bpy.path.abspath(options.landmarks_file)
    else:
        from . import feature_empties
        collection = feature_empties.points_collection(scan)
        if collection is None:
            raise InputError(f"'{scan.name}' has no feature points: press Place Feature Points, "
                             f"or take the landmarks from a file.")
        # Key points, and the non-key points the user moved by hand (fitted where put).
        request.landmarks = feature_empties.landmarks_from_empties(collection)
    return request
