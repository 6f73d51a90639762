"""validation/ground_truth.py: similarity, mesh surgery and the synthetic subject (no bpy).

    blender -b --factory-startup --python-exit-code 1 -P tests/blender/run_tests.py -- -k validation
"""
import numpy as np
import pytest

from validation_support import core, template  # noqa: E402,F401  (fixtures)
from validation import ground_truth as gt  # noqa: E402
from validation import metrics  # noqa: E402


@pytest.fixture(scope="module")
def synthetic(core, template):
    return gt.synthetic_case(core, template)


def test_random_similarity_is_a_rotation_with_scale_in_range_and_inverts():
    rng = np.random.default_rng(5)
    for _ in range(20):
        s = gt.random_similarity(rng)
        assert np.allclose(s.rotation @ s.rotation.T, np.eye(3)) and np.linalg.det(s.rotation) == pytest.approx(1.0)
        assert 0.8 <= s.scale <= 1.25
        P = rng.normal(size=(10, 3))
        assert np.allclose(s.inverse_apply(s.apply(P)), P)
        d = np.linalg.norm(P[0] - P[1])
        assert np.linalg.norm(s.apply(P)[0] - s.apply(P)[1]) == pytest.approx(s.scale * d)


def test_largest_piece_keeps_the_bigger_of_two_pieces():
    F = np.array([[0, 1, 2], [3, 4, 5], [4, 6, 5], [6, 7, 5]], dtype=np.int32)
    assert sorted(map(tuple, gt.largest_piece(F, 8))) == [(3, 4, 5), (4, 6, 5), (6, 7, 5)]


def test_manifold_piece_removes_a_bow_tie():
    # Two fans sharing vertex 0 only: vertex 0 has four boundary edges.
    F = np.array([[0, 1, 2], [0, 3, 4], [0, 4, 5]], dtype=np.int32)
    out = gt.manifold_piece(F, 6)
    e = gt.face_edges(out)
    uniq, count = np.unique(e, axis=0, return_counts=True)
    assert (np.bincount(uniq[count == 1].ravel(), minlength=6) <= 2).all()


def test_punch_holes_removes_what_lies_within_the_radius():
    V = np.column_stack([np.arange(11.0), np.zeros(11), np.zeros(11)])
    keep = gt.punch_holes(V, np.ones(11, dtype=bool), [(np.array([5.2, 1.0, 0.0]), 2.5)])
    assert np.flatnonzero(~keep).tolist() == [3, 4, 5, 6, 7]


def test_point_cloud_lies_on_the_surface_with_unit_normals(core):
    x, y = np.meshgrid(np.linspace(0, 10, 6), np.linspace(0, 10, 6))
    V = np.column_stack([x.ravel(), y.ravel(), np.zeros(36)])
    i = np.arange(36).reshape(6, 6)
    F = np.vstack([np.column_stack([i[:-1, :-1].ravel(), i[:-1, 1:].ravel(), i[1:, 1:].ravel()]),
                   np.column_stack([i[:-1, :-1].ravel(), i[1:, 1:].ravel(), i[1:, :-1].ravel()])]).astype(np.int32)
    P, N = gt.point_cloud(core, V, F, 500, 1)
    assert P.shape == (500, 3) and np.abs(P[:, 2]).max() < 1e-9
    assert np.allclose(np.abs(N[:, 2]), 1.0)


def test_synthetic_scan_has_its_own_tessellation(synthetic, template):
    assert len(synthetic.scan_V) != template.mesh.V.shape[0]
    assert synthetic.scan_F.shape[1] == 3 and len(synthetic.scan_F) > 10000


def test_synthetic_scan_lies_on_the_truth_within_its_noise(core, synthetic):
    scan = synthetic.to_scan.inverse_apply(synthetic.scan_V)
    d = metrics.vertex_distances(core, scan, synthetic.truth_V, synthetic.truth_F)
    # 0.1 mm of noise along the normals: RMS near 0.1, nothing beyond a few sigma.
    assert 0.05 < np.sqrt(np.mean(d ** 2)) < 0.2
    assert d.max() < 0.8


def test_synthetic_landmarks_carry_the_placement_noise(synthetic):
    err = synthetic.to_scan.inverse_apply(synthetic.landmarks) - synthetic.truth_landmarks
    assert 0.35 < err.std() < 0.65
    assert abs(err.mean()) < 0.2


def test_synthetic_scan_has_the_holes_and_an_outer_border(core, synthetic):
    loops = core.boundary_loops(core.Mesh(synthetic.scan_V, synthetic.scan_F))
    assert len(loops) >= synthetic.holes + 1
    assert synthetic.holes == 5
    assert len(synthetic.region) > 1000
