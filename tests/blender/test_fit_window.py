"""The Fit workflow in a real Blender window (under Xvfb): tests/ui/fit_window.py places the feature points, moves a
key empty, fits with the modal operator and saves screenshots of the panel with the report and of the heat map."""

import json
import shutil

import numpy as np
import pytest

from conftest import blender_binary
from fit_scans import make_sample
from window_runner import crop, load_pixels, run_window_script, ui_script

SCRIPT = ui_script("fit_window.py")
pytestmark = pytest.mark.skipif(not blender_binary() or shutil.which("xvfb-run") is None,
                                reason="needs the blender binary and xvfb-run")


def test_fit_from_the_panel_in_a_window(tmp_path):
    scan, landmarks = make_sample(tmp_path / "sample")
    out = tmp_path / "ui"
    run_window_script(SCRIPT, ["--scan", scan, "--landmarks", landmarks, "--out", str(out)], 1600, 1200, timeout=600)
    facts = json.loads((out / "fit_window.json").read_text())
    assert not facts["is_error"] and facts["message"].startswith("Fitted 'face_scan'")
    assert facts["vertices"] == 25857  # the generic head subdivided once: its V + E + F
    assert (out / "fit_options.png").is_file()

    view = crop(load_pixels(str(out / "fit_result.png")), facts["viewport"])
    r, g, b = view[..., 0], view[..., 1], view[..., 2]
    blue = (b > 0.5) & (r < 0.25) & (g < 0.3)  # the heat map's 0 mm: the face lies on the scan
    assert blue.mean() > 0.02, "no heat map in the viewport"

    panel = crop(load_pixels(str(out / "fit_panel.png")), facts["sidebar"])
    before = crop(load_pixels(str(out / "fit_result.png")), facts["sidebar"])
    assert np.abs(panel - before).max(axis=2).__gt__(0.1).mean() > 0.05, "the sidebar did not scroll to the report"
