"""The whole path an artist takes, in a real Blender window (under Xvfb): tests/ui/walkthrough.py installs the add-on
from its zip into a fresh user folder, imports a millimetre scan, loads its landmarks, fits, shows the heat map, adds a
second expression (five clicked points) as a shape key and undoes it, taking a screenshot per step; this checks what each step found and
that each screenshot shows it."""

import json
import shutil

import numpy as np
import pytest

from conftest import blender_binary
from fit_scans import make_expression, make_sample
from test_install import legacy_zip
from window_runner import crop, load_pixels, run_window_script, ui_script

SCRIPT = ui_script("walkthrough.py")
pytestmark = pytest.mark.skipif(not blender_binary() or shutil.which("xvfb-run") is None,
                                reason="needs the blender binary and xvfb-run")


def test_first_fit_from_the_zip_to_a_shape_key(tmp_path):
    sample = make_sample(tmp_path / "sample")
    smile = make_expression(sample, tmp_path / "smile")
    zip_path = legacy_zip(str(tmp_path))
    user = tmp_path / "user"
    user.mkdir()
    out = tmp_path / "ui"
    run_window_script(SCRIPT, ["--zip", zip_path, "--scan", sample[0], "--landmarks", sample[1],
                               "--scan2", smile[0], "--landmarks2", smile[1], "--out", str(out)],
                      1600, 1000, timeout=600, env={"BLENDER_USER_SCRIPTS": str(user), "PYTHONPATH": ""},
                      cwd=str(tmp_path))
    facts = json.loads((out / "walkthrough.json").read_text())
    steps = facts["steps"]

    install = steps["install"]
    assert install["result"] == ["FINISHED"] and install["enabled"] == ["FINISHED"], install
    assert install["file"].startswith(str(user)) and install["template"].startswith(str(user)), install
    assert install["native"] and install["import_menu"] and install["object_menu"], install

    imported = steps["import"]
    assert imported["unit"] == "mm"
    assert 0.15 < max(imported["dimensions"]) < 0.4, imported  # a head at real size, in metres
    assert imported["view_distance"] < 1.0, imported  # framed: the view is head-sized

    points = steps["points"]
    assert all(r == ["FINISHED"] for r in points["results"]), points
    assert points["counts"] == {"key": 20, "derived": 108, "back": 10}
    assert points["visible"] == {"key": 20}, "derived points are hidden until asked for"
    assert points["active"] == "nose_tip"

    fit = steps["fit"]
    assert not fit["is_error"] and fit["message"].startswith("Fitted 'face_scan'"), fit
    assert fit["vertices"] == 25857 and fit["active"] and fit["selected"] == [fit["result"]], fit
    assert fit["scan_hidden"] and fit["colour_type"] == 'VERTEX' and fit["show_heat_map"], fit
    assert fit["target"] == fit["result"], "the next shape key goes onto the last result"

    five = steps["five"]
    assert five["imported"] == ["FINISHED"] and five["stood_up"], five
    assert five["counts"] == {"key": 20, "derived": 108, "back": 10}, five
    errors = sorted(five["errors_mm"].values())
    assert errors[len(errors) // 2] < 3.0 and errors[-1] < 15.0, five["errors_mm"]  # mm: clicks, then estimates

    key = steps["shape_key"]
    assert key["target"] == fit["result"]
    assert key["keys"] == ["Basis", "smile_scan"] and key["active_key"] == "smile_scan", key
    assert not key["is_error"] and key["message"].startswith("Added shape key 'smile_scan'"), key
    assert steps["undo"] == {"keys": [], "result_present": True}, steps["undo"]

    shots = {name: load_pixels(str(out / name)) for name in facts["screenshots"]}
    views = {name: crop(shots[name], facts["screenshots"][name]["viewport"]) for name in shots}

    def changed(a, b):
        return (np.abs(views[a] - views[b]).max(axis=2) > 0.1).mean()

    # Each step changes what the viewport shows.
    for before, after in (("01_installed.png", "02_imported.png"), ("02_imported.png", "03_points.png"),
                          ("03_points.png", "04_fit.png"), ("04_fit.png", "05_clicking.png"),
                          ("05_clicking.png", "06_five_points.png"), ("06_five_points.png", "07_shape_key.png"),
                          ("07_shape_key.png", "08_undo.png")):
        assert changed(before, after) > 0.002, (before, after)
    # The key points are coloured dots: the eye blue and the mouth red of the pins.
    view = views["03_points.png"]
    r, g, b = view[..., 0], view[..., 1], view[..., 2]
    assert ((b > 0.8) & (r < 0.4) & (g > 0.4) & (g < 0.75)).sum() > 50, "no blue eye pins"
    assert ((r > 0.85) & (g < 0.35) & (b < 0.4)).sum() > 50, "no red mouth pins"
    # The heat map: the face lies on the scan (blue, 0 mm).
    view = views["04_fit.png"]
    r, g, b = view[..., 0], view[..., 1], view[..., 2]
    assert ((b > 0.5) & (r < 0.25) & (g < 0.3)).mean() > 0.02, "no heat map in the viewport"
