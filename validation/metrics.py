"""Measures of one fitted head against its scan and its truth (no bpy).

Distances are exact closest points on triangulated surfaces (the native core's Embree
ScanSurface). Two ranges: "over everything the scan covers" (every scan point; the truth
vertices the scanner saw) and "over the face", which keeps a distance when the closest
point on the result lies on a facial face: every corner of it in the template's facial
groups (face, lips, eyelids), carried through the subdivision as a label, as
benchmarks/bench_fit.cpp does. Landmarks: each given landmark's result vertex against
where the landmark is on the scan, and the face outline (iBUG 0-16) against the truth's
jaw line. All figures are in the unit of the points given (the validation works in mm).
"""
import numpy as np

FACIAL_GROUPS = ("face", "upper_lip", "lower_lip", "eyelids")
# The regions scan -> result is broken down by: template vertex groups, later ones taking a
# vertex from earlier ones (the lips and eyelids lie inside "face"); "other" for the rest.
REGION_GROUPS = ("face", "scalp", "neck", "ears", "upper_lip", "lower_lip", "eyelids", "mouth_bag", "eye_socket")


def stats(d):
    """{"mean", "p95", "max", "count"} of a distance array (zeros when empty)."""
    d = np.asarray(d, dtype=float)
    if d.size == 0:
        return {"mean": 0.0, "p95": 0.0, "max": 0.0, "count": 0}
    return {"mean": float(d.mean()), "p95": float(np.percentile(d, 95)), "max": float(d.max()),
            "count": int(d.size)}


def facial_mask(template):
    """#V int array of the template: 1 for vertices of the facial groups."""
    mask = np.zeros(template.mesh.V.shape[0], dtype=np.int32)
    for group in FACIAL_GROUPS:
        mask[list(template.vertex_groups.get(group, []))] = 1
    return mask


def reference(core, template, levels):
    """The subdivided template (SubdivisionResult) with the facial mask as its labels."""
    return core.subdivide(template.mesh, core.SubdivideOptions(levels=levels), labels=facial_mask(template))


def face_regions(template, F):
    """#F region names of the faces F of the template subdivided (each face of a level lies in
    one face of the level before, in order: Catmull-Clark or Loop, 4 children each): the
    region (REGION_GROUPS) of its template face's first corner. None when F is not the
    template's subdivision (the face count is not #F_template times a power of 4)."""
    base_F = np.asarray(template.mesh.F)
    n, count = len(np.asarray(F)), len(base_F)
    per = n // count if count else 0
    if per < 1 or n != per * count or per & (per - 1):
        return None
    vertex_region = np.full(len(np.asarray(template.mesh.V)), "other", dtype=object)
    for group in REGION_GROUPS:
        vertex_region[list(template.vertex_groups.get(group, []))] = group
    return vertex_region[base_F[np.arange(n) // per, 0]]


def region_breakdown(distances, regions):
    """{region: stats plus "share", that region's part of the sum of the distances} for each
    region present, given each distance's region name."""
    d = np.asarray(distances, dtype=float)
    total = float(d.sum()) or 1.0
    out = {}
    for name in sorted(set(regions)):
        mask = regions == name
        out[name] = dict(stats(d[mask]), share=float(d[mask].sum()) / total)
    return out


def facial_faces(F, labels):
    """#F bool: faces whose every corner is labelled facial."""
    F = np.asarray(F)
    labels = np.asarray(labels)
    return np.where(F >= 0, labels[np.maximum(F, 0)] == 1, True).all(axis=1)


def distances_over_face(core, points, V, F, labels):
    """Distances of points (#P by 3) to the mesh (V, F) whose closest point is on a facial
    face; returns (distances, #P bool mask of the points kept)."""
    return _over_face(core.ScanSurface(np.asarray(V, dtype=float), np.asarray(F)), facial_faces(F, labels), points)


def _over_face(surface, facial, points):
    """distances_over_face on a built ScanSurface and its #F bool facial faces."""
    cp = surface.closest_points(np.asarray(points, dtype=float))
    face = np.asarray(surface.face_of_triangle)[np.asarray(cp.triangles)]
    kept = facial[face]
    return np.asarray(cp.distances)[kept], kept


def vertex_distances(core, points, V, F):
    """Distances of points (#P by 3) to the surface (V, F)."""
    return _distances(core, points, core.ScanSurface(np.asarray(V, dtype=float), np.asarray(F)))


def _distances(core, points, surface):
    """vertex_distances on a built ScanSurface."""
    return np.asarray(core.point_distances(np.asarray(points, dtype=float), surface))


def landmark_errors(result_V, template, truth68, key_only=True):
    """{name: distance} between the result's vertex of each template feature point with an
    iBUG-68 equivalent (the key points only unless key_only is False) and the truth's
    iBUG point (68 by 3)."""
    out = {}
    for p in template.points:
        if p.ibug68 < 0 or (key_only and not p.key):
            continue
        out[p.name] = float(np.linalg.norm(np.asarray(result_V)[p.vertex] - truth68[p.ibug68]))
    return out


def surface_points(triangles, barycentric, V, T):
    """Points at (triangle, barycentric (u, v)) on the triangles T (#T by 3 vertex ids) of
    positions V: (1 - u - v) a + u b + v c."""
    tri = np.asarray(T)[np.asarray(triangles)]
    uv = np.asarray(barycentric)
    w = np.column_stack([1.0 - uv[:, 0] - uv[:, 1], uv[:, 0], uv[:, 1]])
    return (w[:, :, None] * np.asarray(V)[tri]).sum(axis=1)


def truth_surface(core, truth, truth_F):
    """The ScanSurface of a truth (#T by 3) with faces truth_F."""
    return core.ScanSurface(np.asarray(truth, dtype=float), np.asarray(truth_F))


def correspondence_drift(core, reference_result, reference_truth, truth_F, result, truth, vertices,
                         reference_surface=None, surface=None):
    """Drift (distances, #vertices) of one expression against the subject's neutral case:
    each listed result vertex's closest point on the neutral truth, as (triangle,
    barycentric), is carried to the expression's truth (same topology) and compared with
    the closest point on the expression's truth of where the expression's result puts
    that vertex. Both points lie on the truth, so the drift is the slide along the skin;
    the distance off the skin is the truth->result error. Identical results on identical
    truths, or results that move with their truths, give 0. reference_surface and surface:
    the truth_surface of reference_truth and of truth when already built (one pair serves
    every method of a case)."""
    if reference_surface is None:
        reference_surface = truth_surface(core, reference_truth, truth_F)
    cp = reference_surface.closest_points(np.asarray(reference_result, dtype=float)[vertices])
    carried = surface_points(cp.triangles, cp.barycentric, truth, reference_surface.triangles)
    if surface is None:
        surface = truth_surface(core, truth, truth_F)
    landed = np.asarray(surface.closest_points(np.asarray(result, dtype=float)[vertices]).points)
    return np.linalg.norm(landed - carried, axis=1)


def to_reference_frame(core, V, reference_V):
    """V brought onto the template's frame by the similarity fitted on all vertices
    (the result has the template's topology)."""
    return np.asarray(core.register_similarity(np.asarray(V, dtype=float), np.asarray(reference_V)).transform.apply(V))


def topology_identical(result, ref_mesh):
    """Same vertex count, faces, UVs and UV faces as the subdivided template."""
    return bool(np.asarray(result.V).shape == np.asarray(ref_mesh.V).shape
                and all(np.array_equal(getattr(result, k), getattr(ref_mesh, k)) for k in ("F", "UV", "FUV")))


# A truth landmark farther than this from the scan surface lies in a hole or beyond the
# crop: its result vertex is measured against the truth landmark itself.
ON_SCAN_MM = 1.0
# A given landmark (placement noise up to a few mm, off the skin as much as along it)
# farther than this from the scan surface is off the scan: its vertex cannot be put on it.
GIVEN_ON_SCAN_MM = 5.0
OUTLINE = tuple(range(17))  # iBUG 0-16: the face outline, right ear to left ear over the chin


def landmark_targets(core, case, scan_V):
    """(68 by 3 targets, 68 bool on_scan): where each truth landmark is on the scan, the
    closest point of the scan surface, when within ON_SCAN_MM of it; otherwise (in a hole,
    beyond the crop) the truth landmark. A point cloud's surface is the truth's up to its
    noise: its targets are the truth landmarks, on the scan where a cloud point lies within
    ON_SCAN_MM. scan_V: the scan in the head frame."""
    return _on_scan(core, case, scan_V, np.asarray(case.truth_landmarks, dtype=float))


def given_targets(core, case, scan_V):
    """(68 by 3 targets, 68 bool on_scan) of the landmarks as given (with their placement
    noise): each one's closest point on the scan surface (on the truth for a point cloud,
    whose surface it is up to the noise), when within GIVEN_ON_SCAN_MM of it; otherwise the
    given point. The fit is asked to put each landmark's vertex there."""
    given = case.to_scan.inverse_apply(np.asarray(case.landmarks, dtype=float))
    surface = (core.ScanSurface(np.asarray(case.truth_V, dtype=float), np.asarray(case.truth_F))
               if case.is_point_cloud else core.ScanSurface(scan_V, np.asarray(case.scan_F)))
    cp = surface.closest_points(given)
    on_scan = np.asarray(cp.distances) <= GIVEN_ON_SCAN_MM
    if case.is_point_cloud:
        near = np.array([np.linalg.norm(scan_V - q, axis=1).min() for q in np.asarray(cp.points)])
        on_scan &= near <= ON_SCAN_MM
    return np.where(on_scan[:, None], np.asarray(cp.points), given), on_scan


def _on_scan(core, case, scan_V, points):
    """landmark_targets for the 68 points (head frame)."""
    if case.is_point_cloud:
        near = np.array([np.linalg.norm(scan_V - q, axis=1).min() for q in points])
        return points.copy(), near <= ON_SCAN_MM
    cp = core.ScanSurface(scan_V, np.asarray(case.scan_F)).closest_points(points)
    on_scan = np.asarray(cp.distances) <= ON_SCAN_MM
    return np.where(on_scan[:, None], np.asarray(cp.points), points), on_scan


def jaw_line(truth_surface, truth68, step=0.5):
    """The truth's jaw line: the polyline through its iBUG 0-16 points, resampled every step
    mm and each sample moved to its closest point on the truth surface (so the line lies on
    the skin, not on the chords). #P by 3."""
    P = np.asarray(truth68, dtype=float)[list(OUTLINE)]
    samples = [P[:1]]
    for a, b in zip(P[:-1], P[1:]):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        t = np.arange(1, n + 1)[:, None] / n
        samples.append(a + t * (b - a))
    return np.asarray(truth_surface.closest_points(np.vstack(samples)).points)


def polyline_distances(points, line):
    """Distance of each point (#P by 3) to the polyline through line's rows."""
    points = np.asarray(points, dtype=float)
    a, b = line[:-1], line[1:]
    ab = b - a
    length2 = np.maximum((ab * ab).sum(axis=1), 1e-300)
    out = np.empty(len(points))
    for i, q in enumerate(points):
        t = np.clip(((q - a) * ab).sum(axis=1) / length2, 0.0, 1.0)
        out[i] = np.linalg.norm(a + t[:, None] * ab - q, axis=1).min()
    return out


def _summary(errors):
    if not errors:
        return {"mean": 0.0, "max": 0.0, "worst": "", "count": 0}
    worst = max(errors, key=errors.get)
    return {"mean": float(np.mean(list(errors.values()))), "max": float(errors[worst]), "worst": worst,
            "count": len(errors)}


def landmark_figures(result_V, template, targets, on_scan, jaw):
    """(landmarks, outline): the given landmarks (the template's points with an iBUG-68
    number) off the outline, each result vertex against its target (landmark_targets), with
    "off_scan" the number whose target is the truth point; and the outline points (iBUG
    0-16), each result vertex's distance to the truth's jaw line (jaw_line). Each a dict of
    mean, max, worst (the point's name), count."""
    V = np.asarray(result_V)
    inner, outline, off = {}, {}, 0
    for p in template.points:
        if p.ibug68 < 0:
            continue
        if p.ibug68 in OUTLINE:
            outline[p.name] = float(polyline_distances(V[p.vertex][None, :], jaw)[0])
        else:
            inner[p.name] = float(np.linalg.norm(V[p.vertex] - targets[p.ibug68]))
            off += int(not on_scan[p.ibug68])
    return dict(_summary(inner), off_scan=off), _summary(outline)


class CaseContext:
    """What measure needs of a case alone, computed once per case for all its methods: the
    scan in the head frame, the truth's ScanSurface, the landmark targets and the jaw line;
    scan_to_truth, the stats of every scan point's distance to the truth (its noise: a
    result on the truth is that far from the scan); and given_outline (given_outline)."""

    def __init__(self, core, case, template):
        self.scan_V = case.to_scan.inverse_apply(case.scan_V)
        self.truth_surface = truth_surface(core, case.truth_V, case.truth_F)
        self.targets, self.on_scan = landmark_targets(core, case, self.scan_V)
        self.given, self.given_on_scan = given_targets(core, case, self.scan_V)
        self.jaw = jaw_line(self.truth_surface, case.truth_landmarks)
        self.scan_to_truth = stats(_distances(core, self.scan_V, self.truth_surface))
        self.given_outline = given_outline(self.given, self.jaw)


def given_outline(given, jaw):
    """The given outline points themselves (iBUG 0-16, each at its place on the scan)
    against the truth's jaw line: mean and max. Placement noise puts them off the line, and
    a result whose outline is pinned to them is as far off: the floor of the outline
    figure for a fit that honours the given points."""
    d = polyline_distances(np.asarray(given, dtype=float)[list(OUTLINE)], jaw)
    return {"mean": float(d.mean()), "max": float(d.max())}


def measure(core, case, result, ref, template, context=None):
    """Everything per case for one result (a core.Mesh in the scan frame), mm:
    scan_to_result over every scan point, scan_to_result_face over the face and
    scan_to_result_regions per region of the closest point (region_breakdown);
    truth_to_result over the truth vertices the scanner saw (case.region),
    truth_to_result_face over the face and truth_to_result_regions likewise;
    result_to_truth at the facial vertices; landmarks and outline (landmark_figures);
    self-intersections, flips against the subdivided template and topology. context: the case's CaseContext (built here when not given)."""
    if context is None:
        context = CaseContext(core, case, template)
    V = case.to_scan.inverse_apply(np.asarray(result.V))
    F = np.asarray(result.F)
    labels = np.asarray(ref.labels)
    surface, facial_F = core.ScanSurface(V, F), facial_faces(F, labels)
    scan_cp = surface.closest_points(context.scan_V)
    truth_cp = surface.closest_points(case.truth_V[case.region])
    face_of = np.asarray(surface.face_of_triangle)
    scan_d, truth_d = np.asarray(scan_cp.distances), np.asarray(truth_cp.distances)
    scan_faces = face_of[np.asarray(scan_cp.triangles)]
    scan_face = facial_F[scan_faces]
    regions = face_regions(template, F)
    truth_faces = face_of[np.asarray(truth_cp.triangles)]
    truth_face = facial_F[truth_faces]
    to_truth = _distances(core, V, context.truth_surface)
    landmarks, outline = landmark_figures(V, template, context.given, context.given_on_scan, context.jaw)
    landmarks_truth, _ = landmark_figures(V, template, context.targets, context.on_scan, context.jaw)
    in_ref = to_reference_frame(core, V, ref.mesh.V)
    return {
        "scan_to_result": stats(scan_d),
        "scan_to_result_face": stats(scan_d[scan_face]),
        "scan_to_result_regions": {} if regions is None else region_breakdown(scan_d, regions[scan_faces]),
        "truth_to_result": stats(truth_d),
        "truth_to_result_face": stats(truth_d[truth_face]),
        "truth_to_result_regions": {} if regions is None else region_breakdown(truth_d, regions[truth_faces]),
        "result_to_truth": stats(to_truth[labels == 1]),
        "landmarks": landmarks,
        "landmarks_truth": landmarks_truth,
        "outline": outline,
        "self_intersections": int(len(core.self_intersections(V, F))),
        "flips": int(len(core.flipped_faces(in_ref, np.asarray(ref.mesh.V), F))),
        "topology_identical": topology_identical(result, ref.mesh),
        "vertex_truth_distance": to_truth,
    }
