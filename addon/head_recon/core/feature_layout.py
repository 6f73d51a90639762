"""Feature-point geometry over the native template, in a scan's own frame (no bpy).

The template's rules (thesis 3.5) are defined in generic space: eq. 3.2 maps non-key
points from their key drivers in the front (x, y) and side (z, y) views, mirror partners
reflect across x = 0, back-of-head points follow the side-view proportion. A scan can be
in any pose and units, so every rule here registers the key points onto the template
first (the similarity of the registration landmarks, as the fit does), applies the
native rule in generic space and maps the result back into the scan's frame.
"""

import json
import os

import numpy as np

from . import native
from .errors import InputError

FRONT = "front"
SIDE = "side"

TEMPLATE_FILE = "generic_head.json"
# A feature point is snapped along the front view when it is visible there on the
# template (its own vertex is the first surface seen from the front, within this
# distance in template units), else along the side view from its own side.
VISIBLE_TOLERANCE = 0.002

_templates = {}  # absolute JSON path -> (mtime, FeatureLayout)


# A five-point landmark list (MeshMonk's, and what a click-five-points session gives), in this order: the subject's
# right then left eye outer corner, the nose tip, the right then left mouth corner.
FIVE_POINTS = ("eye_outer_corner_right", "eye_outer_corner_left", "nose_tip", "mouth_corner_right", "mouth_corner_left")

DATA_DIR = "data"
BUILD_HINT = ("build it with `bash scripts/setup.sh` in the head_recon source repository (it copies "
              "blend_templates/ into addon/head_recon/data/), or install the packaged add-on "
              "(scripts/package_extension.py)")


def package_dir():
    """The add-on's own folder with links resolved, so a linked add-on finds the files beside its real ones."""
    return os.path.dirname(os.path.dirname(os.path.realpath(__file__)))


def data_dir():
    """The add-on's data folder (head_recon/data/): the generic head's template JSON and mesh."""
    return os.path.join(package_dir(), DATA_DIR)


def default_template_path():
    """generic_head.json in the add-on's own data folder (it may not exist: see missing_template_message)."""
    return os.path.join(data_dir(), TEMPLATE_FILE)


def missing_template_message():
    """Why the generic head cannot be loaded and how to fix it, or "" when its files are in place."""
    path = default_template_path()
    if not os.path.isfile(path):
        return f"The generic head is missing from the add-on ({path} not found): {BUILD_HINT}."
    return ""


def layout_for(json_path=""):
    """The FeatureLayout of a template JSON (default: the generic head), loaded once per file version.

    A generic_head.json path that no longer exists (a .blend saved with another copy of
    the add-on) means the add-on's own generic head. Raises InputError naming the file
    and field for a missing or malformed template.
    """
    if json_path and not os.path.isfile(json_path) and os.path.basename(json_path) == TEMPLATE_FILE:
        json_path = ""
    path = os.path.abspath(json_path or default_template_path())
    try:
        mtime = os.path.getmtime(path)
    except OSError:
        if not json_path:
            raise InputError(missing_template_message()) from None
        raise InputError(f"Template file not found: {path}") from None
    cached = _templates.get(path)
    if cached is not None and cached[0] == mtime:
        return cached[1]
    layout = FeatureLayout(native.call("load_template", path))
    _templates[path] = (mtime, layout)
    return layout


class FeatureLayout:
    """A template's feature points and what is derived from them, precomputed once.

    names (#points, index order), key (#points bool), back_names (#back), drivers
    (non-key name -> set of its front and side driver names), mirror (name -> partner),
    side (name -> 'left', 'right' or 'mid'), view (name -> FRONT or SIDE: FRONT when the
    point is visible from the front on the template) and eye_names.
    """

    def __init__(self, template):
        self.template = template
        self._surface = None
        points = template.points
        self.names = [p.name for p in points]
        self.index = {name: i for i, name in enumerate(self.names)}
        self.key = np.array([p.key for p in points], dtype=bool)
        self.key_names = [p.name for p in points if p.key]
        self.back_names = [b.name for b in template.back_points]
        self.drivers = {p.name: set(p.front_drivers) | set(p.side_drivers) for p in points if not p.key}
        self.mirror = {p.name: p.mirror for p in points}
        self.side = {p.name: p.side for p in points}
        self.eye_names = {n for n in self.names if "eye" in n or "lid" in n}
        self.positions = np.asarray(template.positions(), dtype=np.float64)
        self.registration_names = list(template.registration_landmarks)
        self.view = self._visible_views()
        self.json_path = template.json_path

    def _visible_views(self):
        surface = self.surface()
        front = np.tile([0.0, 0.0, -1.0], (len(self.names), 1))
        _, seen = snap(surface, self.positions, front, VISIBLE_TOLERANCE)
        return {name: FRONT if f else SIDE for name, f in zip(self.names, seen)}

    def view_direction(self, name):
        """The direction a point is snapped along, in view axes: (0, 0, -1) front, (-1, 0, 0) from the left, (1, 0, 0) from the right."""
        if self.view[name] == FRONT:
            return np.array([0.0, 0.0, -1.0])
        return np.array([1.0 if self.side[name] == "right" else -1.0, 0.0, 0.0])

    def driven_by(self, moved):
        """Names of the non-key points with a driver among `moved` (an iterable of names)."""
        moved = set(moved)
        return [name for name in self.names if name in self.drivers and self.drivers[name] & moved]

    def check_keys(self, points):
        """Raises InputError naming the key points missing from `points` (a dict name -> xyz)."""
        missing = [name for name in self.key_names if name not in points]
        if missing:
            raise InputError(f"Missing key points: {', '.join(missing)}.")

    def registration(self, points):
        """The similarity taking the scan frame to generic space, from the registration landmarks in `points`.

        `points` is a dict name -> (x, y, z) in the scan's frame. Raises InputError with
        fewer than 3 registration landmarks or when they are degenerate.
        """
        used = [name for name in self.registration_names if name in points]
        if len(used) < 3:
            raise InputError("At least 3 registration landmarks (eye corners, nose, mouth corners) are needed.")
        source = np.array([points[name] for name in used], dtype=np.float64)
        target = self.positions[[self.index[name] for name in used]]
        return native.call("register_similarity", source, target).transform

    def estimate_key_points(self, points):
        """(all key points, estimated names): the key points missing from `points` (dict name -> xyz, scan frame) taken
        from the template under the similarity of the registration landmarks given (at least 3, e.g. the five of
        eye outer corners, nose tip and mouth corners); the given points are kept as they are.

        Rough: snap the estimated points onto the scan and refine them. Raises InputError with fewer than 3
        registration landmarks.
        """
        to_generic = self.registration(points)
        template_keys = to_generic.inverse().apply(self.positions[self.key])
        out = {name: np.asarray(points[name], dtype=np.float64) for name in points}
        estimated = set()
        for name, p in zip(self.key_names, template_keys):
            if name not in out:
                out[name] = p
                estimated.add(name)
        return out, estimated

    def derive(self, points):
        """All feature points (#points by 3, scan frame) from the key points in `points` (dict name -> xyz).

        Key points are returned as given; non-key points follow their drivers by eq. 3.2 in
        generic space. Raises InputError for missing key points or coinciding drivers.
        """
        self.check_keys(points)
        to_generic = self.registration(points)
        keys = {name: np.asarray(points[name], dtype=np.float64) for name in self.key_names}
        generic = to_generic.apply(np.array(list(keys.values())))
        landmarks = native.module().Landmarks(points=dict(zip(keys, generic)))
        derived = native.call("derive_feature_points", self.template, landmarks)
        out = to_generic.inverse().apply(derived)
        for name, p in keys.items():
            out[self.index[name]] = p
        return out

    def back_points(self, all_points, proportion):
        """The back-of-head points (#back by 3, scan frame) for #points by 3 feature points in the scan frame.

        proportion 1 follows the side-view ratio of thesis 3.5, 0 keeps the generic's back
        shape. Raises InputError for a negative proportion or degenerate key points.
        """
        all_points = np.asarray(all_points, dtype=np.float64)
        to_generic = self.registration(dict(zip(self.names, all_points)))
        back = native.call("back_of_head_points", self.template, to_generic.apply(all_points), float(proportion))
        return to_generic.inverse().apply(back)

    def mirror_edit(self, all_points, edited):
        """#points by 3 (scan frame) with the mirror partner of every edited point reflected across the face's midplane."""
        all_points = np.asarray(all_points, dtype=np.float64)
        to_generic = self.registration(dict(zip(self.names, all_points)))
        mirrored = native.call("mirror_edit", self.template, to_generic.apply(all_points), list(edited))
        return to_generic.inverse().apply(mirrored)

    def first_guess(self, V_view):
        """4 by 4 matrix taking the template into a scan given in view axes (#V by 3: x to the subject's left, y up, z to the viewer).

        A uniform scale making the template's face (its feature points off the ears) as
        wide as the scan, centred on the scan in x and y, the nose tip at the scan's front
        in z. Rough: refine it with fit_to_points. Raises InputError for an empty or flat scan.
        """
        V_view = np.asarray(V_view, dtype=np.float64)
        if V_view.ndim != 2 or V_view.shape[1] != 3 or len(V_view) == 0:
            raise InputError("The scan has no vertices.")
        lo, hi = V_view.min(axis=0), V_view.max(axis=0)
        face_lo, face_hi = self.face_bounds()
        if not hi[0] - lo[0] > 0 or not hi[1] - lo[1] > 0:
            raise InputError("The scan is flat or a single point; it cannot hold a face.")
        scale = (hi[0] - lo[0]) / (face_hi[0] - face_lo[0])
        nose_z = self.positions[self.index["nose_tip"], 2] if "nose_tip" in self.index else face_hi[2]
        matrix = np.diag([scale, scale, scale, 1.0])
        matrix[:3, 3] = [0.5 * (lo[0] + hi[0]) - 0.5 * scale * (face_lo[0] + face_hi[0]),
                         0.5 * (lo[1] + hi[1]) - 0.5 * scale * (face_lo[1] + face_hi[1]),
                         hi[2] - scale * nose_z]
        return matrix

    def face_bounds(self):
        """(lo, hi), each (3,): the bounding box of the template's face, its feature points off the ears."""
        face = self.positions[[i for i, n in enumerate(self.names) if "ear" not in n]]
        return face.min(axis=0), face.max(axis=0)

    def surface(self):
        """The template mesh's ScanSurface (built on first use)."""
        if self._surface is None:
            self._surface = native.call("ScanSurface", self.template.mesh)
        return self._surface

    def fit_to_points(self, points, matrix, iterations=80, trim=6.0, max_points=20000):
        """Refines a 4 by 4 template-to-scan similarity by iterated closest points from the scan's points.

        points: #P by 3 scan vertices or cloud points (a partial scan is a part of a head,
        so each of its points has a counterpart on the whole template head). Each round maps
        the points into the template's frame, pairs them with their closest template surface
        points, drops pairs farther than `trim` times the median distance (only stray points:
        another person's face is far from the template in places, and those pairs hold the
        pose) and solves the similarity (Umeyama) again. At most max_points evenly spaced points are used.
        Returns the refined matrix.
        """
        points = np.asarray(points, dtype=np.float64)
        if len(points) > max_points:
            points = points[np.linspace(0, len(points) - 1, max_points).astype(np.int64)]
        matrix = np.asarray(matrix, dtype=np.float64)
        surface = self.surface()
        for _ in range(iterations):
            inverse = np.linalg.inv(matrix)
            in_template = points @ inverse[:3, :3].T + inverse[:3, 3]
            near = surface.closest_points(in_template)
            distance = near.distances
            keep = distance <= trim * max(np.median(distance), 1e-12)
            if keep.sum() < 3:
                break
            updated = native.call("register_similarity", near.points[keep], points[keep]).transform.matrix()
            converged = np.abs(updated - matrix).max() < 1e-9 * max(1.0, np.abs(matrix).max())
            matrix = updated
            if converged:
                break
        return matrix

    def key_points_from(self, matrix):
        """The template's key points (dict name -> xyz) under a 4 by 4 matrix."""
        matrix = np.asarray(matrix, dtype=np.float64)
        keys = self.positions[self.key] @ matrix[:3, :3].T + matrix[:3, 3]
        return dict(zip(self.key_names, keys))

    def ibug68_points(self, all_points):
        """68 by 3 points in iBUG-68 order taken from #points by 3 feature points."""
        mapping = self.template.ibug68
        if len(mapping) != 68:
            raise InputError(f"The template maps {len(mapping)} iBUG-68 indices, not 68.")
        all_points = np.asarray(all_points, dtype=np.float64)
        return np.array([all_points[self.index[mapping[i]]] for i in range(68)])


def surface_of(V, F):
    """A native ScanSurface of a mesh (V #V by 3, F #F by 3 or 4), or of a point cloud's Poisson reconstruction (F empty).

    Raises InputError for an empty scan or one the reconstruction rejects.
    """
    V = np.ascontiguousarray(V, dtype=np.float64)
    F = np.ascontiguousarray(F, dtype=np.int32).reshape(-1, F.shape[1] if np.ndim(F) == 2 and F.size else 3)
    if len(F) == 0:
        return native.call("ScanSurface", native.call("reconstruct_surface", V).mesh)
    return native.call("ScanSurface", V, F)


def snap(surface, points, directions, max_distances):
    """Points (#P by 3) moved onto the surface along their view directions (#P by 3); returns (points, hit #P).

    max_distances (#P): a hit farther than this from the point counts as a miss, and
    the point stays where it was.
    """
    points = np.array(points, dtype=np.float64).reshape(-1, 3)
    directions = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
    max_distances = np.broadcast_to(np.asarray(max_distances, dtype=np.float64), (len(points),))
    hit = np.zeros(len(points), dtype=bool)
    groups = {}
    for i, (d, m) in enumerate(zip(map(tuple, directions), max_distances)):
        groups.setdefault((d, float(m)), []).append(i)
    for (d, m), rows in groups.items():
        options = native.module().BackprojectOptions(view_direction=np.array(d), max_distance=m)
        projection = native.call("backproject", points[rows], surface, options)
        points[rows] = projection.points
        hit[rows] = projection.hit
    return points, hit


def write_ibug68(path, points68):
    """Writes 68 by 3 points as an iBUG-68 JSON list of [x, y, z] (what load_landmarks reads back)."""
    points68 = np.asarray(points68, dtype=np.float64)
    if points68.shape != (68, 3) or not np.isfinite(points68).all():
        raise InputError("iBUG-68 needs 68 finite points.")
    try:
        with open(path, "w") as out:
            json.dump([[float(c) for c in p] for p in points68], out, indent=1)
    except OSError as exc:
        raise InputError(f"Cannot write {path}: {exc.strerror}") from exc


def read_point_list(path):
    """#P by 3 points from a plain list file (a JSON list of [x, y, z], .npy, or text/CSV with three numbers a line),
    or None when `path` holds something else (a named landmark file). Raises InputError for an unreadable file."""
    ext = os.path.splitext(path)[1].lower()
    try:
        if ext == ".npy":
            P = np.load(path, allow_pickle=False)
        elif ext in (".json", ".ljson"):
            with open(path) as f:
                data = json.load(f)
            if not isinstance(data, list):
                return None
            P = np.array(data, dtype=np.float64)
        else:
            rows = []
            with open(path) as f:
                for line in f:
                    line = line.split("#")[0].strip()
                    if line:
                        rows.append([float(v) for v in line.replace(",", " ").split()])
            P = np.array(rows, dtype=np.float64)
    except (OSError, ValueError) as exc:
        raise InputError(f"{path}: cannot read it as a list of points ({exc}).") from None
    if P.ndim != 2 or P.shape[1] != 3:
        return None
    return P


def five_points_facing(P, surface_centre):
    """The five points (5 by 3, FIVE_POINTS order) as name -> xyz, the eyes and mouth corners swapped if the order
    is the other way round (subject's left first): eyes' right-to-left direction × the face's up must point out
    of the face, away from `surface_centre` (the scan's centroid, behind the nose tip)."""
    P = np.asarray(P, dtype=np.float64)
    right_to_left = (P[1] - P[0]) + (P[4] - P[3])
    up = 0.5 * (P[0] + P[1]) - 0.5 * (P[3] + P[4])
    outward = P[2] - np.asarray(surface_centre, dtype=np.float64)
    if np.dot(np.cross(right_to_left, up), outward) < 0:
        P = P[[1, 0, 2, 4, 3]]
    return dict(zip(FIVE_POINTS, P))
