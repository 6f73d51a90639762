"""Regression of the fit on the validation's synthetic subject, against the pipeline
issue's targets as fixed thresholds (not figures the code gives today).

The subject needs no benchmark data: the generic head deformed into another face and
scanned by the project's scan simulator (simulate_scan, as every validation case and
bench_fit) at its own 1.2 mm tessellation, front only, with holes, noise, a random
similarity and noisy iBUG-68 landmarks (validation/ground_truth.py). It runs through the
same harness as the full validation (validation/validate.py run), Shrinkwrap peers
included, so the bpy side is exercised too. The thresholds are on the figures over the
face (scan_to_result_face) and on the given landmarks (landmarks: each result vertex
against its place on the scan). A target the pipeline does not meet yet is
marked xfail(strict=True) with its figure: that test turns red the day the target is met,
and the mark must then go.
"""
import os
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

from validation import validate  # noqa: E402

CASE = "synthetic_subject"


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    out = tmp_path_factory.mktemp("validation")
    res = validate.run(None, str(out), names=[CASE], with_nricp=False, with_render=True, log=lambda *a: None)
    return out, {c["name"]: c for c in res["cases"]}[CASE]


@pytest.fixture(scope="module")
def ours(results):
    return results[1]["methods"]["ours"]


def test_scan_to_result_mean_over_the_face_at_most_0_2_mm(ours):
    assert ours["scan_to_result_face"]["count"] > 1000
    assert ours["scan_to_result_face"]["mean"] <= 0.2


def test_scan_to_result_p95_over_the_face_at_most_1_mm(ours):
    assert ours["scan_to_result_face"]["p95"] <= 1.0


def test_landmark_error_at_most_2_mm(ours):
    assert ours["landmarks"]["count"] >= 15
    assert ours["landmarks"]["max"] <= 2.0


def test_no_self_intersections(ours):
    assert ours["self_intersections"] == 0


def test_no_flips(ours):
    assert ours["flips"] == 0


def test_topology_identical(ours):
    assert ours["topology_identical"] is True


def test_the_peers_ran_on_the_same_case_and_the_summary_names_them(results):
    out, case = results
    for peer in ("rough_fit", "shrinkwrap_nearest", "shrinkwrap_project"):
        assert peer in case["methods"]
        assert case["methods"][peer]["topology_identical"] is True
    # Shrinkwrap moves only the facial group: the rough fit elsewhere stays, so it is
    # closer to the scan than the rough fit it started from.
    assert case["methods"]["shrinkwrap_nearest"]["scan_to_result_face"]["mean"] < \
        case["methods"]["rough_fit"]["scan_to_result_face"]["mean"]
    summary = open(os.path.join(str(out), "summary.md")).read()
    assert CASE in summary and "Shrinkwrap" in summary and "4.5" in summary


def test_renders_show_the_scan_result_and_heat_map(results):
    out, case = results
    assert len(case["images"]) == 7  # scan, result and heat map front and side; the result's back
    assert sum(rel.endswith("_result_back.png") for rel in case["images"]) == 1
    import bpy
    for rel in case["images"]:
        image = bpy.data.images.load(os.path.join(str(out), rel))
        pixels = np.array(image.pixels[:]).reshape(-1, 4)[:, :3]
        bpy.data.images.remove(image)
        # Not a blank frame: the head covers part of the picture.
        background = pixels[0]
        assert (np.abs(pixels - background).sum(axis=1) > 0.05).mean() > 0.05, rel
    heat = [r for r in case["images"] if "_heat_front" in r][0]
    image = bpy.data.images.load(os.path.join(str(out), heat))
    rgb = np.array(image.pixels[:]).reshape(-1, 4)[:, :3]
    bpy.data.images.remove(image)
    # The heat map is coloured: some pixels are far from grey.
    assert (rgb.max(axis=1) - rgb.min(axis=1) > 0.3).mean() > 0.01


def test_the_scan_to_result_breakdown_covers_every_scan_point(ours):
    regions = ours["scan_to_result_regions"]
    assert "face" in regions
    assert sum(r["count"] for r in regions.values()) == ours["scan_to_result"]["count"]
    assert sum(r["share"] for r in regions.values()) == pytest.approx(1.0)


def test_the_truth_to_result_breakdown_covers_every_truth_vertex_seen(ours):
    regions = ours["truth_to_result_regions"]
    assert "face" in regions
    assert sum(r["count"] for r in regions.values()) == ours["truth_to_result"]["count"]
    mean = sum(r["mean"] * r["count"] for r in regions.values()) / ours["truth_to_result"]["count"]
    assert mean == pytest.approx(ours["truth_to_result"]["mean"], rel=1e-6)


def test_the_fits_count_of_scan_it_does_not_follow_is_kept(ours):
    # The synthetic subject is a front scan of a head the template can follow everywhere.
    assert 0.0 <= ours["scan_unfollowed_share"] < 0.01


def test_the_case_carries_its_given_outlines_floor(results):
    floor = results[1]["given_outline"]
    # The synthetic subject's landmarks carry 1-2 mm of placement noise: its given outline
    # is off the truth's jaw line, by a few times that at most.
    assert 0.0 < floor["mean"] <= floor["max"] < 6.0


def test_settings_set_fit_options_by_their_paths():
    from head_recon.core import native
    core = native.module()
    o = validate.apply_settings(core.FitOptions(), ["pin.outline=False", "nonrigid_fit.constraint_weight=20",
                                                    "fine_fit_passes=2"])
    assert o.pin.outline is False
    assert o.nonrigid_fit.constraint_weight == 20.0 and isinstance(o.nonrigid_fit.constraint_weight, float)
    assert o.fine_fit_passes == 2
    with pytest.raises(ValueError, match="no field pin.outlines"):
        validate.apply_settings(core.FitOptions(), ["pin.outlines=False"])
