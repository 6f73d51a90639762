"""The panel draws in a real Blender window (under Xvfb), in both native-core states.

Background Blender draws no regions, so this runs tests/ui/screenshot_panel.py in a
windowed Blender and compares the sidebar in the two screenshots: only the Head Recon
panel's content depends on the native core, so the pixels must differ, and no draw
error may be printed.
"""

import json
import os

import numpy as np

from conftest import needs_blender_binary
from window_runner import crop, load_pixels, run_window_script, ui_script

SCRIPT = ui_script("screenshot_panel.py")


def screenshot(tmp_path, missing):
    output = str(tmp_path / ("missing.png" if missing else "present.png"))
    log = run_window_script(SCRIPT, ["--output", output] + (["--missing"] if missing else []), 1600, 1000,
                            timeout=180)
    with open(os.path.splitext(output)[0] + ".json") as f:
        layout = json.load(f)
    return crop(load_pixels(output), layout["sidebar"]), log


@needs_blender_binary
def test_panel_draws_both_states_in_a_window(tmp_path):
    present, log = screenshot(tmp_path, missing=False)
    missing, missing_log = screenshot(tmp_path, missing=True)
    assert "Head Recon: Native core not built" in missing_log
    assert present.shape == missing.shape and present.size > 0
    changed = np.abs(present - missing).max(axis=2) > 0.1
    assert changed.mean() > 0.01, "the sidebar looks the same with and without the native core"
    # The missing state draws an alert (red) headline; the present state has none.
    def reddish(p):
        return ((p[..., 0] > 0.6) & (p[..., 1] < 0.45) & (p[..., 2] < 0.45)).sum()
    assert reddish(missing) > 20 * max(1, reddish(present))
