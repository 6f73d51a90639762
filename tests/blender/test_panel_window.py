"""The panel draws in a real Blender window (under Xvfb), in both native-core states.

Background Blender draws no regions, so this runs tests/ui/screenshot_panel.py in a
windowed Blender and compares the sidebar in the two screenshots: only the Head Recon
panel's content depends on the native core, so the pixels must differ, and no draw
error may be printed.
"""

import json
import os
import subprocess

import bpy
import numpy as np

from conftest import REPO, needs_blender_binary

SCRIPT = os.path.join(REPO, "tests", "ui", "screenshot_panel.py")


def screenshot(tmp_path, missing):
    output = str(tmp_path / ("missing.png" if missing else "present.png"))
    command = ["xvfb-run", "-a", "-s", "-screen 0 1600x1000x24", bpy.app.binary_path,
               "--factory-startup", "--enable-event-simulate", "--window-geometry", "0", "0", "1600", "1000",
               "-P", SCRIPT, "--", "--output", output] + (["--missing"] if missing else [])
    environment = {k: v for k, v in os.environ.items() if not k.startswith("HEAD_RECON_")}
    result = subprocess.run(command, capture_output=True, text=True, timeout=180, env=environment)
    log = result.stdout + result.stderr
    assert result.returncode == 0, log
    assert "Traceback" not in log, log
    with open(os.path.splitext(output)[0] + ".json") as f:
        layout = json.load(f)
    image = bpy.data.images.load(output)
    try:
        width, height = image.size
        pixels = np.empty(width * height * 4, dtype=np.float32)
        image.pixels.foreach_get(pixels)
    finally:
        bpy.data.images.remove(image)
    x, y, w, h = layout["sidebar"]
    return pixels.reshape(height, width, 4)[y:y + h, x:x + w, :3], log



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
