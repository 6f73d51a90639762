"""validation/ground_truth.py: similarity, the set's specs, the scanner's options and the
synthetic subject (no bpy).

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


@pytest.fixture(scope="module")
def specs():
    return gt.ict_specs()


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


def test_the_set_has_40_cases_or_more_split_by_identity(specs):
    assert len(specs) >= 40
    assert len({s.name for s in specs}) == len(specs)
    for s in specs:
        pool = gt.TUNE_IDENTITIES if s.half == "tune" else gt.HELD_IDENTITIES
        assert s.identity and set(s.identity) <= set(pool), s.name
        assert 2 <= len(s.identity) <= 4 and all(-2.0 <= w <= 2.0 for w in s.identity.values())
    assert {s.half for s in specs} == {"tune", "held"}
    # Every mode of both pools is used by someone.
    used = {m for s in specs for m in s.identity}
    assert used == set(gt.TUNE_IDENTITIES) | set(gt.HELD_IDENTITIES)


def test_every_person_has_one_neutral_and_two_to_four_expressions(specs):
    people = {}
    for s in specs:
        people.setdefault(s.person, []).append(s)
    assert len(people) == 2 * gt.PEOPLE_PER_HALF
    for person, cases in people.items():
        assert 2 <= len(cases) <= 4
        assert [c.reference for c in cases].count(True) == 1
        neutral = next(c for c in cases if c.reference)
        assert neutral.expression == {} and neutral.scan.eyes == "open"
        assert all(c.identity == neutral.identity and c.half == neutral.half for c in cases)


def test_expressions_and_scans_span_what_the_world_gives(specs):
    expressions = [s for s in specs if not s.reference]
    shapes = [{k: w for k, w in s.expression.items() if not k.startswith("eyeBlink")} for s in expressions]
    assert all(2 <= len(e) <= 5 for e in shapes)
    assert all(0 < w <= 1.0 for e in shapes for w in e.values())
    assert any(e.get("jawOpen") == 1.0 for e in shapes)
    assert all(not ({"jawLeft", "jawRight"} <= set(e) or {"mouthLeft", "mouthRight"} <= set(e)) for e in shapes)
    assert all("jawOpen" in e for e in shapes if "mouthClose" in e)
    eyes = {s.scan.eyes for s in specs}
    assert {"open", "shut"} <= eyes
    assert all(("eyeBlink_L" in s.expression) == (s.scan.eyes in ("shut", "left_shut")) for s in specs)
    scans = [s.scan for s in specs]
    assert {sc.coverage for sc in scans} == set(gt.COVERAGES)
    assert all(0.5 <= sc.edge_mm <= 3.0 and 0.1 <= sc.noise_mm <= 0.3 for sc in scans)
    assert all(1.0 <= sc.landmark_noise_mm <= 2.0 for sc in scans)
    assert min(sc.edge_mm for sc in scans) < 0.7 and max(sc.edge_mm for sc in scans) > 2.5
    clouds = [sc for sc in scans if sc.cloud_points]
    assert 5 <= len(clouds) < len(scans) - 20 and any(sc.cloud_points == 100000 for sc in clouds)


def test_the_set_is_the_same_for_the_same_seed_only(specs):
    assert gt.ict_specs() == specs
    assert gt.ict_specs(seed=gt.SET_SEED + 1) != specs


def test_simulation_options_put_the_crop_and_the_rig_in_the_head_frame(core, template, synthetic):
    lm = gt.named(synthetic.truth_landmarks, template)
    holes = gt.standard_holes(lm)
    assert len(holes) == 9  # three balls along each open eye's slit, the nostrils, the chin
    assert len(gt.standard_holes(lm, "shut", chin=False)) == 2  # the nostrils only
    assert len(gt.standard_holes(lm, "left_shut")) == 6
    # The lid margins stay skin: each lid landmark is outside every ball of its eye.
    for side in ("left", "right"):
        for lid in ("upper_lid_inner", "upper_lid_outer", "lower_lid_inner", "lower_lid_outer"):
            p = lm["%s_%s" % (lid, side)]
            assert all(np.linalg.norm(p - c) > r for c, r in holes[:6])
    for coverage, (rig, behind, under) in gt.COVERAGES.items():
        o = gt.simulation_options(core, lm, gt.ScanSpec(coverage=coverage, edge_mm=0.8), holes, 3)
        assert o.sensor_directions.shape == core.scan_rig(getattr(core.ScanRig, rig)).shape
        jaw_z = 0.5 * (lm["jaw_contour_1_right"][2] + lm["jaw_contour_1_left"][2])
        assert o.crop_points[0][2] == pytest.approx(jaw_z - behind)
        assert o.crop_points[1][1] == pytest.approx(lm["chin"][1] - under)
        assert o.hole_centres.shape == (9, 3) and o.hole_radii.shape == (9,)
        assert o.refine_levels == 1 and o.edge_length == 0.8 and o.seed == 3


def test_synthetic_scan_has_its_own_tessellation(synthetic, template):
    assert len(synthetic.scan_V) != template.mesh.V.shape[0]
    assert synthetic.scan_F.shape[1] == 3 and len(synthetic.scan_F) > 10000


def test_synthetic_scan_lies_on_the_truth_within_its_noise(core, synthetic):
    scan = synthetic.to_scan.inverse_apply(synthetic.scan_V)
    d = metrics.vertex_distances(core, scan, synthetic.truth_V, synthetic.truth_F)
    # 0.1 mm of noise along the normals: RMS near 0.1, nothing beyond a few sigma.
    assert 0.05 < np.sqrt(np.mean(d ** 2)) < 0.2
    assert d.max() < 0.8


def test_synthetic_landmarks_carry_the_placement_noise_along_the_scan(core, synthetic):
    given = synthetic.to_scan.inverse_apply(synthetic.landmarks)
    err = given - synthetic.truth_landmarks
    rms = np.sqrt((err ** 2).sum(axis=1).mean())
    # 0.5 mm per axis (0.87 mm RMS) less the part across the skin that putting them on the scan removes.
    assert 0.55 < rms < 0.95
    assert abs(err.mean()) < 0.2
    head = synthetic.to_scan.inverse_apply(synthetic.scan_V)
    off = np.asarray(core.ScanSurface(head, synthetic.scan_F).closest_points(given).distances)
    assert off.max() < 1e-6


def test_synthetic_scan_has_the_holes_and_an_outer_border(core, synthetic):
    loops = core.boundary_loops(core.Mesh(synthetic.scan_V, synthetic.scan_F))
    assert synthetic.holes == 9
    assert len(loops) >= 5 + 1  # each eye's balls open one hole; the nostrils, the chin; the border
    assert len(synthetic.region) > 1000
    assert synthetic.region.max() < len(synthetic.truth_V)


def test_a_cloud_case_has_its_points_and_normals_in_the_scan_frame(core, template):
    case = gt.synthetic_case(core, template, "synthetic_cloud")
    assert case.is_point_cloud and case.scan_V.shape == (100000, 3) and case.scan_N.shape == (100000, 3)
    assert np.allclose(np.linalg.norm(case.scan_N, axis=1), 1.0)
    # Normals rotate with the points: back in the head frame they face away from the head's middle.
    head = case.to_scan.inverse_apply(case.scan_V)
    normals = case.scan_N @ case.to_scan.rotation
    outward = ((head - head.mean(axis=0)) * normals).sum(axis=1) > 0
    assert outward.mean() > 0.9
