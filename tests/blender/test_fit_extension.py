"""Blender 4.2+: the add-on installed as an extension package (a zip of addon/head_recon with the compiled core) fits a scan.

Runs in a fresh process with its own user folders (BLENDER_USER_RESOURCES), so the
extension is imported as bl_ext.user_default.head_recon from the installed copy, not from
the repository. Skipped on Blender before 4.2 (no extensions there).
"""

import json
import os
import subprocess
import sys
import zipfile

import bpy
import pytest

from conftest import REPO
from fit_scans import make_sample

pytestmark = pytest.mark.skipif(bpy.app.version < (4, 2, 0), reason="extensions need Blender 4.2+")

PACKAGER = os.path.join(REPO, "scripts", "package_extension.py")
CHECK = r'''
import json, sys
import bpy
zip_path, scan, landmarks, out = sys.argv[-4:]
bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default", enable_on_install=True)
module = sys.modules.get("bl_ext.user_default.head_recon")
report = {"loaded": module is not None}
if module is not None:
    report["file"] = module.__file__
    report["native"] = module.core.native.available()
    report["panel"] = hasattr(bpy.types, "HEADRECON_PT_fit")
    report["template"] = sys.modules["bl_ext.user_default.head_recon.core.feature_layout"].default_template_path()
    fit = sys.modules["bl_ext.user_default.head_recon.blender.fit"]
    obj = fit.fit_scan_file(scan, landmarks)
    report["vertices"] = len(obj.data.vertices)
    report["groups"] = sorted(g.name for g in obj.vertex_groups)
    bpy.ops.head_recon.fit_head.poll()
with open(out, "w") as f:
    json.dump(report, f)
'''


def package(directory):
    """The extension zip scripts/package_extension.py builds (plain Python, as CI runs it)."""
    result = subprocess.run(["/usr/bin/python3", PACKAGER, "--out", directory], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    return result.stdout.strip().splitlines()[-1]


def test_installed_extension_fits_a_scan(tmp_path):
    scan, landmarks = make_sample(tmp_path / "sample")
    zip_path = package(str(tmp_path))
    with zipfile.ZipFile(zip_path) as archive:
        names = archive.namelist()
    assert "blender_manifest.toml" in names and "data/generic_head.json" in names
    assert any(n.startswith("_native") and n.endswith(".so") for n in names), "the compiled core must be bundled"

    script = tmp_path / "check.py"
    script.write_text(CHECK)
    out = tmp_path / "report.json"
    environment = {k: v for k, v in os.environ.items() if not k.startswith("HEAD_RECON_")}
    environment["BLENDER_USER_RESOURCES"] = str(tmp_path / "user")
    environment["PYTHONPATH"] = ""  # not the repository's addon/ folder
    binary = bpy.app.binary_path
    if binary and os.path.basename(binary).startswith("blender"):
        command = [binary, "-b", "--factory-startup", "--python-exit-code", "1", "--python", str(script), "--"]
    else:
        command = [sys.executable, str(script)]
    result = subprocess.run(command + [zip_path, scan, landmarks, str(out)], capture_output=True, text=True,
                            timeout=300, env=environment, cwd=str(tmp_path))
    assert result.returncode == 0, result.stdout + result.stderr
    report = json.loads(out.read_text())
    assert report["loaded"], result.stdout + result.stderr
    assert report["file"].startswith(str(tmp_path / "user")), report["file"]
    assert report["template"].startswith(str(tmp_path / "user")), report["template"]  # its own generic head
    assert report["native"] and report["panel"]
    assert report["vertices"] == 25857  # the generic head subdivided once: its V + E + F
    assert "face" in report["groups"]
