"""Ground-truth cases: complete heads cut into scans the way scanners give them.

A case holds a scan (mesh or point cloud) in an unknown frame and units, its iBUG-68
landmarks with placement noise, and the untouched head ("truth") in millimetres in the
head's own frame (y up, face +z, subject's left +x) with the similarity that maps that
frame into the scan's. Sources:

- the ICT Face Model (../shared/bench/ict-facekit): identities and expressions blended
  as neutral + sum w (shape - neutral), skin vertices 0..11247, centimetres;
- the Lee Perry-Smith head (../shared/bench/lee-perry-smith), metres, whose 68 iBUG
  points are annotated by transfer from the ICT neutral head (annotate_lee_perry_smith);
- a synthetic subject that needs no benchmark data: the generic head deformed into
  another face (samples/make_sample.py's another_person), scanned as a front range
  image so the scan has its own tessellation.

Every scan is front-only (a plane behind the jaw line, a cut under the chin, no ears,
only what a scanner in front or below the sides sees),
has holes at both eyes, both nostrils and under the chin, 0.1 mm of noise along the
normals and a random similarity (any rotation, scale 0.8-1.25, translation up to 300 mm).
No bpy here: NumPy and the native core only.
"""
import dataclasses
import json
import os
import sys

import numpy as np

ICT_SKIN_VERTICES = 11248
ICT_SHAPES = ("identity000", "identity001", "identity002", "jawOpen", "mouthSmile_L", "mouthSmile_R",
              "eyeBlink_L", "eyeBlink_R", "browInnerUp_L", "browInnerUp_R")
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@dataclasses.dataclass
class Similarity:
    """x -> scale * R x + t, on rows of #P by 3 arrays."""
    scale: float = 1.0
    rotation: np.ndarray = dataclasses.field(default_factory=lambda: np.eye(3))
    translation: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))

    def apply(self, P):
        return self.scale * np.asarray(P, dtype=float) @ self.rotation.T + self.translation

    def inverse_apply(self, P):
        return ((np.asarray(P, dtype=float) - self.translation) @ self.rotation) / self.scale


@dataclasses.dataclass
class Case:
    """One validation case (see the module doc). Distances are measured in the head frame."""
    name: str
    description: str
    scan_V: np.ndarray             # #S by 3, scan frame
    scan_F: np.ndarray             # #F by 3/4 (-1 pads), empty (0 by 3) for a point cloud
    scan_N: np.ndarray             # #S by 3 normals or 0 by 3
    truth_V: np.ndarray            # #T by 3, head frame, mm
    truth_F: np.ndarray            # truth faces
    region: np.ndarray             # truth vertex ids the scan covers (before the holes)
    landmarks: np.ndarray          # 68 by 3 iBUG-68 points in the scan frame, with placement noise
    truth_landmarks: np.ndarray    # 68 by 3 iBUG-68 points of the truth, head frame, mm
    to_scan: Similarity            # head frame (mm) -> scan frame
    holes: int = 0
    drift_group: str = ""          # cases of one subject whose truths share a topology
    drift_reference: bool = False  # the group's neutral case

    @property
    def is_point_cloud(self):
        return self.scan_F.shape[0] == 0


def random_similarity(rng):
    """Any rotation (uniform quaternion), scale 0.8-1.25 (log-uniform), translation +-300."""
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    return Similarity(float(0.8 * (1.25 / 0.8) ** rng.uniform()), R, rng.uniform(-300, 300, size=3))


def face_corners(F):
    """Corner count of every face of a #F by 3/4 array (-1 pads triangles)."""
    return (np.asarray(F) >= 0).sum(axis=1)


def face_edges(F):
    """Undirected edges (#E by 2, sorted pairs, with repeats) of a padded face array."""
    F = np.asarray(F)
    n = face_corners(F)
    edges = []
    for k in range(F.shape[1]):
        a = F[:, k]
        b = np.where(k + 1 < n, F[:, (k + 1) % F.shape[1]], F[:, 0])
        ok = k < n
        edges.append(np.column_stack([a[ok], b[ok]]))
    e = np.vstack(edges)
    return np.sort(e, axis=1)


def faces_inside(F, keep):
    """Faces whose every corner is kept (keep: #V bool)."""
    F = np.asarray(F)
    corner_kept = np.where(F >= 0, keep[np.maximum(F, 0)], True)
    return F[corner_kept.all(axis=1)]


def manifold_piece(F, n_vertices):
    """Drops faces at bow-tie vertices (more than two boundary edges) until none is left,
    then keeps the largest connected piece."""
    F = np.asarray(F)
    while len(F):
        e = face_edges(F)
        uniq, count = np.unique(e, axis=0, return_counts=True)
        boundary = uniq[count == 1]
        per_vertex = np.bincount(boundary.ravel(), minlength=n_vertices)
        bad = per_vertex > 2
        ok = ~np.where(F >= 0, bad[np.maximum(F, 0)], False).any(axis=1)
        if ok.all():
            break
        F = F[ok]
    return largest_piece(F, n_vertices)


def largest_piece(F, n_vertices):
    """The faces of the largest vertex-connected piece."""
    if len(F) == 0:
        return F
    label = np.arange(n_vertices)
    e = face_edges(F)
    while True:
        low = np.minimum(label[e[:, 0]], label[e[:, 1]])
        before = label.copy()
        np.minimum.at(label, e[:, 0], low)
        np.minimum.at(label, e[:, 1], low)
        label = label[label]
        if np.array_equal(label, before):
            break
    face_label = label[F[:, 0]]
    values, counts = np.unique(face_label, return_counts=True)
    return F[face_label == values[np.argmax(counts)]]


def compact(V, F):
    """Drops unused vertices: (V, F) with the faces renumbered, and old -> new ids (-1)."""
    used = np.unique(F[F >= 0])
    new_id = -np.ones(len(V), dtype=np.int64)
    new_id[used] = np.arange(len(used))
    F2 = np.where(F >= 0, new_id[np.maximum(F, 0)], -1).astype(np.int32)
    return V[used].copy(), F2, new_id


def named(points68, template):
    """68 by 3 iBUG points -> {template point name: position} (template.ibug68 names)."""
    return {template.ibug68[i]: points68[i] for i in range(68) if i in template.ibug68}


def standard_holes(lm):
    """Hole centres and radii (mm, head frame) from named landmarks: both eyes, both
    nostrils and under the chin. A scanner loses the eyes (glossy), the nostrils (no line
    of sight) and the underside of the chin (seen at a grazing angle)."""
    holes = []
    for side in ("left", "right"):
        eye = 0.5 * (lm["eye_outer_corner_" + side] + lm["eye_inner_corner_" + side])
        width = np.linalg.norm(lm["eye_outer_corner_" + side] - lm["eye_inner_corner_" + side])
        holes.append((eye, 0.3 * width))
        nostril = (0.5 * (lm["nose_wing_" + side] + lm["subnasale"]) + np.array([0.0, 0.0, -3.0]))
        holes.append((nostril, 3.5))
    chin_height = np.linalg.norm(lm["chin"] - lm["subnasale"])
    holes.append((lm["chin"] + np.array([0.0, -0.12, -0.45]) * chin_height, 0.25 * chin_height))
    return holes


def punch_holes(V, keep, holes):
    """Removes the vertices within each hole's radius of the kept vertex nearest its centre."""
    inside = keep.copy()
    kept = np.flatnonzero(keep)
    for centre, radius in holes:
        c = V[kept[np.argmin(np.linalg.norm(V[kept] - centre, axis=1))]]
        inside &= np.linalg.norm(V - c, axis=1) >= radius
    return inside


SCANNER_VIEWS = ((0.0, 0.0, 1.0), (0.45, -0.35, 0.82), (-0.45, -0.35, 0.82))


MAX_INCIDENCE_DEG = 80.0


def visible(core, V, F, views=SCANNER_VIEWS, offset=0.05, max_incidence_deg=MAX_INCIDENCE_DEG):
    """#V bool: vertices that a scanner looking from one of the view directions (unit,
    towards the scanner; front and two from below the sides) sees: the ray towards it
    leaves the surface unhit, and the surface faces it at less than max_incidence_deg from
    its normal (a sensor captures no surface seen edge-on). Drops what no scanner sees: the
    inside of the nostrils, of the mouth (the inner lips, seen only through the slit at a
    grazing angle) and of the eye sockets."""
    surface = core.ScanSurface(V, F)
    normals = np.asarray(core.vertex_normals(V, F))
    min_cos = np.cos(np.radians(max_incidence_deg))
    seen = np.zeros(len(V), dtype=bool)
    for view in views:
        u = np.asarray(view, dtype=float) / np.linalg.norm(view)
        d = np.tile(u, (len(V), 1))
        seen |= ~np.asarray(surface.cast_rays(V + offset * d, d).hit) & (normals @ u > min_cos)
    return seen


def front_scan(core, V, F, lm, extra_removed=None, behind_jaw=30.0, below_chin=20.0):
    """Front-only scan faces of a complete head (mm, head frame): vertices in front of a
    plane behind_jaw mm behind the iBUG 0/16 jaw points, above a cut below_chin mm under
    the chin, minus extra_removed (ears). Returns (faces before holes, faces with the
    standard holes, hole count)."""
    z_cut = 0.5 * (lm["jaw_contour_1_right"][2] + lm["jaw_contour_1_left"][2]) - behind_jaw
    y_cut = lm["chin"][1] - below_chin
    keep = (V[:, 2] > z_cut) & (V[:, 1] > y_cut)
    if extra_removed is not None:
        keep &= ~extra_removed
    keep &= visible(core, V, F)
    whole = manifold_piece(faces_inside(F, keep), len(V))
    on_scan = np.zeros(len(V), dtype=bool)
    on_scan[whole[whole >= 0]] = True
    holes = standard_holes(lm)
    holed = manifold_piece(faces_inside(whole, punch_holes(V, on_scan, holes)), len(V))
    return whole, holed, len(holes)


def normal_noise(core, V, F, sigma, rng):
    """V moved by N(0, sigma) along the vertex normals."""
    N = np.asarray(core.vertex_normals(V, F))
    return V + sigma * rng.normal(size=(len(V), 1)) * N


def point_cloud(core, V, F, count, seed):
    """count points uniform by area on the mesh, with the normals of their faces (what a
    scanner's point output carries)."""
    mesh = core.Mesh(V, F)
    P = np.asarray(core.sample_surface(mesh, count, seed))
    surface = core.ScanSurface(V, F)
    cp = surface.closest_points(P)
    T = np.asarray(surface.triangles)[cp.triangles]
    a, b, c = V[T[:, 0]], V[T[:, 1]], V[T[:, 2]]
    N = np.cross(b - a, c - a)
    return P, N / np.linalg.norm(N, axis=1, keepdims=True)


def finish_case(core, name, description, V, F, whole, holed, n_holes, truth68, seed,
                cloud_points=0, landmark_noise=0.5, drift_group="", drift_reference=False):
    """Noise, optional point cloud, the random similarity and noisy landmarks."""
    rng = np.random.default_rng(seed)
    scan_V, scan_F, _ = compact(V, holed)
    scan_V = normal_noise(core, scan_V, scan_F, 0.1, rng)
    scan_N = np.zeros((0, 3))
    if cloud_points:
        scan_V, scan_N = point_cloud(core, scan_V, scan_F, cloud_points, seed)
        scan_F = np.zeros((0, 3), dtype=np.int32)
    to_scan = random_similarity(rng)
    region = np.unique(whole[whole >= 0])
    noisy = truth68 + rng.normal(scale=landmark_noise, size=truth68.shape)
    return Case(name=name, description=description,
                scan_V=to_scan.apply(scan_V), scan_F=scan_F.astype(np.int32),
                scan_N=scan_N @ to_scan.rotation.T if len(scan_N) else scan_N,
                truth_V=V, truth_F=F, region=region, landmarks=to_scan.apply(noisy),
                truth_landmarks=truth68, to_scan=to_scan, holes=n_holes,
                drift_group=drift_group, drift_reference=drift_reference)


# --- ICT Face Model ------------------------------------------------------------------

class Ict:
    """The ICT Face Model's skin: neutral and shapes (mm), faces, iBUG-68 ids, ear mask."""

    def __init__(self, core, directory):
        neutral = core.load_mesh(os.path.join(directory, "generic_neutral_mesh.obj"))
        self.neutral = np.asarray(neutral.V)[:ICT_SKIN_VERTICES] * 10.0
        self.shapes = {}
        for name in ICT_SHAPES:
            V = np.asarray(core.load_mesh(os.path.join(directory, name + ".obj")).V)
            if V.shape[0] != neutral.V.shape[0]:
                raise ValueError("ICT %s: vertex count differs from the neutral mesh" % name)
            self.shapes[name] = V[:ICT_SKIN_VERTICES] * 10.0
        F = np.asarray(neutral.F)
        self.F = F[np.where(F >= 0, F < ICT_SKIN_VERTICES, True).all(axis=1)].astype(np.int32)
        with open(os.path.join(directory, "vertex_indices.json")) as fh:
            ids = json.load(fh)["idx_to_landmark_verts"]
        if len(ids) != 68:
            raise ValueError("ICT vertex_indices.json: idx_to_landmark_verts is not 68 ids")
        self.ibug = np.array(ids, dtype=np.int64)
        x, y, z = np.abs(self.neutral[:, 0]), self.neutral[:, 1], self.neutral[:, 2]
        # The ears: sheets standing out of the side of the head around the ear canal.
        self.ears = (x > 70) & (y > -50) & (y < 38) & (z > -45) & (z < 18)

    def blend(self, weights):
        V = self.neutral.copy()
        for name, w in weights.items():
            V += w * (self.shapes[name] - self.neutral)
        return V


ICT_CASES = (
    # name, weights, seed, point cloud, drift group/reference
    ("ict_id000_neutral", {"identity000": 1.0}, 11, 0, "id000", True),
    ("ict_id000_smile", {"identity000": 1.0, "mouthSmile_L": 0.8, "mouthSmile_R": 0.8}, 12, 0, "id000", False),
    ("ict_id000_jaw_open", {"identity000": 1.0, "jawOpen": 0.4, "browInnerUp_L": 0.5, "browInnerUp_R": 0.5},
     13, 0, "id000", False),
    ("ict_id001_smile", {"identity001": 0.8, "mouthSmile_L": 0.7, "mouthSmile_R": 0.7}, 14, 0, "", False),
    ("ict_id002_blink", {"identity002": 1.0, "eyeBlink_L": 1.0}, 15, 0, "", False),
    ("ict_mix_cloud", {"identity000": -0.5, "identity002": 0.6, "mouthSmile_L": 0.5}, 16, 100000, "", False),
)


def ict_cases(core, template, bench, names=None, landmark_noise=0.5):
    directory = os.path.join(bench, "ict-facekit")
    ict = Ict(core, directory)
    cases = []
    for name, weights, seed, cloud, group, reference in ICT_CASES:
        if names and name not in names:
            continue
        V = ict.blend(weights)
        truth68 = V[ict.ibug]
        whole, holed, n = front_scan(core, V, ict.F, named(truth68, template), ict.ears)
        what = "ICT " + " + ".join("%g %s" % (w, k) for k, w in weights.items())
        what += ", %dk-point cloud" % (cloud // 1000) if cloud else ", mesh"
        cases.append(finish_case(core, name, what, V, ict.F, whole, holed, n, truth68, seed,
                                 cloud, landmark_noise, group, reference))
    return cases


# --- Lee Perry-Smith -----------------------------------------------------------------

def annotate_lee_perry_smith(core, template, ict, V, F, trimesh):
    """68 iBUG points on the Lee Perry-Smith head (mm, #V by 3 V), transferred from the
    ICT neutral head: nose tips and head heights align the two heads (similarity), an
    ICP with scale refines it on the front of the face, trimesh's nricp_amberg bends the
    ICT front face onto the head, and each of ICT's 68 landmark vertices, carried along,
    is snapped to its closest point on the head. Deterministic; returns 68 by 3."""
    src = ict.neutral

    def nose_and_top(P, upper):
        tip = P[upper][np.argmax(P[upper][:, 2])]
        return tip, P[:, 1].max()

    src_tip, src_top = nose_and_top(src, src[:, 1] > src[:, 1].min() + 0.4 * np.ptp(src[:, 1]))
    dst_upper = V[:, 1] > V[:, 1].max() - 0.35 * np.ptp(V[:, 1])
    dst_tip, dst_top = nose_and_top(V, dst_upper)
    scale = (dst_top - dst_tip[1]) / (src_top - src_tip[1])
    start = np.eye(4)
    start[:3, :3] *= scale
    start[:3, 3] = dst_tip - scale * src_tip
    lm = named(src[ict.ibug], template)
    z_cut = 0.5 * (lm["jaw_contour_1_right"][2] + lm["jaw_contour_1_left"][2]) - 15.0
    keep = (src[:, 2] > z_cut) & (src[:, 1] > lm["chin"][1] - 10) & ~ict.ears
    front = largest_piece(faces_inside(ict.F, keep), len(src))
    fV, fF, new_id = compact(src, front)
    if (new_id[ict.ibug] < 0).any():
        raise RuntimeError("annotate_lee_perry_smith: an ICT landmark fell outside the front face")
    target = trimesh.Trimesh(V, np.asarray(core.triangulate(F)), process=False)
    matrix, _, _ = trimesh.registration.icp(fV, target, initial=start, threshold=1e-6, max_iterations=60,
                                            reflection=False, scale=True)
    moved = fV @ matrix[:3, :3].T + matrix[:3, 3]
    source = trimesh.Trimesh(moved, np.asarray(core.triangulate(fF)), process=False)
    bent = trimesh.registration.nricp_amberg(source, target, distance_threshold=10.0)
    carried = np.asarray(bent)[new_id[ict.ibug]]
    return np.asarray(core.ScanSurface(V, F).closest_points(carried).points)


def lee_perry_smith_case(core, template, bench, cache_dir, trimesh, landmark_noise=0.5):
    """The Lee Perry-Smith head (metres -> mm) as a case; its 68 points from
    annotate_lee_perry_smith, cached as lee_perry_smith_ibug68.json in cache_dir."""
    mesh = core.load_mesh(os.path.join(bench, "lee-perry-smith", "LeePerrySmith.obj"))
    V = np.asarray(mesh.V) * 1000.0
    F = np.asarray(mesh.F).astype(np.int32)
    cache = os.path.join(cache_dir, "lee_perry_smith_ibug68.json")
    if os.path.exists(cache):
        with open(cache) as fh:
            truth68 = np.array(json.load(fh)["points"], dtype=float)
    else:
        if trimesh is None:
            raise RuntimeError("annotating Lee Perry-Smith needs trimesh (see docs/validation.md)")
        truth68 = annotate_lee_perry_smith(core, template, Ict(core, os.path.join(bench, "ict-facekit")), V, F, trimesh)
        os.makedirs(cache_dir, exist_ok=True)
        with open(cache, "w") as fh:
            json.dump({"format": "head_recon.ibug68_annotation", "units": "mm",
                       "method": "transfer from the ICT neutral head (validation/ground_truth.py "
                                 "annotate_lee_perry_smith)", "points": truth68.tolist()}, fh, indent=1)
    lm = named(truth68, template)
    jaw_x = max(abs(lm["jaw_contour_1_right"][0]), abs(lm["jaw_contour_1_left"][0]))
    ears = (np.abs(V[:, 0]) > jaw_x + 4.0) & (V[:, 1] > lm["chin"][1]) & \
           (V[:, 1] < lm["brow_middle_left"][1])
    whole, holed, n = front_scan(core, V, F, lm, ears, behind_jaw=15.0)
    return finish_case(core, "lee_perry_smith", "Lee Perry-Smith head scan (eyes closed), mesh",
                       V, F, whole, holed, n, truth68, 21, 0, landmark_noise)


# --- synthetic subject (no benchmark data) --------------------------------------------

def range_scan(core, V, F, spacing=1.2, max_jump=4.0):
    """A front range image of a surface (mm): rays along -z on a regular grid, every grid
    square with four hits split into two triangles unless its depths jump by more than
    max_jump. Returns (points, triangles)."""
    lo, hi = V.min(axis=0), V.max(axis=0)
    xs = np.arange(lo[0], hi[0], spacing)
    ys = np.arange(lo[1], hi[1], spacing)
    gx, gy = np.meshgrid(xs, ys)
    origins = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, hi[2] + 10.0)])
    hits = core.ScanSurface(V, F).cast_rays(origins, np.tile([0.0, 0.0, -1.0], (gx.size, 1)))
    hit = np.asarray(hits.hit).reshape(gx.shape)
    z = np.asarray(hits.points)[:, 2].reshape(gx.shape)
    ids = -np.ones(gx.shape, dtype=np.int64)
    ids[hit] = np.arange(hit.sum())
    corner = lambda a, b, arr: arr[a:arr.shape[0] - 1 + a, b:arr.shape[1] - 1 + b]
    faces = []
    for tri in (((0, 0), (1, 1), (0, 1)), ((0, 0), (1, 0), (1, 1))):
        i = [corner(a, b, ids) for a, b in tri]
        d = [corner(a, b, z) for a, b in tri]
        ok = (i[0] >= 0) & (i[1] >= 0) & (i[2] >= 0)
        ok &= np.maximum(np.maximum(d[0], d[1]), d[2]) - np.minimum(np.minimum(d[0], d[1]), d[2]) < max_jump
        faces.append(np.column_stack([i[0][ok], i[1][ok], i[2][ok]]))
    return np.asarray(hits.points)[np.asarray(hits.hit)], np.vstack(faces).astype(np.int32)


def synthetic_case(core, template, seed=31, landmark_noise=0.5):
    """The generic head deformed into another face (samples/make_sample.py), in mm; its
    scan is a front range image (1.2 mm grid) with the standard holes, cut under the
    chin, so the scan's tessellation is its own. The truth keeps the generic's topology."""
    sys.path.insert(0, os.path.join(REPO, "samples"))
    try:
        import make_sample
    finally:
        sys.path.pop(0)
    generic = np.asarray(template.mesh.V)
    F = np.asarray(template.mesh.F).astype(np.int32)
    nose = generic[template.points[template.index_of("nose_tip")].vertex]
    V = make_sample.another_person(generic, nose) * 1000.0
    truth68 = np.array([V[template.points[template.index_of(template.ibug68[i])].vertex] for i in range(68)])
    lm = named(truth68, template)
    # Only what faces the scanner: the grid sees the front; the cut under the chin and the
    # plane behind the jaw bound it like the other cases.
    below = (V[:, 1] < lm["chin"][1] - 20.0) | \
            (V[:, 2] < 0.5 * (lm["jaw_contour_1_right"][2] + lm["jaw_contour_1_left"][2]) - 30.0)
    front_F = faces_inside(F, ~below)
    P, T = range_scan(core, V, np.asarray(core.triangulate(front_F)))
    T = largest_piece(T, len(P))
    keep = np.zeros(len(P), dtype=bool)
    keep[T.ravel()] = True
    holes = standard_holes(lm)
    holed = manifold_piece(faces_inside(T, punch_holes(P, keep, holes)), len(P))
    rng = np.random.default_rng(seed)
    scan_V, scan_F, _ = compact(P, holed)
    scan_V = normal_noise(core, scan_V, scan_F, 0.1, rng)
    to_scan = random_similarity(rng)
    # The truth the scan covers: truth vertices on the range image's surface (before holes).
    near = core.ScanSurface(P, T).closest_points(V).distances
    region = np.flatnonzero(np.asarray(near) < 0.5)
    noisy = truth68 + rng.normal(scale=landmark_noise, size=truth68.shape)
    return Case(name="synthetic_range_scan",
                description="generic deformed into another face, 1.2 mm front range scan (own tessellation)",
                scan_V=to_scan.apply(scan_V), scan_F=scan_F, scan_N=np.zeros((0, 3)),
                truth_V=V, truth_F=F, region=region, landmarks=to_scan.apply(noisy),
                truth_landmarks=truth68, to_scan=to_scan, holes=len(holes))


def write_landmarks(path, case):
    """The case's landmarks as an iBUG-68 JSON list (a format head-recon fit reads)."""
    from head_recon.core import feature_layout
    feature_layout.write_ibug68(path, case.landmarks)
