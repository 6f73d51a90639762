"""The Fit workflow in a real Blender window (under Xvfb): tests/ui/fit_window.py places the feature points, moves a
key empty, fits with the modal operator and saves screenshots of the panel with the report and of the heat map."""

import json
import os
import shutil
import subprocess

import bpy
import numpy as np
import pytest

from conftest import REPO
from fit_scans import make_sample

SCRIPT = os.path.join(REPO, "tests", "ui", "fit_window.py")
pytestmark = pytest.mark.skipif(
    not (bpy.app.binary_path and os.path.basename(bpy.app.binary_path).startswith("blender"))
    or shutil.which("xvfb-run") is None, reason="needs the blender binary and xvfb-run")


def load_pixels(path):
    image = bpy.data.images.load(path)
    try:
        width, height = image.size
        pixels = np.empty(width * height * 4, dtype=np.float32)
        image.pixels.foreach_get(pixels)
    finally:
        bpy.data.images.remove(image)
    return pixels.reshape(height, width, 4)[..., :3]


def crop(pixels, rect):
    x, y, w, h = rect
    return pixels[y:y + h, x:x + w]


def test_fit_from_the_panel_in_a_window(tmp_path):
    scan, landmarks = make_sample(tmp_path / "sample")
    out = tmp_path / "ui"
    command = ["xvfb-run", "-a", "-s", "-screen 0 1600x1200x24", bpy.app.binary_path, "--factory-startup",
               "--enable-event-simulate", "--window-geometry", "0", "0", "1600", "1200", "-P", SCRIPT, "--",
               "--scan", scan, "--landmarks", landmarks, "--out", str(out)]
    environment = {k: v for k, v in os.environ.items() if not k.startswith("HEAD_RECON_")}
    result = subprocess.run(command, capture_output=True, text=True, timeout=600, env=environment)
    log = result.stdout + result.stderr
    assert result.returncode == 0, log
    assert "Traceback" not in log, log
    facts = json.loads((out / "fit_window.json").read_text())
    assert not facts["is_error"] and facts["message"].startswith("Fitted 'face_scan'")
    assert facts["vertices"] == 25473

    view = crop(load_pixels(str(out / "fit_result.png")), facts["viewport"])
    r, g, b = view[..., 0], view[..., 1], view[..., 2]
    blue = (b > 0.5) & (r < 0.25) & (g < 0.3)  # the heat map's 0 mm: the face lies on the scan
    assert blue.mean() > 0.02, "no heat map in the viewport"

    panel = crop(load_pixels(str(out / "fit_panel.png")), facts["sidebar"])
    before = crop(load_pixels(str(out / "fit_result.png")), facts["sidebar"])
    assert np.abs(panel - before).max(axis=2).__gt__(0.1).mean() > 0.05, "the sidebar did not scroll to the report"
