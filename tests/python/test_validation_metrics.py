"""Known answers of validation/metrics.py (NumPy and the native core; no bpy).

    blender -b --factory-startup --python-exit-code 1 -P tests/blender/run_tests.py -- -k validation
"""
import os

import numpy as np
import pytest

from validation_support import ROOT, core, template  # noqa: E402,F401  (core, template: fixtures)
from validation import ground_truth as gt  # noqa: E402
from validation import metrics  # noqa: E402


def grid(n=12, size=20.0):
    """A flat n by n vertex grid in z = 0 (mm), two triangles per square."""
    x, y = np.meshgrid(np.linspace(0, size, n), np.linspace(0, size, n))
    V = np.column_stack([x.ravel(), y.ravel(), np.zeros(n * n)])
    i = np.arange(n * n).reshape(n, n)
    a, b, c, d = i[:-1, :-1].ravel(), i[:-1, 1:].ravel(), i[1:, 1:].ravel(), i[1:, :-1].ravel()
    return V, np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])]).astype(np.int32)


def test_stats_of_0_to_100():
    s = metrics.stats(np.arange(101.0))
    assert s["mean"] == pytest.approx(50.0)
    assert s["p95"] == pytest.approx(95.0)
    assert s["max"] == 100.0 and s["count"] == 101
    assert metrics.stats([])["count"] == 0


def test_distance_of_a_mesh_to_itself_is_zero(core):
    V, F = grid()
    d = metrics.vertex_distances(core, V, V, F)
    assert np.abs(d).max() < 1e-9


def test_distance_to_a_1_mm_offset_copy_is_1_mm(core):
    V, F = grid()
    d = metrics.vertex_distances(core, V + [0.0, 0.0, 1.0], V, F)
    assert d == pytest.approx(np.ones(len(V)), abs=1e-9)


def test_over_the_face_keeps_only_points_nearest_facial_faces(core):
    V, F = grid()
    labels = (V[:, 0] < 10.0 - 1e-9).astype(np.int32)  # the left part is "facial"
    queries = np.array([[2.0, 5.0, 1.0], [18.0, 5.0, 1.0]])
    d, kept = metrics.distances_over_face(core, queries, V, F, labels)
    assert kept.tolist() == [True, False]
    assert d == pytest.approx([1.0])


def test_polyline_distance_is_to_the_nearest_segment_or_end():
    line = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [10.0, 10.0, 0.0]])
    d = metrics.polyline_distances([[5.0, 3.0, 0.0], [-4.0, 0.0, 0.0], [12.0, 5.0, 1.0], [10.0, 12.0, 0.0]], line)
    assert d == pytest.approx([3.0, 4.0, np.sqrt(5.0), 2.0])


def test_the_jaw_line_lies_on_the_truth_through_its_outline_points(core):
    sphere = core.ScanSurface(*_icosphere(core, 5, 50.0))
    # 17 outline points on a 50 mm sphere, 10 degrees apart: their chords dip 0.2 mm inside.
    a = np.radians(np.linspace(-80, 80, 17))
    points = np.zeros((68, 3))
    points[:17] = np.column_stack([50 * np.sin(a), np.zeros(17), 50 * np.cos(a)])
    points[:17] = np.asarray(sphere.closest_points(points[:17]).points)
    line = metrics.jaw_line(sphere, points)
    assert np.abs(np.linalg.norm(line, axis=1) - 50.0).max() < 0.02  # on the (faceted) sphere
    assert metrics.polyline_distances(points[:17], line).max() < 1e-9
    # A point on the skin half-way between two outline points is on the line; the chord's
    # midpoint 0.19 mm inside is that far off it.
    mid = 50 * np.array([np.sin(np.radians(5)), 0.0, np.cos(np.radians(5))])
    assert metrics.polyline_distances([mid], line)[0] < 0.02
    chord = 0.5 * (points[8] + points[9])
    assert metrics.polyline_distances([chord], line)[0] == pytest.approx(50 * (1 - np.cos(np.radians(5))), abs=0.05)


def _icosphere(core, levels, radius):
    t = (1 + 5 ** 0.5) / 2
    V = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
                  [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], dtype=float)
    F = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2],
                  [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5], [2, 4, 11],
                  [6, 2, 10], [8, 6, 7], [9, 8, 1]], dtype=np.int32)
    mesh = core.Mesh(V / np.linalg.norm(V, axis=1, keepdims=True), F)
    sub = core.loop_subdivide(mesh, core.SubdivideOptions(levels=levels)).mesh
    V = np.asarray(sub.V)
    return radius * V / np.linalg.norm(V, axis=1, keepdims=True), np.asarray(sub.F)


def _case(scan_V, scan_F, truth_V, truth_F, truth68, scan_N=None):
    return gt.Case(name="t", description="", scan_V=np.asarray(scan_V, dtype=float),
                   scan_F=np.asarray(scan_F, dtype=np.int32).reshape(-1, 3),
                   scan_N=np.zeros((0, 3)) if scan_N is None else scan_N, truth_V=np.asarray(truth_V, dtype=float),
                   truth_F=np.asarray(truth_F), region=np.arange(len(truth_V)), landmarks=truth68,
                   truth_landmarks=truth68, to_scan=gt.Similarity())


def test_landmark_targets_are_on_the_scan_unless_it_has_a_hole_there(core):
    V, F = grid(21, 20.0)  # 1 mm squares
    keep = np.linalg.norm(V[:, :2] - [10.0, 10.0], axis=1) > 3.0  # a 3 mm hole in the middle
    F_holed = F[keep[F].all(axis=1)]
    truth68 = np.tile([[5.0, 5.0, 0.3]], (68, 1))
    truth68[1] = [10.0, 10.0, 0.0]  # in the hole
    case = _case(V, F_holed, V, F, truth68)
    targets, on_scan = metrics.landmark_targets(core, case, V)
    assert on_scan[0] and targets[0] == pytest.approx([5.0, 5.0, 0.0])
    assert not on_scan[1] and targets[1] == pytest.approx(truth68[1])
    # A cloud's targets are the truth points; on the scan where a point lies near.
    cloud = _case(V[keep], np.zeros((0, 3)), V, F, truth68, scan_N=np.tile([0.0, 0.0, 1.0], (keep.sum(), 1)))
    targets, on_scan = metrics.landmark_targets(core, cloud, V[keep])
    assert np.array_equal(targets, truth68) and on_scan[0] and not on_scan[1]


def test_measure_over_everything_and_over_the_face(core, template):
    ref = metrics.reference(core, template, 1)
    labels = np.asarray(ref.labels)
    V = np.asarray(ref.mesh.V) * 1000.0
    F = np.asarray(ref.mesh.F)
    truth68 = np.zeros((68, 3))
    for p in template.points:
        if p.ibug68 >= 0:
            truth68[p.ibug68] = V[p.vertex]
    # The scan: the truth, its non-facial vertices 2 mm out along their normals.
    N = np.asarray(core.vertex_normals(V, F))
    scan_V = V + 2.0 * (labels != 1)[:, None] * N
    case = _case(scan_V, np.asarray(core.triangulate(F)), V, F, truth68)
    result = core.Mesh(V, F)
    result.UV, result.FUV = ref.mesh.UV, ref.mesh.FUV
    m = metrics.measure(core, case, result, ref, template)
    assert m["scan_to_result"]["count"] == len(V) and m["scan_to_result"]["max"] == pytest.approx(2.0, abs=0.05)
    assert m["scan_to_result_face"]["mean"] < 0.2 * m["scan_to_result"]["mean"]
    assert m["truth_to_result"]["max"] < 1e-9 and m["truth_to_result"]["count"] == len(V)
    assert m["landmarks"]["count"] == 51 and m["outline"]["count"] == 17
    assert m["outline"]["max"] < 1e-9
    assert m["landmarks"]["max"] < 1e-6  # the facial landmarks lie on the unmoved part of the scan
    assert m["topology_identical"] and m["flips"] == 0
    # A result 3 mm off along x: every inner landmark 3 mm off; the outline no more than that.
    shifted = core.Mesh(V + [3.0, 0.0, 0.0], F)
    m = metrics.measure(core, case, shifted, ref, template)
    assert m["landmarks"]["mean"] == pytest.approx(3.0, abs=1e-6)
    assert 0 < m["outline"]["max"] <= 3.0 + 1e-9
    assert m["truth_to_result"]["max"] <= 3.0 + 1e-9 and not m["topology_identical"]


def test_drift_of_identical_results_is_zero(core):
    V, F = grid()
    result = V + [0.3, 0.2, 0.5]  # near, not on, the truth
    d = metrics.correspondence_drift(core, result, V, F, result, V, np.arange(len(V)))
    assert np.abs(d).max() < 1e-9


def test_drift_follows_the_truth_and_sees_a_slide(core):
    V, F = grid()
    ids = np.arange(len(V))
    result = V + [0.0, 0.0, 0.5]
    # The expression moves the whole truth by 2 mm; a result that moves with it does not drift.
    moved = V + [2.0, 0.0, 0.0]
    d = metrics.correspondence_drift(core, result, V, F, result + [2.0, 0.0, 0.0], moved, ids)
    assert np.abs(d).max() < 1e-9
    # A result that slides 1 mm along the surface while the truth stays drifts by 1 mm.
    inside = np.flatnonzero(V[:, 1] < 18.0)  # still on the grid after the slide
    d = metrics.correspondence_drift(core, result, V, F, result + [0.0, 1.0, 0.0], V, inside)
    assert d == pytest.approx(np.ones(len(inside)), abs=1e-9)


def test_surface_points_round_trip(core):
    V, F = grid()
    rng = np.random.default_rng(3)
    P = np.column_stack([rng.uniform(1, 19, 50), rng.uniform(1, 19, 50), np.zeros(50)])
    surface = core.ScanSurface(V, F)
    cp = surface.closest_points(P)
    back = metrics.surface_points(cp.triangles, cp.barycentric, V, surface.triangles)
    assert np.abs(back - P).max() < 1e-9


def test_topology_identical_only_for_the_same_faces(core):
    template = core.load_template(os.path.join(ROOT, "blend_templates"))
    ref = metrics.reference(core, template, 1)
    assert metrics.topology_identical(ref.mesh, ref.mesh)
    other = core.Mesh(np.asarray(ref.mesh.V), np.asarray(ref.mesh.F)[:, [1, 2, 3, 0]])
    other.UV, other.FUV = ref.mesh.UV, ref.mesh.FUV
    assert not metrics.topology_identical(other, ref.mesh)
    assert int(np.asarray(ref.labels).sum()) > 0


def test_regions_follow_each_subdivided_face_to_its_template_face(core, template):
    base_F = np.asarray(template.mesh.F)
    one = core.subdivide(template.mesh, core.SubdivideOptions(levels=1))
    regions = metrics.face_regions(template, one.mesh.F)
    assert len(regions) == 4 * len(base_F)
    ears = set(template.vertex_groups["ears"])
    lips = set(template.vertex_groups["upper_lip"])
    f_ear = next(f for f in range(len(base_F)) if base_F[f, 0] in ears and base_F[f, 0] not in lips)
    assert set(regions[4 * f_ear:4 * f_ear + 4]) == {"ears"}
    later = set().union(*(template.vertex_groups[g] for g in ("lower_lip", "eyelids", "mouth_bag", "eye_socket")))
    f_lip = next(f for f in range(len(base_F)) if base_F[f, 0] in lips and base_F[f, 0] not in later)
    assert set(regions[4 * f_lip:4 * f_lip + 4]) == {"upper_lip"}  # a later group wins over "face"
    assert metrics.face_regions(template, base_F[:-1]) is None  # not the template's subdivision


def test_region_shares_add_up_to_the_whole_sum():
    d = np.array([1.0, 1.0, 2.0, 6.0])
    out = metrics.region_breakdown(d, np.array(["face", "face", "neck", "neck"], dtype=object))
    assert out["face"]["share"] == pytest.approx(0.2) and out["neck"]["share"] == pytest.approx(0.8)
    assert out["neck"]["mean"] == pytest.approx(4.0) and out["face"]["count"] == 2


def test_the_given_outline_on_the_jaw_line_is_0_and_off_it_its_distance():
    jaw = np.column_stack([np.linspace(0.0, 80.0, 161), np.zeros(161), np.zeros(161)])
    given = np.zeros((68, 3))
    given[:17, 0] = np.linspace(0.0, 80.0, 17)  # on the line
    given[17:] = [40.0, 30.0, 0.0]  # inner points: not part of the outline
    assert metrics.given_outline(given, jaw) == {"mean": pytest.approx(0.0), "max": pytest.approx(0.0)}
    given[5, 1] = 2.0  # one outline point 2 mm off the line, across it
    off = metrics.given_outline(given, jaw)
    assert off["max"] == pytest.approx(2.0) and off["mean"] == pytest.approx(2.0 / 17)


def test_the_floors_name_each_halfs_median_and_worst():
    from validation import report
    entries = [{"name": "a", "half": "tune", "scan_to_truth": {"mean": 0.1}, "given_outline": {"max": 1.0}},
               {"name": "b", "half": "tune", "scan_to_truth": {"mean": 0.3}, "given_outline": {"max": 3.0}},
               {"name": "c", "half": "held", "scan_to_truth": {"mean": 0.2}}]
    tune = report.floors_text(entries, "tune")
    assert "scan→truth mean: median 0.200, worst 0.300 (b)" in tune
    assert "jaw line: median 2.000, worst 3.000 (b)" in tune
    held = report.floors_text(entries, "held")
    assert "worst 0.200 (c)" in held and "jaw line" not in held
    assert report.floors_text(entries, "other") == ""
