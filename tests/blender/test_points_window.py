"""Feature points in a real Blender window (under Xvfb): tests/ui/screenshot_points.py end to end.

The script makes the sample scan, imports it, loads its landmarks, stands it up, moves
nose_tip and undoes and redoes the operators in the window; it writes screenshots and a
report, checked here.
"""

import json
import os
import subprocess

import bpy
import numpy as np

from conftest import REPO, needs_blender_binary
from head_recon.core import feature_layout

SCRIPT = os.path.join(REPO, "tests", "ui", "screenshot_points.py")


def image_pixels(path):
    image = bpy.data.images.load(path)
    try:
        width, height = image.size
        pixels = np.empty(width * height * 4, dtype=np.float32)
        image.pixels.foreach_get(pixels)
    finally:
        bpy.data.images.remove(image)
    return pixels.reshape(height, width, 4)[..., :3]


@needs_blender_binary
def test_points_workflow_in_a_window(tmp_path):
    command = ["xvfb-run", "-a", "-s", "-screen 0 1600x1000x24", bpy.app.binary_path,
               "--factory-startup", "--enable-event-simulate", "--window-geometry", "0", "0", "1600", "1000",
               "-P", SCRIPT, "--", "--out-dir", str(tmp_path)]
    environment = {k: v for k, v in os.environ.items() if not k.startswith("HEAD_RECON_")}
    result = subprocess.run(command, capture_output=True, text=True, timeout=400, env=environment)
    log = result.stdout + result.stderr
    assert result.returncode == 0, log
    assert "Traceback" not in log, log
    with open(tmp_path / "points_report.json") as f:
        report = json.load(f)

    assert report["empties"] == {"key": 20, "derived": 108, "back": 10}
    layout = feature_layout.layout_for()
    moved = set(report["moved_with_nose_tip"])
    derived_moved = {n for n in moved if n in layout.index and n != "nose_tip"}
    assert "nose_tip" in moved
    assert derived_moved == set(layout.driven_by(["nose_tip"]))
    assert report["after_undo_empties"] == 0 and report["after_redo_empties"] == 138

    front, moved_shot, side = (image_pixels(str(tmp_path / n))
                               for n in ("points_front.png", "points_moved.png", "points_side.png"))
    x, y, w, h = report["screenshots"]["points_front.png"]["sidebar"]
    viewport = (slice(y, y + h), slice(0, x))
    # Moving the nose tip redraws the empties: the viewport changes, the rest of the picture
    # is the same scene; the side view is another picture altogether.
    changed = np.abs(front[viewport] - moved_shot[viewport]).max(axis=2) > 0.1
    assert 0 < changed.mean() < 0.05
    assert (np.abs(front[viewport] - side[viewport]).max(axis=2) > 0.1).mean() > 0.1
    # The scan is drawn: the viewport is not just background.
    assert front[viewport].std() > 0.05
