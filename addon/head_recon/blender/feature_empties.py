"""Feature points as empties: one collection per scan, kept consistent while the artist edits.

Every empty is a child of its scan with an identity parent inverse, so its location is
its position in the scan's own frame (the frame landmark files and the fit use). Each
carries "head_recon_point" (the template's point name) and "head_recon_kind" ('key',
'derived' or 'back'); the collection carries "head_recon_scan" (the scan object) and
"head_recon_template_json". A key empty may be marked "head_recon_estimated" (the landmarks
lacked it: the fit estimates it unless it is moved) or "head_recon_review" (given, but Detect
Landmarks was unsure of it: the fit uses it, the viewport asks to check it); moving it clears
either mark.

Views are Blender's: the front view (numpad 1) looks along +y, the side view (numpad 3)
along -x (the subject's left), so a scan stood up like the generic head (z up, facing
-y) is seen as the template's front and side views. A depsgraph_update_post handler
watches the empties: a moved empty snaps onto the scan along its view, the non-key
empties its key point drives follow (eq. 3.2), the other eye mirrors it when Symmetric
Eyes is on, and the back-of-head empties follow the side-view proportion.
"""

import contextlib
import logging
import math

import bpy
import numpy as np
from bpy.app.handlers import persistent
from mathutils import Matrix

from ..core import feature_layout, native
from ..core.errors import HeadReconError, InputError
from .mesh import mesh_to_arrays

_log = logging.getLogger(__name__)

POINT_PROP = "head_recon_point"
KIND_PROP = "head_recon_kind"
SCAN_PROP = "head_recon_scan"
TEMPLATE_PROP = "head_recon_template_json"
KEY, DERIVED, BACK = "key", "derived", "back"

# Empty look per kind: display type, radius in template units (metres), object colour.
LOOK = {
    KEY: ('SPHERE', 0.004, (1.0, 0.85, 0.1, 1.0)),
    DERIVED: ('PLAIN_AXES', 0.0025, (0.9, 0.2, 0.15, 1.0)),
    BACK: ('CUBE', 0.003, (0.2, 0.45, 1.0, 1.0)),
}
SIDE_SNAP_DISTANCE = 0.03  # template units: a side-view snap farther than this is left alone
# Blender's view axes as the template's: x to the subject's left, y up, z to the viewer
# in the front view. world = VIEW_TO_WORLD @ view.
VIEW_TO_WORLD = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])

_surfaces = {}  # scan object name -> (fingerprint, ScanSurface)
_seen = {}      # collection name -> {point name: (x, y, z)} as last written or read
_busy = False


@contextlib.contextmanager
def _not_following():
    """Empties moved inside are the add-on's own edits: the depsgraph handler does not follow them."""
    global _busy
    _busy = True
    try:
        yield
    finally:
        _busy = False


# --- Collections and empties -------------------------------------------------------------

def collection_name(scan):
    return f"{scan.name} feature points"


def points_collection(scan):
    """The feature-point collection of a scan object, or None."""
    for collection in bpy.data.collections:
        if collection.get(SCAN_PROP) == scan:
            return collection
    return None


def _collection_of(source):
    if isinstance(source, bpy.types.Collection):
        return source
    if isinstance(source, bpy.types.Scene):
        scan = source.head_recon.scan_object
        if scan is None:
            raise InputError("No scan picked: choose the scan in the Head Recon panel.")
        collection = points_collection(scan)
        if collection is None:
            raise InputError(f"'{scan.name}' has no feature points yet: press Place Feature Points.")
        return collection
    raise InputError(f"Expected a scene or a feature-point collection, got {type(source).__name__}.")


def _empties(collection):
    """name -> empty of a feature-point collection."""
    return {obj[POINT_PROP]: obj for obj in collection.objects if POINT_PROP in obj}


def counts(collection):
    """{'key': n, 'derived': n, 'back': n}: the collection's empties by kind."""
    kinds = {KEY: 0, DERIVED: 0, BACK: 0}
    for obj in collection.objects:
        kind = obj.get(KIND_PROP)
        if kind in kinds:
            kinds[kind] += 1
    return kinds


def count_text(collection):
    """The collection's points as the panel and the reports count them, e.g. "138 feature points (20 key, ...)"."""
    kinds = counts(collection)
    return (f"{sum(kinds.values())} feature points ({kinds[KEY]} key, {kinds[DERIVED]} derived, "
            f"{kinds[BACK]} back of head)")


def scan_of(collection):
    scan = collection.get(SCAN_PROP)
    if scan is None or scan.type != 'MESH':
        raise InputError(f"'{collection.name}' belongs to no scan mesh (was the scan deleted?).")
    return scan


def layout_of(collection):
    return feature_layout.layout_for(collection.get(TEMPLATE_PROP, ""))


def _location(obj, scan):
    if obj.parent == scan and _is_identity(obj.matrix_parent_inverse):
        return tuple(obj.location)
    local = scan.matrix_world.inverted() @ obj.matrix_world.translation
    return tuple(local)


def _is_identity(matrix):
    return all(abs(matrix[i][j] - (i == j)) < 1e-12 for i in range(4) for j in range(4))


def _read(collection, names, empties=None):
    scan = scan_of(collection)
    empties = _empties(collection) if empties is None else empties
    missing = [n for n in names if n not in empties]
    if missing:
        raise InputError(f"'{collection.name}' lacks the empties {', '.join(missing[:5])}"
                         f"{' ...' if len(missing) > 5 else ''}: place the feature points again.")
    return np.array([_location(empties[n], scan) for n in names], dtype=np.float64)


def _write(collection, names, positions, empties=None):
    empties = _empties(collection) if empties is None else empties
    seen = _seen.setdefault(collection.name, {})
    for name, p in zip(names, positions):
        p = tuple(float(c) for c in p)
        obj = empties[name]
        if tuple(obj.location) != p:
            obj.location = p
        seen[name] = tuple(obj.location)


# Custom property of a non-key empty the user moved by hand (the fit then uses it as placed).
PLACED_PROP = "head_recon_placed"


def placed_by_hand(collection):
    """Names of the non-key empties the user moved by hand since they were last derived."""
    return sorted(name for name, obj in _empties(collection).items() if obj.get(PLACED_PROP))


def _mark_placed(empties, names, placed):
    for name in names:
        if placed:
            empties[name][PLACED_PROP] = True
        elif PLACED_PROP in empties[name]:
            del empties[name][PLACED_PROP]


def landmarks_from_empties(source, include_derived=False):
    """The feature points of a scene's scan (or of a feature-point collection) as a dict name -> (x, y, z).

    Positions are in the scan object's local frame, what `_native.fit_head` takes as
    landmarks. By default the key points and the non-key points the user moved by hand
    (the fit derives the others itself, and uses these as placed); key points marked for review are given like
    the others; a key point placed by estimate
    (the landmark file lacked it) and not moved since is left for the fit to estimate, unless
    most were (placed from five points, the estimates snapped onto the scan are given);
    include_derived adds every non-key point. Raises InputError when there is no scan or no feature points.
    """
    collection = _collection_of(source)
    layout = layout_of(collection)
    if include_derived:
        names = layout.names
    else:
        placed = set(placed_by_hand(collection))
        estimated = set(estimated_points(collection))
        if len(estimated) * 2 >= len(layout.key_names):
            # Placed from few points: the estimates snapped onto the scan are the best there is; those with no
            # scan under them are left to the fit.
            estimated = {n for n in estimated if _empties(collection)[n].get(OFF_SCAN_PROP)}
        names = [n for n in layout.names
                 if (layout.key[layout.index[n]] and n not in estimated) or n in placed]
    return {n: tuple(float(c) for c in p) for n, p in zip(names, _read(collection, names))}


# --- The scan surface and views ------------------------------------------------------------

def _fingerprint(scan):
    return (scan.data.name, len(scan.data.vertices), len(scan.data.polygons))


def scan_surface(scan):
    """The native ScanSurface of a scan object's mesh (local frame), built once and rebuilt when the mesh changes.

    A point cloud's surface is its Poisson reconstruction. Raises InputError for a scan
    that is not a mesh or has no vertices.
    """
    surface = cached_surface(scan)
    if surface is not None:
        return surface
    V, F = mesh_to_arrays(scan)
    if len(V) == 0:
        raise InputError(f"'{scan.name}' has no vertices.")
    surface = feature_layout.surface_of(V, F)
    _surfaces[scan.name] = (_fingerprint(scan), surface)
    return surface


def cached_surface(scan):
    """The ScanSurface scan_surface() built for the scan's current mesh, or None if there is none (never builds one)."""
    cached = _surfaces.get(scan.name)
    if cached is not None and cached[0] == _fingerprint(scan):
        return cached[1]
    return None


def _view_to_local(scan):
    """3 by 3: view-axis directions to the scan's local directions."""
    R = np.array(scan.matrix_world.to_3x3(), dtype=np.float64)
    return np.linalg.inv(R) @ VIEW_TO_WORLD


def _snap(scan, layout, names, positions, to_generic_scale, hits=None):
    """positions of `names` (#n by 3, scan frame) moved onto the scan along each point's view.

    hits, a set, gets the names that did land on the scan.
    """
    if not names:
        return positions
    surface = scan_surface(scan)
    to_local = _view_to_local(scan)
    directions = np.array([to_local @ layout.view_direction(n) for n in names])
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)  # the object's scale (a mm scan) is not a length
    side = SIDE_SNAP_DISTANCE / to_generic_scale
    limits = [math.inf if layout.view[n] == feature_layout.FRONT else side for n in names]
    snapped, hit = feature_layout.snap(surface, positions, directions, limits)
    if hits is not None:
        hits.update(n for n, h in zip(names, hit) if h)
    return snapped


# --- Placing, following, loading, saving -----------------------------------------------------

def _new_empty(name, kind, scan, collection, size):
    display, _, colour = LOOK[kind]
    obj = bpy.data.objects.new(name, None)
    obj.empty_display_type = display
    obj.empty_display_size = size
    obj.color = colour
    obj.show_in_front = kind != BACK  # the back points sit behind the head
    obj[POINT_PROP] = name
    obj[KIND_PROP] = kind
    collection.objects.link(obj)
    obj.parent = scan
    obj.matrix_parent_inverse.identity()
    return obj


def _clear(collection):
    for obj in list(collection.objects):
        if POINT_PROP in obj:
            bpy.data.objects.remove(obj, do_unlink=True)
    _seen.pop(collection.name, None)


def read_landmark_file(path, layout, scan=None):
    """name -> (x, y, z) from a landmark file (project JSON, iBUG-68/51, ..., or a list of five points), missing key
    points estimated; the result's `estimated` names the points the file lacked.

    A plain list of five points is read as FIVE_POINTS (eye outer corners, nose tip, mouth
    corners; the order of left and right told from `scan`'s shape). Key points the native
    reader cannot estimate are taken from the template under the similarity of the
    registration landmarks given. Raises InputError (one line naming the file) for an
    unreadable file, unknown names or too few points to place the face.
    """
    P = feature_layout.read_point_list(path)
    if P is not None and len(P) == 5:
        if scan is None:
            raise InputError(f"{path}: a list of five points needs the scan, to tell left from right.")
        V, _ = mesh_to_arrays(scan)
        named = feature_layout.five_points_facing(P, V.mean(axis=0))
        given = set(named)
        completed, _ = layout.estimate_key_points(named)
    else:
        landmarks = native.call("load_landmarks", path, layout.template)
        given = set(landmarks.points)
        completed = complete_key_points(landmarks, layout)
    points = LandmarkPoints((n, np.asarray(p, dtype=np.float64)) for n, p in completed.items())
    points.estimated = {n for n in points if n not in given}
    try:
        layout.check_keys(points)
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None
    return points


def complete_key_points(landmarks, layout):
    """name -> xyz (scan frame) with every key point: `landmarks` (native Landmarks, or a dict name -> xyz) as given,
    the key points it lacks by the template's rule (native complete_key_points), else from the template under the
    similarity of the registration landmarks given. Raises InputError when neither can place them (fewer than 3
    registration landmarks)."""
    if isinstance(landmarks, dict):
        landmarks = native.module().Landmarks(
            points={n: np.asarray(p, dtype=np.float64) for n, p in landmarks.items()})
    try:
        return dict(native.call("complete_key_points", landmarks, layout.template).points)
    except InputError:
        named = {n: np.asarray(p, dtype=np.float64) for n, p in landmarks.points.items()}
        if sum(n in named for n in layout.registration_names) < 3:
            raise
        completed, _ = layout.estimate_key_points(named)
        return completed


def needs_standing_up(points, layout):
    """True when most key points of `points` (a LandmarkPoints) are estimates: they are snapped onto the scan along
    the front and side views, which needs the scan stood up first."""
    return len(getattr(points, "estimated", ())) * 2 >= len(layout.key_names)


def stand_up_from(scan, layout, points):
    """Sets the scan object's transform from the registration of `points` (name -> xyz, scan frame), as
    stand_scan_up does from the empties; returns the similarity's scale."""
    to_generic = layout.registration(points)
    stand_up = np.eye(4)
    stand_up[:3, :3] = VIEW_TO_WORLD
    scan.matrix_world = Matrix([list(row) for row in stand_up @ to_generic.matrix()])
    return to_generic.scale


class LandmarkPoints(dict):
    """name -> xyz, with `estimated`: the names the landmark file lacked (estimated from the others), and `review`:
    key points given but to be checked (a detector was unsure of them)."""

    estimated = frozenset()
    review = frozenset()


# Custom property of a key empty the landmark file lacked: placed by estimate, so the fit estimates it itself
# unless the user moves it.
ESTIMATED_PROP = "head_recon_estimated"


# Custom property of an estimated key empty that found no scan to snap onto.
OFF_SCAN_PROP = "head_recon_off_scan"


# Custom property of a key empty given but to be checked (Detect Landmarks was unsure of it): the fit uses it as
# placed; moving it clears the mark.
REVIEW_PROP = "head_recon_review"


def estimated_points(collection):
    """Names of the key empties placed by estimate and not moved since."""
    return sorted(name for name, obj in _empties(collection).items() if obj.get(ESTIMATED_PROP))


def review_points(collection):
    """Names of the key empties marked for checking (given, but the detector was unsure) and not moved since."""
    return sorted(name for name, obj in _empties(collection).items() if obj.get(REVIEW_PROP))


def first_guess(scan, layout):
    """Key points (name -> xyz, scan frame): the template scaled to the scan's bounds in Blender's front view, then
    aligned to the scan's vertices by iterated closest points."""
    V, _ = mesh_to_arrays(scan)
    M = np.array(scan.matrix_world, dtype=np.float64)
    view_to_local = np.eye(4)
    view_to_local[:3, :3] = VIEW_TO_WORLD
    view_to_local = np.linalg.inv(M) @ view_to_local
    local_to_view = np.linalg.inv(view_to_local)
    V_view = V @ local_to_view[:3, :3].T + local_to_view[:3, 3]
    guess = view_to_local @ layout.first_guess(V_view)
    refined = layout.fit_to_points(V, guess)
    return layout.key_points_from(refined)


def place_feature_points(scene, scan, layout, landmarks=None):
    """Creates (or replaces) the scan's feature-point collection: key, derived and back-of-head empties.

    landmarks (name -> xyz in the scan frame, with every key point) gives the key points
    and any other points it holds, exactly; without it the key points are a first guess
    from the scan's bounds, snapped onto the scan. Derived points are snapped onto the
    scan along their views. Raises InputError before anything changes if the scan is not
    a usable mesh or the points are degenerate.
    """
    if scan is None or scan.type != 'MESH':
        kind = "nothing" if scan is None else f"'{scan.name}' ({scan.type.lower()})"
        raise InputError(f"The scan must be a mesh object, got {kind}.")
    scan_surface(scan)  # fails early for an unusable scan
    keys = dict(landmarks) if landmarks is not None else first_guess(scan, layout)
    scale = layout.registration(keys).scale
    # Snapped onto the scan along their views: a first guess, and estimates on a scan stood up from few points.
    to_snap = layout.key_names if landmarks is None else (
        sorted(landmarks.estimated) if needs_standing_up(landmarks, layout) else [])
    on_scan = set()
    if to_snap:
        snapped = _snap(scan, layout, to_snap, np.array([keys[n] for n in to_snap]), scale, hits=on_scan)
        keys.update(zip(to_snap, snapped))
    P = layout.derive(keys)
    unsnapped = [n for n in layout.names if n not in keys]  # derived, not given
    rows = [layout.index[n] for n in unsnapped]
    P[rows] = _snap(scan, layout, unsnapped, P[rows], scale)
    for name, p in keys.items():
        if name in layout.index:
            P[layout.index[name]] = p
    back = layout.back_points(P, scene.head_recon.back_of_head_proportion)

    collection = points_collection(scan)
    if collection is None:
        collection = bpy.data.collections.new(collection_name(scan))
        scene.collection.children.link(collection)
        collection[SCAN_PROP] = scan
    _clear(collection)
    collection[TEMPLATE_PROP] = layout.json_path
    with _not_following():
        for name in layout.names:
            kind = KEY if layout.key[layout.index[name]] else DERIVED
            _new_empty(name, kind, scan, collection, LOOK[kind][1] / scale)
        for name in layout.back_names:
            _new_empty(name, BACK, scan, collection, LOOK[BACK][1] / scale)
        empties = _empties(collection)
        for name in getattr(landmarks, "estimated", ()):
            if name in empties:
                empties[name][ESTIMATED_PROP] = True
                if to_snap and name not in on_scan:
                    empties[name][OFF_SCAN_PROP] = True  # no scan there (the ears of a face scan)
        for name in getattr(landmarks, "review", ()):
            if name in empties and layout.key[layout.index[name]]:
                empties[name][REVIEW_PROP] = True
        _write(collection, layout.names, P)
        _write(collection, layout.back_names, back)
    view_layer = bpy.context.view_layer
    set_points_visible(view_layer, collection, True)
    show_derived(view_layer, collection, scene.head_recon.show_derived_points)
    return collection


def follow(scene, collection, moved):
    """After the empties named in `moved` were moved: snap them, mirror eyes, re-derive driven points, move the back points."""
    layout = layout_of(collection)
    moved = [n for n in moved if n in layout.index]
    if not moved:
        return
    empties = _empties(collection)
    P = _read(collection, layout.names, empties)
    scale = layout.registration(dict(zip(layout.names, P))).scale
    rows = [layout.index[n] for n in moved]
    scan = scan_of(collection)
    P[rows] = _snap(scan, layout, moved, P[rows], scale)
    if scene.head_recon.symmetric_eyes:
        eyes = [n for n in moved
                if n in layout.eye_names and layout.mirror[n] != n and layout.mirror[n] not in moved]
        if eyes:
            P = layout.mirror_edit(P, eyes)
            partners = [layout.mirror[n] for n in eyes]
            rows = [layout.index[n] for n in partners]
            P[rows] = _snap(scan, layout, partners, P[rows], scale)
            moved = moved + partners
    moved_keys = [n for n in moved if layout.key[layout.index[n]]]
    if moved_keys:
        driven = [n for n in layout.driven_by(moved_keys) if n not in moved]
        derived = layout.derive({n: P[layout.index[n]] for n in layout.key_names})
        rows = [layout.index[n] for n in driven]
        P[rows] = _snap(scan, layout, driven, derived[rows], scale)
    else:
        driven = []
    back = layout.back_points(P, scene.head_recon.back_of_head_proportion)
    _write(collection, layout.names, P, empties)
    _write(collection, layout.back_names, back, empties)
    # Non-key points moved by hand (and their mirrored partners) are fitted where they
    # are; points re-derived from moved key points are derived again.
    _mark_placed(empties, [n for n in moved if not layout.key[layout.index[n]]], True)
    for name in moved:  # an estimated point the user moved is placed now, a point to check is checked
        for prop in (ESTIMATED_PROP, OFF_SCAN_PROP, REVIEW_PROP):
            if prop in empties[name]:
                del empties[name][prop]
    _mark_placed(empties, driven, False)


def update_back_points(scene, collection):
    """Moves the back-of-head empties to the scene's back-of-head proportion."""
    layout = layout_of(collection)
    P = _read(collection, layout.names)
    _write(collection, layout.back_names, layout.back_points(P, scene.head_recon.back_of_head_proportion))


def on_back_proportion_changed(scene):
    scan = scene.head_recon.scan_object
    collection = points_collection(scan) if scan is not None else None
    if collection is None:
        return
    with _not_following():
        try:
            update_back_points(scene, collection)
        except (HeadReconError, ValueError, RuntimeError) as exc:
            _log.warning("Head Recon: back-of-head points not updated: %s", exc)


def stand_scan_up(collection):
    """Sets the scan object's transform so that its face, registered on the template by the key empties, stands
    in Blender's views as the generic head does (z up, facing -y, template units). The mesh data and the
    scan-frame positions of the empties are unchanged. Returns the similarity's scale."""
    layout = layout_of(collection)
    return stand_up_from(scan_of(collection), layout, dict(zip(layout.names, _read(collection, layout.names))))


def save_landmark_file(path, collection, file_format='JSON'):
    """Writes the collection's feature points (scan frame): 'JSON' the project's format with all 128, 'IBUG68' a JSON list of 68."""
    layout = layout_of(collection)
    P = _read(collection, layout.names)
    if file_format == 'IBUG68':
        feature_layout.write_ibug68(path, layout.ibug68_points(P))
        return
    landmarks = native.module().Landmarks(points=dict(zip(layout.names, P)), source=collection.name)
    native.call("save_landmarks", path, landmarks)


# --- Visibility, selection, deleted scans ---------------------------------------------------------

def _layer_collection(layer, collection):
    if layer.collection == collection:
        return layer
    for child in layer.children:
        found = _layer_collection(child, collection)
        if found is not None:
            return found
    return None


def points_visible(view_layer, collection):
    """True unless the feature-point collection is hidden in the view layer (the eye in the outliner)."""
    layer = _layer_collection(view_layer.layer_collection, collection)
    return layer is not None and not layer.hide_viewport and not layer.exclude


def set_points_visible(view_layer, collection, visible):
    """Shows or hides the feature-point collection in the view layer (the eye in the outliner)."""
    layer = _layer_collection(view_layer.layer_collection, collection)
    if layer is not None:
        layer.hide_viewport = not visible


def show_derived(view_layer, collection, visible):
    """Shows or hides the derived and back-of-head empties (the key points stay); a hidden empty is not selectable."""
    for obj in collection.objects:
        if obj.get(KIND_PROP) in (DERIVED, BACK) and obj.name in view_layer.objects:
            obj.hide_set(not visible, view_layer=view_layer)


def on_show_derived_changed(scene, view_layer):
    scan = scene.head_recon.scan_object
    collection = points_collection(scan) if scan is not None else None
    if collection is not None:
        show_derived(view_layer, collection, scene.head_recon.show_derived_points)


def face_size(collection):
    """The largest extent of the key points in world space (the face's size), 0 without key points."""
    keys = [obj.matrix_world.translation for obj in collection.objects if obj.get(KIND_PROP) == KEY]
    if not keys:
        return 0.0
    return max(max(k[i] for k in keys) - min(k[i] for k in keys) for i in range(3))


def select_point(view_layer, collection, name):
    """Shows the collection, selects the empty of point `name` alone and makes it active; returns it.

    Raises InputError when the collection has no such point.
    """
    obj = _empties(collection).get(name)
    if obj is None:
        raise InputError(f"'{collection.name}' has no point '{name}'.")
    set_points_visible(view_layer, collection, True)
    for other in view_layer.objects:
        if other.select_get():
            other.select_set(False)
    obj.hide_set(False, view_layer=view_layer)
    obj.select_set(True, view_layer=view_layer)
    view_layer.objects.active = obj
    return obj


def point_named_in(text, layout):
    """The longest feature-point name that appears as a word in `text` (an error message), or None."""
    import re
    for name in sorted(layout.names + layout.back_names, key=len, reverse=True):
        if re.search(rf"(?<![A-Za-z0-9_]){re.escape(name)}(?![A-Za-z0-9_])", text):
            return name
    return None


def _deleted(obj):
    """True for an object that is in no collection (deleted from the scene; only a pointer keeps it)."""
    try:
        return obj is None or not obj.users_collection
    except ReferenceError:
        return True


def deleted_scan_collections():
    """The feature-point collections whose scan was deleted."""
    return [c for c in bpy.data.collections if SCAN_PROP in c.keys() and _deleted(c.get(SCAN_PROP))]


def _needs_cleanup():
    if deleted_scan_collections():
        return True
    for scene in bpy.data.scenes:
        settings = getattr(scene, "head_recon", None)
        if settings is not None and settings.scan_object is not None and _deleted(settings.scan_object):
            return True
    return False


def remove_deleted_scans():
    """Removes the feature points of deleted scans and clears the panel's pointers to deleted objects.

    Returns the number of feature-point collections removed.
    """
    removed = 0
    with _not_following():
        for collection in deleted_scan_collections():
            _clear(collection)
            bpy.data.collections.remove(collection)
            removed += 1
    for scene in bpy.data.scenes:
        settings = getattr(scene, "head_recon", None)
        if settings is not None and settings.scan_object is not None and _deleted(settings.scan_object):
            settings.scan_object = None
        options = getattr(scene, "head_recon_fit", None)
        if options is not None:
            for name in ("result_object", "target_object"):
                if getattr(options, name) is not None and _deleted(getattr(options, name)):
                    setattr(options, name, None)
    return removed


_cleanup_pending = False


def _cleanup_later():
    global _cleanup_pending
    _cleanup_pending = False
    try:
        remove_deleted_scans()
    except (HeadReconError, ValueError, RuntimeError, ReferenceError) as exc:
        _log.warning("Head Recon: the points of a deleted scan were not removed: %s", exc)
    return None


def _schedule_cleanup():
    """After a scan was deleted: its points go at the next timer tick (not inside the depsgraph handler).

    Background Blender runs no timers (scripts call remove_deleted_scans() themselves).
    """
    global _cleanup_pending
    if _cleanup_pending or bpy.app.background:
        return
    _cleanup_pending = True
    bpy.app.timers.register(_cleanup_later, first_interval=0.0)


# --- Handlers ---------------------------------------------------------------------------------

def _moved_empties(depsgraph):
    """collection -> names of its empties whose location differs from the last one seen."""
    moved = {}
    for update in depsgraph.updates:
        ident = update.id
        if not isinstance(ident, bpy.types.Object):
            continue
        obj = ident.original
        if update.is_updated_geometry and obj.type == 'MESH':
            _surfaces.pop(obj.name, None)
        if not update.is_updated_transform or POINT_PROP not in obj:
            continue
        for collection in obj.users_collection:
            if SCAN_PROP not in collection:
                continue
            if collection.name not in _seen:  # first look since the data was replaced: nothing moved yet
                _remember(collection)
                continue
            seen = _seen[collection.name]
            if seen.get(obj[POINT_PROP]) != tuple(obj.location):
                moved.setdefault(collection, []).append(obj[POINT_PROP])
    return moved


@persistent
def _on_depsgraph_update(scene, depsgraph):
    if _busy:
        return
    if _needs_cleanup():
        _schedule_cleanup()
    moved = _moved_empties(depsgraph)
    if not moved:
        return
    with _not_following():
        for collection, names in moved.items():
            try:
                follow(scene, collection, names)
            except (HeadReconError, ValueError, RuntimeError) as exc:
                _log.warning("Head Recon: feature points not updated: %s", exc)
                _remember(collection)


def _remember(collection):
    _seen[collection.name] = {n: tuple(o.location) for n, o in _empties(collection).items()}


@persistent
def _on_data_replaced(*_args):
    """After undo, redo or loading a file the scene's data was replaced: forget what was cached about it."""
    _surfaces.clear()
    _seen.clear()
    collections = getattr(bpy.data, "collections", None)  # restricted while add-ons register at startup
    for collection in collections if collections is not None else ():
        if SCAN_PROP in collection:
            _remember(collection)


_HANDLERS = (
    (bpy.app.handlers.depsgraph_update_post, _on_depsgraph_update),
    (bpy.app.handlers.undo_post, _on_data_replaced),
    (bpy.app.handlers.redo_post, _on_data_replaced),
    (bpy.app.handlers.load_post, _on_data_replaced),
)


def install_handlers():
    for handlers, function in _HANDLERS:
        if function not in handlers:
            handlers.append(function)
    _on_data_replaced()


def remove_handlers():
    global _cleanup_pending
    for handlers, function in _HANDLERS:
        while function in handlers:
            handlers.remove(function)
    if bpy.app.timers.is_registered(_cleanup_later):
        bpy.app.timers.unregister(_cleanup_later)
    _cleanup_pending = False
