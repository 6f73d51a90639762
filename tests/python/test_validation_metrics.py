"""Known answers of validation/metrics.py (NumPy and the native core; no bpy).

    blender -b --factory-startup --python-exit-code 1 -P tests/blender/run_tests.py -- -k validation
"""
import os

import numpy as np
import pytest

from validation_support import ROOT, core  # noqa: E402,F401  (core is a fixture)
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


def test_landmark_error_is_the_offset(core):
    template = core.load_template(os.path.join(ROOT, "blend_templates"))
    V = np.asarray(template.mesh.V) * 1000.0
    truth68 = np.zeros((68, 3))
    for p in template.points:
        if p.ibug68 >= 0:
            truth68[p.ibug68] = V[p.vertex]
    errors = metrics.landmark_errors(V, template, truth68)
    assert len(errors) > 10 and max(errors.values()) < 1e-9
    shifted = metrics.landmark_errors(V + [3.0, 4.0, 0.0], template, truth68)
    assert np.allclose(list(shifted.values()), 5.0)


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
