"""Runs a tests/ui script in a windowed Blender under xvfb-run and reads its screenshots back as pixels."""

import os
import subprocess

import bpy
import numpy as np

from conftest import REPO


def ui_script(name):
    return os.path.join(REPO, "tests", "ui", name)


def run_window_script(script, script_args, width, height, timeout, env=None, cwd=None):
    """Runs `script` (-P) in a `width` x `height` Blender window under Xvfb with the HEAD_RECON_ variables cleared
    (and `env` set); asserts it exits 0 without a traceback and returns its output."""
    command = ["xvfb-run", "-a", "-s", f"-screen 0 {width}x{height}x24", bpy.app.binary_path,
               "--factory-startup", "--enable-event-simulate", "--window-geometry", "0", "0", str(width), str(height),
               "-P", script, "--"] + list(script_args)
    environment = {k: v for k, v in os.environ.items() if not k.startswith("HEAD_RECON_")}
    environment.update(env or {})
    result = subprocess.run(command, capture_output=True, text=True, timeout=timeout, env=environment, cwd=cwd)
    log = result.stdout + result.stderr
    assert result.returncode == 0, log
    assert "Traceback" not in log, log
    return log


def load_pixels(path):
    """The image's RGB as a height x width x 3 float array, row 0 at the bottom."""
    image = bpy.data.images.load(path)
    try:
        width, height = image.size
        pixels = np.empty(width * height * 4, dtype=np.float32)
        image.pixels.foreach_get(pixels)
    finally:
        bpy.data.images.remove(image)
    return pixels.reshape(height, width, 4)[..., :3]


def crop(pixels, rect):
    """The (x, y, width, height) rectangle of an image's pixels."""
    x, y, w, h = rect
    return pixels[y:y + h, x:x + w]
