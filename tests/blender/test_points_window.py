"""Feature points in a real Blender window (under Xvfb): tests/ui/screenshot_points.py end to end.

The script makes the sample scan, imports it, loads its landmarks, stands it up, moves
nose_tip and undoes and redoes the operators in the window; it writes screenshots and a
report, checked here.
"""

import json

import numpy as np

from conftest import needs_blender_binary
from head_recon.core import feature_layout
from window_runner import load_pixels, run_window_script, ui_script

SCRIPT = ui_script("screenshot_points.py")


@needs_blender_binary
def test_points_workflow_in_a_window(tmp_path):
    run_window_script(SCRIPT, ["--out-dir", str(tmp_path)], 1600, 1000, timeout=400)
    with open(tmp_path / "points_report.json") as f:
        report = json.load(f)

    assert report["empties"] == {"key": 20, "derived": 108, "back": 10}
    layout = feature_layout.layout_for()
    moved = set(report["moved_with_nose_tip"])
    derived_moved = {n for n in moved if n in layout.index and n != "nose_tip"}
    assert "nose_tip" in moved
    assert derived_moved == set(layout.driven_by(["nose_tip"]))
    assert report["after_undo_empties"] == 0 and report["after_redo_empties"] == 138

    front, moved_shot, side = (load_pixels(str(tmp_path / n))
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
