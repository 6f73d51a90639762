"""Measures of one fitted head against its scan and its truth (no bpy).

Distances are exact closest points on triangulated surfaces (the native core's Embree
ScanSurface); "over the face" keeps a distance when the closest point on the result lies
on a facial face: every corner of it in the template's facial groups (face, lips,
eyelids), carried through the subdivision as a label, as benchmarks/bench_fit.cpp does.
All figures are in the unit of the points given (the validation works in mm).
"""
import numpy as np

FACIAL_GROUPS = ("face", "upper_lip", "lower_lip", "eyelids")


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


def landmark_floor(core, case, template, scan_V=None):
    """(distance in mm, name): the truth's key landmark farthest from the scan, among those
    whose closest scan point is on no triangle touching the outer border (one beyond the
    crop is no floor; a hole is filled before the fit, so one by a hole counts). A result
    lying on the scan is at least that far from it, so no method's landmark error can be
    smaller there. For a cloud, the distance to its nearest point, over every key landmark
    within 5 mm. scan_V: the scan in the head frame, when already at hand."""
    if scan_V is None:
        scan_V = case.to_scan.inverse_apply(case.scan_V)
    names, points = [], []
    for p in template.points:
        if p.key and p.ibug68 >= 0:
            names.append(p.name)
            points.append(case.truth_landmarks[p.ibug68])
    if not names:
        return 0.0, ""
    points = np.asarray(points, dtype=float)
    if case.is_point_cloud:
        d = np.array([np.linalg.norm(scan_V - q, axis=1).min() for q in points])
        d = np.where(d <= 5.0, d, 0.0)
    else:
        mesh = core.Mesh(scan_V, np.asarray(case.scan_F))
        surface = core.ScanSurface(mesh)
        near = surface.closest_points(points)
        loops = core.boundary_loops(mesh)
        crop = np.zeros(len(scan_V), dtype=bool)
        if loops:
            crop[np.asarray(max(loops, key=len))] = True  # the outer border; the rest are holes
        corners = np.asarray(surface.triangles)[np.asarray(near.triangles)]
        d = np.where(crop[corners].any(axis=1), 0.0, np.asarray(near.distances))
    worst = int(np.argmax(d))
    return float(d[worst]), names[worst] if d[worst] > 0 else ""


class CaseContext:
    """What measure needs of a case alone, computed once per case for all its methods: the
    scan in the head frame, the truth's ScanSurface and the landmark floor."""

    def __init__(self, core, case, template):
        self.scan_V = case.to_scan.inverse_apply(case.scan_V)
        self.truth_surface = truth_surface(core, case.truth_V, case.truth_F)
        self.floor = landmark_floor(core, case, template, self.scan_V)


def measure(core, case, result, ref, template, context=None):
    """Everything per case for one result (a core.Mesh in the scan frame): scan->result and
    truth->result over the face, result->truth at the facial vertices, landmark errors,
    self-intersections, flips against the subdivided template and topology. mm.
    context: the case's CaseContext (built here when not given)."""
    if context is None:
        context = CaseContext(core, case, template)
    V = case.to_scan.inverse_apply(np.asarray(result.V))
    F = np.asarray(result.F)
    labels = np.asarray(ref.labels)
    surface, facial_F = core.ScanSurface(V, F), facial_faces(F, labels)
    scan_d, _ = _over_face(surface, facial_F, context.scan_V)
    truth_d, _ = _over_face(surface, facial_F, case.truth_V[case.region])
    to_truth = _distances(core, V, context.truth_surface)
    result_d = to_truth[labels == 1]
    lm = landmark_errors(V, template, case.truth_landmarks)
    worst = max(lm, key=lm.get) if lm else ""
    floor, floor_name = context.floor
    in_ref = to_reference_frame(core, V, ref.mesh.V)
    return {
        "scan_to_result": stats(scan_d),
        "truth_to_result": stats(truth_d),
        "result_to_truth": stats(result_d),
        "landmarks": {"mean": float(np.mean(list(lm.values()))) if lm else 0.0,
                      "max": float(lm[worst]) if lm else 0.0, "worst": worst, "count": len(lm),
                      "truth_off_scan": floor, "truth_off_scan_name": floor_name},
        "self_intersections": int(len(core.self_intersections(V, F))),
        "flips": int(len(core.flipped_faces(in_ref, np.asarray(ref.mesh.V), F))),
        "topology_identical": topology_identical(result, ref.mesh),
        "vertex_truth_distance": to_truth,
    }
