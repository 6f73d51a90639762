"""validation/raw_scans.py: the scans without ground truth, without the benchmark folder.

    blender -b --factory-startup --python-exit-code 1 -P tests/blender/run_tests.py -- -k raw_scans
"""
import json

import numpy as np
import pytest

from validation_support import core, template  # noqa: E402,F401  (fixtures)
from validation import ground_truth as gt  # noqa: E402
from validation import raw_scans  # noqa: E402


def test_nothing_is_available_without_the_benchmark_files(tmp_path):
    assert raw_scans.available(None) == []
    assert raw_scans.available(str(tmp_path)) == []


@pytest.fixture(scope="module")
def five_point_fit(core, template, tmp_path_factory):
    """The synthetic subject's five demo-face points completed on its scan, and the fit
    from them: (the five points, the truth's points by name, the points written, the
    guessed names, the fit's report)."""
    tmp_path = tmp_path_factory.mktemp("five")
    case = gt.synthetic_case(core, template)
    scan = core.Mesh(case.to_scan.inverse_apply(case.scan_V), case.scan_F)  # head frame: y up, face +z, mm
    truth = gt.named(case.truth_landmarks, template)
    five = np.array([truth[name] for name in raw_scans.DEMOFACE_NAMES])
    csv = tmp_path / "five.csv"
    np.savetxt(csv, five, delimiter=",")
    path, guessed = raw_scans.named_landmarks(str(csv), raw_scans.DEMOFACE_NAMES, "mm", scan,
                                              str(tmp_path / "landmarks.json"))
    points = json.load(open(path))["points"]
    landmarks = core.load_landmarks(path, template)
    mesh, fitted, report = core.fit_head(scan, landmarks, template)
    return five, truth, points, guessed, report


def test_five_points_are_completed_on_the_scan_and_fit(template, five_point_fit):
    five, truth, points, guessed, report = five_point_fit
    keys = {p.name for p in template.points if p.key}
    assert set(guessed) == keys - set(raw_scans.DEMOFACE_NAMES)
    assert keys <= set(points)
    for name, p in zip(raw_scans.DEMOFACE_NAMES, five):
        assert np.allclose(points[name], p)
    # The guessed facial points are near the truth's (the template's face is not this
    # subject's, so within a centimetre or two, not exactly).
    facial = [n for n in guessed if n in truth and "ear" not in n and "jaw" not in n]
    assert facial
    errors = [np.linalg.norm(np.asarray(points[n]) - truth[n]) for n in facial]
    assert max(errors) < 20.0, dict(zip(facial, errors))
    assert report["topology_identical"]


def test_the_fit_from_five_points_has_no_self_intersections(five_point_fit):
    assert five_point_fit[4]["self_intersections"]["after"] == 0


def test_a_landmark_file_of_the_wrong_length_is_refused(core, template, tmp_path):
    csv = tmp_path / "four.csv"
    np.savetxt(csv, np.zeros((4, 3)), delimiter=",")
    scan = core.Mesh(np.eye(3), np.array([[0, 1, 2]], dtype=np.int32))
    with pytest.raises(ValueError, match="has 4 points, expected 5"):
        raw_scans.named_landmarks(str(csv), raw_scans.DEMOFACE_NAMES, "mm", scan, str(tmp_path / "out.json"))
