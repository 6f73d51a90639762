"""Ground-truth cases: complete heads scanned by the project's scan simulator.

A case holds a scan (mesh or point cloud) in an unknown frame and units, its iBUG-68
landmarks with placement noise, and the untouched head ("truth") in millimetres in the
head's own frame (y up, face +z, subject's left +x) with the similarity that maps that
frame into the scan's. Every scan is made by the native core's simulate_scan
(native/include/head_recon/scan_simulation.h, the one benchmarks/bench_fit.cpp uses): a
rig of sensors 500 mm away sees what it meets unoccluded at less than 80 degrees from the
normal, crop planes bound it (front only to ear to ear with the neck), the largest
manifold piece is re-tessellated to its own edge length, holed, given noise along the
normals and, for a cloud, sampled.

Sources:

- the ICT Face Model (../shared/bench/ict-facekit): people from its 13 identity modes and
  expressions from its 33 shapes, blended as neutral + sum w (shape - neutral) on the skin
  vertices 0..11247, centimetres to mm. ict_specs draws the set from a seed: 14 people,
  each in 2-4 expressions (one neutral), split by identity into a "tune" half (modes
  identity000-002, 010-012) and a "held" half (identity013-019);
- a synthetic subject that needs no benchmark data: the generic head deformed into
  another face (samples/make_sample.py's another_person);
- the Lee Perry-Smith head (../shared/bench/lee-perry-smith), metres, whose 68 iBUG
  points are annotated by transfer from the ICT neutral head (annotate_lee_perry_smith);
  only when named.

No bpy here: NumPy and the native core only.
"""
import dataclasses
import json
import os
import sys

import numpy as np

ICT_SKIN_VERTICES = 11248
TUNE_IDENTITIES = ("identity000", "identity001", "identity002", "identity010", "identity011", "identity012")
HELD_IDENTITIES = ("identity013", "identity014", "identity015", "identity016", "identity017", "identity018",
                   "identity019")
ICT_EXPRESSIONS = (
    "browInnerUp_L", "browInnerUp_R", "cheekSquint_L", "cheekSquint_R", "eyeBlink_L", "eyeBlink_R", "jawForward",
    "jawLeft", "jawOpen", "jawRight", "mouthClose", "mouthDimple_L", "mouthDimple_R", "mouthFrown_L", "mouthFrown_R",
    "mouthLeft", "mouthLowerDown_L", "mouthLowerDown_R", "mouthPress_L", "mouthPress_R", "mouthPucker",
    "mouthRight", "mouthRollLower", "mouthRollUpper", "mouthShrugLower", "mouthShrugUpper", "mouthSmile_L",
    "mouthSmile_R", "mouthUpperUp_L", "mouthUpperUp_R", "noseSneer_L", "noseSneer_R")
# Shapes an expression draws from; the eyes are drawn on their own (open, one or both shut).
EXPRESSION_POOL = tuple(n for n in ICT_EXPRESSIONS if not n.startswith("eyeBlink"))
EXCLUSIVE = ({"jawLeft", "jawRight"}, {"mouthLeft", "mouthRight"})  # one of each pair at most
SET_SEED = 2024
PEOPLE_PER_HALF = 7
EXPRESSION_COUNTS = (2, 2, 3, 3, 3, 4, 4)  # per person of a half (shuffled): 21 cases a half
SENSOR_DISTANCE_MM = 500.0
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
class ScanSpec:
    """How one case is scanned (mm, head frame). coverage: a key of COVERAGES; eyes: which
    eyes are open ("open", "shut", "left_shut", "right_shut": the subject's left or right);
    chin_hole: a hole under the chin; dropouts: (count, seed) of random drop-outs."""
    coverage: str = "front"
    edge_mm: float = 1.0
    noise_mm: float = 0.1
    cloud_points: int = 0
    landmark_noise_mm: float = 1.0  # RMS placement error drawn about the truth, then put on the scan (on_scan)
    eyes: str = "open"
    chin_hole: bool = True
    dropouts: int = 0


@dataclasses.dataclass
class Case:
    """One validation case (see the module doc). Distances are measured in the head frame."""
    name: str
    description: str
    scan_V: np.ndarray             # #S by 3, scan frame
    scan_F: np.ndarray             # #F by 3 triangles, empty (0 by 3) for a point cloud
    scan_N: np.ndarray             # #S by 3 normals (scan frame) or 0 by 3
    truth_V: np.ndarray            # #T by 3, head frame, mm
    truth_F: np.ndarray            # truth faces
    region: np.ndarray             # truth vertex ids the scan covers (before the holes)
    landmarks: np.ndarray          # 68 by 3 iBUG-68 points in the scan frame, with placement noise
    truth_landmarks: np.ndarray    # 68 by 3 iBUG-68 points of the truth, head frame, mm
    to_scan: Similarity            # head frame (mm) -> scan frame
    holes: int = 0
    drift_group: str = ""          # cases of one person whose truths share a topology
    drift_reference: bool = False  # the person's neutral case
    half: str = ""                 # "tune", "held" or "" (outside the split)
    spec: ScanSpec = dataclasses.field(default_factory=ScanSpec)
    simulation_seconds: float = 0.0
    remesh_seconds: float = 0.0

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


def named(points68, template):
    """68 by 3 iBUG points -> {template point name: position} (template.ibug68 names)."""
    return {template.ibug68[i]: points68[i] for i in range(68) if i in template.ibug68}


# --- the scanner ------------------------------------------------------------------------

# Coverage presets: (rig, mm behind the iBUG 0/16 jaw points, mm under the chin). "front":
# the face, the ears left out by the plane; "front_wide": the cheeks back to the ears as the
# five-view rig sees them; "ear_to_ear": the wide rig, the ears and the upper neck.
COVERAGES = {"front": ("front", 15.0, 15.0), "front_wide": ("front", 40.0, 30.0),
             "ear_to_ear": ("ear_to_ear", 75.0, 45.0)}


def standard_holes(lm, eyes="open", chin=True):
    """Hole centres and radii (mm, head frame) from named landmarks: each open eye's
    eyeball (glossy) between its lids, three balls along the slit (at 0.3, 0.5 and 0.7 of
    the way between the corners, radius 0.4 x the opening between the lid landmarks, so the
    lid margins stay skin); both nostrils (no line of sight) and, if chin, under the chin
    (seen at a grazing angle). A shut eye is skin and keeps no hole."""
    holes = []
    for side in ("left", "right"):
        if eyes == "shut" or eyes == side + "_shut":
            continue
        inner, outer = lm["eye_inner_corner_" + side], lm["eye_outer_corner_" + side]
        opening = 0.5 * sum(np.linalg.norm(lm["upper_lid_%s_%s" % (k, side)] - lm["lower_lid_%s_%s" % (k, side)])
                            for k in ("inner", "outer"))
        for f in (0.3, 0.5, 0.7):
            holes.append((inner + f * (outer - inner), 0.4 * opening))
    for side in ("left", "right"):
        nostril = (0.5 * (lm["nose_wing_" + side] + lm["subnasale"]) + np.array([0.0, 0.0, -3.0]))
        holes.append((nostril, 3.5))
    if chin:
        chin_height = np.linalg.norm(lm["chin"] - lm["subnasale"])
        holes.append((lm["chin"] + np.array([0.0, -0.12, -0.45]) * chin_height, 0.25 * chin_height))
    return holes


def dropout_holes(V, normals, lm, count, rng):
    """count drop-outs (a scanner's missing patches): 2-6 mm radius, centred on random truth
    vertices facing the front (normal z > 0.5) between the chin and the brows' height plus
    40 mm."""
    if count <= 0:
        return []
    top = 0.5 * (lm["brow_middle_left"][1] + lm["brow_middle_right"][1]) + 40.0
    ok = np.flatnonzero((normals[:, 2] > 0.5) & (V[:, 1] > lm["chin"][1]) & (V[:, 1] < top))
    picks = rng.choice(ok, size=count, replace=False)
    return [(V[i].copy(), float(rng.uniform(2.0, 6.0))) for i in picks]


def simulation_options(core, lm, spec, holes, seed):
    """ScanSimulationOptions (mm) of a spec: the coverage's rig 500 mm from between the
    nasion and the lower lip, its crop planes, the holes, the spec's tessellation (below
    1.5 mm: remeshed at twice the edge and refined by one Loop level), noise and cloud."""
    rig, behind, under = COVERAGES[spec.coverage]
    o = core.ScanSimulationOptions()
    o.sensor_directions = core.scan_rig(getattr(core.ScanRig, rig))
    o.rig_centre = 0.5 * (lm["nasion"] + lm["lower_lip_center"])
    o.sensor_distance = SENSOR_DISTANCE_MM
    jaw_z = 0.5 * (lm["jaw_contour_1_right"][2] + lm["jaw_contour_1_left"][2])
    o.crop_points = np.array([[0.0, 0.0, jaw_z - behind], [0.0, lm["chin"][1] - under, 0.0]])
    o.crop_normals = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
    o.hole_centres = np.array([c for c, _ in holes], dtype=float).reshape(-1, 3)
    o.hole_radii = np.array([r for _, r in holes], dtype=float)
    o.edge_length = spec.edge_mm
    o.refine_levels = 1 if 0 < spec.edge_mm < 1.5 else 0
    o.noise = spec.noise_mm
    o.cloud_points = spec.cloud_points
    o.seed = int(seed)
    return o


def on_scan(core, scan, points):
    """Each point (#P by 3) moved to where a click on the scan puts it: its closest point on
    the scan's surface, or its nearest point of a cloud. Landmarks placed by hand or detected
    in views and cast back lie on the scan; their error runs along it."""
    V = np.asarray(scan.V, dtype=float)
    if len(np.asarray(scan.F)) == 0:
        return np.array([V[np.argmin(((V - q) ** 2).sum(axis=1))] for q in points])
    return np.asarray(core.ScanSurface(V, np.asarray(scan.F)).closest_points(np.asarray(points, dtype=float)).points)


def scan_case(core, template, name, description, V, F, truth68, spec, seed, drift_group="", drift_reference=False,
              half=""):
    """One case: the head (V, F; mm, head frame) scanned per spec, a random similarity and
    the 68 landmarks with placement noise (RMS spec.landmark_noise_mm). Deterministic in
    seed."""
    rng = np.random.default_rng(seed)
    lm = named(truth68, template)
    normals = np.asarray(core.vertex_normals(V, F))
    holes = standard_holes(lm, spec.eyes, spec.chin_hole) + dropout_holes(V, normals, lm, spec.dropouts, rng)
    simulated = core.simulate_scan(V, F, simulation_options(core, lm, spec, holes, rng.integers(1 << 31)))
    scan = simulated.scan
    to_scan = random_similarity(rng)
    noisy = on_scan(core, scan, truth68 + rng.normal(scale=spec.landmark_noise_mm / np.sqrt(3.0), size=truth68.shape))
    scan_N = np.asarray(scan.N)
    return Case(name=name, description=description,
                scan_V=to_scan.apply(np.asarray(scan.V)), scan_F=np.asarray(scan.F, dtype=np.int32),
                scan_N=scan_N @ to_scan.rotation.T if len(scan_N) else np.zeros((0, 3)),
                truth_V=V, truth_F=F, region=np.asarray(simulated.covered), landmarks=to_scan.apply(noisy),
                truth_landmarks=truth68, to_scan=to_scan, holes=int(simulated.holes_punched),
                drift_group=drift_group, drift_reference=drift_reference, half=half, spec=spec,
                simulation_seconds=float(simulated.seconds), remesh_seconds=float(simulated.remesh_seconds))


def describe_spec(spec):
    what = "%s, %.2g mm edges, %.2g mm noise, landmarks %.2g mm RMS" % (
        spec.coverage.replace("_", "-"), spec.edge_mm, spec.noise_mm, spec.landmark_noise_mm)
    if spec.eyes != "open":
        what += ", " + spec.eyes.replace("_", " ")
    return what + (", %dk-point cloud" % (spec.cloud_points // 1000) if spec.cloud_points else ", mesh")


# --- ICT Face Model ------------------------------------------------------------------

class Ict:
    """The ICT Face Model's skin: neutral and every shape (mm), faces, iBUG-68 ids."""

    def __init__(self, core, directory):
        neutral = core.load_mesh(os.path.join(directory, "generic_neutral_mesh.obj"))
        self.neutral = np.asarray(neutral.V)[:ICT_SKIN_VERTICES] * 10.0
        self.shapes = {}
        for name in TUNE_IDENTITIES + HELD_IDENTITIES + ICT_EXPRESSIONS:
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

    def blend(self, weights):
        V = self.neutral.copy()
        for name, w in weights.items():
            V += w * (self.shapes[name] - self.neutral)
        return V


@dataclasses.dataclass
class IctSpec:
    """One ICT case of the set: who (identity weights), which expression, how scanned."""
    name: str
    half: str
    person: str
    identity: dict
    expression: dict  # shape -> weight, eyeBlink_L/R included
    scan: ScanSpec
    seed: int
    reference: bool


def _expression(rng):
    """2-5 shapes at once: in about a third of them jawOpen at 1.0 (and, in 40% of those,
    mouthClose, which ARKit pairs with it), the rest from EXPRESSION_POOL at weights 0.3-1,
    one of each EXCLUSIVE pair at most."""
    count = int(rng.integers(2, 6))
    weights = {}
    if rng.uniform() < 0.35:
        weights["jawOpen"] = 1.0
        if rng.uniform() < 0.4:
            weights["mouthClose"] = round(float(rng.uniform(0.2, 1.0)), 2)
    for name in rng.permutation(EXPRESSION_POOL):
        name = str(name)
        if len(weights) >= count:
            break
        if name in weights or name == "mouthClose" or any(name in pair and pair & set(weights) for pair in EXCLUSIVE):
            continue
        weights[name] = round(float(rng.uniform(0.3, 1.0)), 2)
    return weights


def _scan_spec(rng, reference):
    coverage = str(rng.choice(list(COVERAGES), p=[0.35, 0.3, 0.35]))
    cloud = int(rng.choice([60000, 100000, 100000, 150000])) if rng.uniform() < 0.3 else 0
    # Meshes 0.5-3 mm (log-uniform); a cloud samples a 1.5-3 mm surface (its points, not its edges, matter).
    edge = float(np.exp(rng.uniform(np.log(1.5 if cloud else 0.5), np.log(3.0))))
    eyes = "open" if reference else str(rng.choice(["open", "shut", "left_shut", "right_shut"],
                                                   p=[0.55, 0.25, 0.1, 0.1]))
    return ScanSpec(coverage=coverage, edge_mm=round(edge, 2), noise_mm=round(float(rng.uniform(0.1, 0.3)), 2),
                    cloud_points=cloud, landmark_noise_mm=round(float(rng.uniform(1.0, 2.0)), 2), eyes=eyes,
                    chin_hole=bool(rng.uniform() < 0.5), dropouts=int(rng.integers(0, 4)))


def ict_specs(seed=SET_SEED):
    """The ICT set, drawn from seed: per half, PEOPLE_PER_HALF people, each 2-4 identity
    modes of the half's pool at weights -2..2, in EXPRESSION_COUNTS expressions (shuffled),
    the first neutral (the drift reference, eyes open); every case's scan drawn by
    _scan_spec. The same list for the same seed."""
    specs = []
    for h, (half, pool) in enumerate((("tune", TUNE_IDENTITIES), ("held", HELD_IDENTITIES))):
        people = np.random.default_rng([seed, h])
        for p, n_expressions in enumerate(people.permutation(EXPRESSION_COUNTS)):
            rng = np.random.default_rng([seed, h, p])
            modes = rng.choice(pool, size=int(rng.integers(2, 5)), replace=False)
            identity = {str(m): round(float(rng.uniform(-2.0, 2.0)), 2) for m in modes}
            person = "%s%02d" % (half, p)
            for e in range(int(n_expressions)):
                reference = e == 0
                expression = {} if reference else _expression(rng)
                scan = _scan_spec(rng, reference)
                if scan.eyes in ("shut", "left_shut"):
                    expression["eyeBlink_L"] = 1.0
                if scan.eyes in ("shut", "right_shut"):
                    expression["eyeBlink_R"] = 1.0
                specs.append(IctSpec(name=person + ("_neutral" if reference else "_e%d" % e), half=half,
                                     person=person, identity=identity, expression=expression, scan=scan,
                                     seed=int(rng.integers(1 << 31)), reference=reference))
    return specs


def _weights_text(weights):
    return " ".join("%+g %s" % (w, k) for k, w in weights.items())


def ict_cases(core, template, bench, names=None, halves=("tune", "held"), seed=SET_SEED, landmark_noise=None):
    """The ICT set (ict_specs) as cases, one at a time (a generator: the scans are large),
    restricted to the halves and, when given, the names. landmark_noise (mm RMS) replaces
    every case's drawn placement noise."""
    specs = [s for s in ict_specs(seed) if s.half in halves and (not names or s.name in names)]
    if not specs:
        return
    ict = Ict(core, os.path.join(bench, "ict-facekit"))
    for s in specs:
        scan = s.scan if landmark_noise is None else dataclasses.replace(s.scan, landmark_noise_mm=landmark_noise)
        V = ict.blend({**s.identity, **s.expression})
        what = "ICT %s; %s; %s" % (_weights_text(s.identity), _weights_text(s.expression) or "neutral",
                                   describe_spec(scan))
        yield scan_case(core, template, s.name, what, V, ict.F, V[ict.ibug], scan, s.seed, s.person, s.reference,
                        s.half)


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
    # ICT's front face at its own tessellation: the faces in front of a plane 15 mm behind
    # the jaw points (the ears stay behind it) and above a cut 10 mm under the chin.
    lm = named(src[ict.ibug], template)
    jaw_z = 0.5 * (lm["jaw_contour_1_right"][2] + lm["jaw_contour_1_left"][2])
    keep = (src[:, 2] > jaw_z - 15.0) & (src[:, 1] > lm["chin"][1] - 10.0)
    front = ict.F[np.where(ict.F >= 0, keep[np.maximum(ict.F, 0)], True).all(axis=1)]
    used = np.unique(front[front >= 0])
    new_id = -np.ones(len(src), dtype=np.int64)
    new_id[used] = np.arange(len(used))
    if (new_id[ict.ibug] < 0).any():
        raise RuntimeError("annotate_lee_perry_smith: an ICT landmark fell outside the front face")
    fV, fF = src[used], np.where(front >= 0, new_id[np.maximum(front, 0)], -1).astype(np.int32)
    target = trimesh.Trimesh(V, np.asarray(core.triangulate(F)), process=False)
    matrix, _, _ = trimesh.registration.icp(fV, target, initial=start, threshold=1e-6, max_iterations=60,
                                            reflection=False, scale=True)
    moved = fV @ matrix[:3, :3].T + matrix[:3, 3]
    source = trimesh.Trimesh(moved, np.asarray(core.triangulate(fF)), process=False)
    bent = trimesh.registration.nricp_amberg(source, target, distance_threshold=10.0)
    carried = np.asarray(bent)[new_id[ict.ibug]]
    return np.asarray(core.ScanSurface(V, F).closest_points(carried).points)


LEE_PERRY_SMITH_SPEC = ScanSpec(coverage="front", edge_mm=1.0, noise_mm=0.1, landmark_noise_mm=1.0)


def lee_perry_smith_case(core, template, bench, cache_dir, trimesh, landmark_noise=None):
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
    spec = LEE_PERRY_SMITH_SPEC if landmark_noise is None else dataclasses.replace(
        LEE_PERRY_SMITH_SPEC, landmark_noise_mm=landmark_noise)
    return scan_case(core, template, "lee_perry_smith", "Lee Perry-Smith head scan (eyes closed); " +
                     describe_spec(spec), V, F, truth68, spec, 21)


# --- synthetic subject (no benchmark data) --------------------------------------------

# The CI subject: front coverage at its own 1.2 mm tessellation, 0.1 mm noise, every
# standard hole, 0.5 mm per axis of landmark placement noise (0.87 mm RMS); the cloud
# variant sees it ear to ear as 100k points.
SYNTHETIC_CASES = {
    "synthetic_subject": ScanSpec(coverage="front", edge_mm=1.2, noise_mm=0.1, landmark_noise_mm=0.5 * np.sqrt(3.0)),
    "synthetic_cloud": ScanSpec(coverage="ear_to_ear", edge_mm=2.0, noise_mm=0.1, cloud_points=100000,
                                landmark_noise_mm=0.5 * np.sqrt(3.0)),
}


def synthetic_head(template):
    """The generic head deformed into another face (samples/make_sample.py), in mm, with its
    68 iBUG points (the template's point vertices). Returns (V, F, truth68)."""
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
    return V, F, truth68


def synthetic_case(core, template, name="synthetic_subject", seed=31, landmark_noise=None):
    """A synthetic case (SYNTHETIC_CASES) of the generic deformed into another face, scanned
    by the simulator at its own tessellation. The truth keeps the generic's topology."""
    spec = SYNTHETIC_CASES[name]
    if landmark_noise is not None:
        spec = dataclasses.replace(spec, landmark_noise_mm=landmark_noise)
    V, F, truth68 = synthetic_head(template)
    return scan_case(core, template, name, "generic deformed into another face; " + describe_spec(spec), V, F,
                     truth68, spec, seed)


def write_landmarks(path, case):
    """The case's landmarks as an iBUG-68 JSON list (a format head-recon fit reads)."""
    from head_recon.core import feature_layout
    feature_layout.write_ibug68(path, case.landmarks)
