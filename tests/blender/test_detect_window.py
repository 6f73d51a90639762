"""Detect Landmarks in a real Blender window (under Xvfb): tests/ui/screenshot_detect.py end to end.

The script imports the embedded sample's face scan, presses Detect Landmarks and takes a
screenshot with the panel's message and one with the message cleared; checked here: the
message says what was placed, what to check and where the detection was saved, the panel
draws it, and every point marked for checking is ringed in magenta in the viewport, the
others not.
"""

import json
import os

import numpy as np

from conftest import needs_blender_binary
from head_recon.core import detect_cli
from window_runner import crop, load_pixels, run_window_script, ui_script

import pytest

SCRIPT = ui_script("screenshot_detect.py")
needs_detector = pytest.mark.skipif(not os.path.isfile(detect_cli.mediapipe_python()),
                                    reason="mediapipe is not installed: bash scripts/setup.sh")


def magenta(pixels):
    """Pixels of the ring pins.py draws around a point to check (REVIEW_COLOUR, 1.0 0.15 0.85)."""
    return (pixels[..., 0] > 0.85) & (pixels[..., 1] < 0.35) & (pixels[..., 2] > 0.65)


@needs_blender_binary
@needs_detector
def test_detect_in_a_window_rings_the_points_to_check_and_says_so_in_the_panel(tmp_path):
    run_window_script(SCRIPT, ["--out-dir", str(tmp_path)], 1600, 1000, timeout=400)
    with open(tmp_path / "detect_report.json") as f:
        report = json.load(f)

    saved = str(tmp_path / "sample" / "face_scan_landmarks.json")
    assert report["landmarks_file"] == saved and os.path.isfile(saved)
    assert report["estimated"] == [] and {"mouth_corner_left", "chin"} <= set(report["review"])
    message = report["message"]
    assert not report["message_is_error"]
    assert "placed 138 feature points" in message and f"{len(report['review'])} marked (check)" in message, message
    assert message.endswith("saved " + saved), message

    shot, cleared = (load_pixels(str(tmp_path / n)) for n in ("detect_front.png", "detect_no_message.png"))
    # The panel draws the message: clearing it changes the sidebar.
    sidebar = report["screenshots"]["detect_front.png"]["sidebar"]
    changed = np.abs(crop(shot, sidebar) - crop(cleared, sidebar)).max(axis=2) > 0.1
    assert changed.mean() > 0.01, "the panel looks the same with and without the message"

    ring = magenta(shot)
    near = {}
    for name, (x, y) in report["key_points"].items():
        x, y = int(round(x)), int(round(y))
        near[name] = int(ring[y - 14:y + 15, x - 14:x + 15].sum())
    to_check = {n: c for n, c in near.items() if n in report["review"]}
    others = {n: c for n, c in near.items() if n not in report["review"]}
    assert len(to_check) == len(report["review"]) and min(to_check.values()) >= 60, to_check
    assert others and max(others.values()) < 20, others
