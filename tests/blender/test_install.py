"""The add-on installed the three ways the README gives, into a fresh user add-ons folder, places points and fits.

Each install runs in a fresh Blender 3.4 (--factory-startup, BLENDER_USER_SCRIPTS a new
folder, PYTHONPATH empty, run from a temporary folder), so head_recon can only be
imported from the installed copy: addon/head_recon copied into scripts/addons, linked
there (a symlink to the repository's folder), or the legacy zip installed with
bpy.ops.preferences.addon_install (Preferences > Add-ons > Install). The installed
add-on must find its own generic head and compiled core, place the feature points from
a landmark file and fit the sample scan with the Fit Head operator.
"""

import json
import os
import shutil
import subprocess

import pytest

from conftest import ADDON_DIR, REPO, blender_binary, needs_blender_binary
from fit_scans import make_sample

PACKAGER = os.path.join(REPO, "scripts", "package_extension.py")
CHECK = r'''
import json, sys
import addon_utils
import bpy
method, zip_path, scan, landmarks, out = sys.argv[-5:]
report = {}
if method == "zip":
    report["install"] = sorted(bpy.ops.preferences.addon_install(filepath=zip_path))
addon_utils.modules_refresh()
report["enable"] = sorted(bpy.ops.preferences.addon_enable(module="head_recon"))
import head_recon
from head_recon.core import feature_layout
report["file"] = head_recon.__file__
report["template"] = feature_layout.default_template_path()
report["native"] = head_recon.core.native.available()
report["generic"] = sorted(bpy.ops.head_recon.add_generic_head())
report["import"] = sorted(bpy.ops.head_recon.import_scan(filepath=scan))
bpy.context.scene.head_recon.landmarks_file = landmarks
report["place"] = sorted(bpy.ops.head_recon.place_feature_points())
bpy.context.scene.head_recon_fit.landmark_source = 'EMPTIES'
report["fit"] = sorted(bpy.ops.head_recon.fit_head())
result = bpy.context.scene.head_recon_fit.result_object
report["vertices"] = len(result.data.vertices) if result is not None else 0
report["message"] = bpy.context.scene.head_recon_fit.message
with open(out, "w") as f:
    json.dump(report, f)
'''


def legacy_zip(directory):
    """The Blender 3.4 add-on zip scripts/package_extension.py --legacy builds (plain Python, as CI runs it)."""
    result = subprocess.run(["/usr/bin/python3", PACKAGER, "--legacy", "--out", directory], capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    return result.stdout.strip().splitlines()[-1]


def run_installed(tmp_path, method, zip_path=""):
    """Installs the add-on by `method` into a fresh user scripts folder, runs CHECK there; returns (report, user dir)."""
    scan, landmarks = make_sample(tmp_path / "sample")
    user = tmp_path / f"user_{method}"
    addons = user / "addons"
    addons.mkdir(parents=True)
    if method == "copy":
        shutil.copytree(os.path.join(ADDON_DIR, "head_recon"), addons / "head_recon",
                        ignore=shutil.ignore_patterns("__pycache__"))
    elif method == "link":
        os.symlink(os.path.join(ADDON_DIR, "head_recon"), addons / "head_recon")
    script = tmp_path / "check.py"
    script.write_text(CHECK)
    out = tmp_path / f"{method}.json"
    environment = {k: v for k, v in os.environ.items() if not k.startswith("HEAD_RECON_")}
    environment["BLENDER_USER_SCRIPTS"] = str(user)
    environment["PYTHONPATH"] = ""  # not the repository's addon/ folder
    command = [blender_binary(), "-b", "--factory-startup", "--python-exit-code", "1", "--python", str(script),
               "--", method, zip_path or "-", scan, landmarks, str(out)]
    result = subprocess.run(command, capture_output=True, text=True, timeout=300, env=environment,
                            cwd=str(tmp_path))
    log = result.stdout + result.stderr
    assert result.returncode == 0, log
    assert "Traceback" not in log, log
    return json.loads(out.read_text()), user


def check_fitted(report):
    assert report["native"], report
    for step in ("enable", "generic", "import", "place", "fit"):
        assert report[step] == ["FINISHED"], (step, report)
    assert report["vertices"] == 25857, report  # the generic head subdivided once: its V + E + F
    assert report["message"].startswith("Fitted 'face_scan'"), report


@needs_blender_binary
@pytest.mark.parametrize("method", ["copy", "link"])
def test_copied_or_linked_addon_fits_a_scan(tmp_path, method):
    report, user = run_installed(tmp_path, method)
    check_fitted(report)
    installed = os.path.join(str(user), "addons", "head_recon")
    assert report["file"].startswith(installed), report["file"]
    # A linked add-on finds its files beside the real ones (links resolved), a copied one inside the copy.
    own = os.path.realpath(installed)
    assert report["template"] == os.path.join(own, "data", "generic_head.json"), report["template"]


@needs_blender_binary
def test_zip_installed_from_preferences_fits_a_scan(tmp_path):
    zip_path = legacy_zip(str(tmp_path))
    report, user = run_installed(tmp_path, "zip", zip_path)
    assert report["install"] == ["FINISHED"], report
    check_fitted(report)
    installed = os.path.join(str(user), "addons", "head_recon")
    assert report["file"].startswith(installed) and report["template"].startswith(installed), report


@needs_blender_binary
def test_missing_generic_head_is_a_clear_error(tmp_path):
    """A copy without data/ registers, and Add Generic Head says what is missing and how to build it."""
    user = tmp_path / "user"
    shutil.copytree(os.path.join(ADDON_DIR, "head_recon"), user / "addons" / "head_recon",
                    ignore=shutil.ignore_patterns("__pycache__", "data"))
    script = tmp_path / "missing.py"
    script.write_text(r'''
import sys
import addon_utils, bpy
addon_utils.modules_refresh()
bpy.ops.preferences.addon_enable(module="head_recon")
try:
    bpy.ops.head_recon.add_generic_head()
except RuntimeError as exc:
    print("ERROR-REPORTED:", exc)
''')
    environment = {k: v for k, v in os.environ.items() if not k.startswith("HEAD_RECON_")}
    environment.update(BLENDER_USER_SCRIPTS=str(user), PYTHONPATH="")
    result = subprocess.run([blender_binary(), "-b", "--factory-startup", "--python-exit-code", "1",
                             "--python", str(script)], capture_output=True, text=True, timeout=120,
                            env=environment, cwd=str(tmp_path))
    log = result.stdout + result.stderr
    assert "ERROR-REPORTED:" in log, log
    assert "The generic head is missing from the add-on" in log and "scripts/setup.sh" in log, log
    assert os.path.join(str(user), "addons", "head_recon", "data", "generic_head.json") in log, log
