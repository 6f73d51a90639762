"""scripts/fit_blend.py as a subprocess: exit codes, one-line errors, and the .blend it writes."""

import json
import os
import subprocess
import sys

import bpy
import numpy as np
import pytest

from conftest import REPO
from fit_scans import make_sample
from head_recon.blender import fit, shape_keys
from head_recon.core import feature_layout

SCRIPT = os.path.join(REPO, "scripts", "fit_blend.py")


def command(*args):
    """The headless command: Blender's binary with -b -P, or this Python when bpy is a module (PyPI's bpy)."""
    binary = bpy.app.binary_path
    if binary and os.path.basename(binary).startswith("blender"):
        return [binary, "-b", "--factory-startup", "-P", SCRIPT, "--", *args]
    return [sys.executable, SCRIPT, "--", *args]


def run(*args):
    environment = {k: v for k, v in os.environ.items() if not k.startswith("HEAD_RECON_")}
    result = subprocess.run(command(*args), capture_output=True, text=True, timeout=300, env=environment)
    return result.returncode, result.stdout, result.stderr


def error_lines(stderr):
    return [line for line in stderr.splitlines() if line.startswith("fit_blend: error:")]


@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    return make_sample(tmp_path_factory.mktemp("headless_sample"))


@pytest.fixture(scope="module")
def base_blend(sample, tmp_path_factory):
    out = str(tmp_path_factory.mktemp("headless") / "base.blend")
    code, stdout, stderr = run("--scan", sample[0], "--landmarks", sample[1], "--out", out)
    assert code == 0, stdout + stderr
    assert os.path.isfile(out)
    return out


def read_result(path, name="face_scan head"):
    """(V, face vertex lists, shape key names, report, vertex group names) of an object in a .blend, read by appending it."""
    before = {kind: set(getattr(bpy.data, kind)) for kind in ("objects", "meshes", "materials", "shape_keys")}
    with bpy.data.libraries.load(path, link=False) as (source, target):
        assert name in source.objects, source.objects
        target.objects = [name]
    obj = target.objects[0]
    try:
        V = np.empty(len(obj.data.vertices) * 3)
        obj.data.vertices.foreach_get("co", V)
        total, loops = shape_keys.face_vertex_lists(obj.data)
        keys = [k.name for k in obj.data.shape_keys.key_blocks] if obj.data.shape_keys else []
        return (V.reshape(-1, 3), (total, loops), keys, json.loads(obj[fit.REPORT_PROP]),
                [g.name for g in obj.vertex_groups], list(obj.data.color_attributes.keys()))
    finally:
        for kind, old in before.items():
            collection = getattr(bpy.data, kind)
            for block in set(collection) - old:
                if kind != "shape_keys":
                    collection.remove(block)


def test_writes_the_result_with_the_template_topology(base_blend, sample):
    V, (total, loops), keys, report, groups, colours = read_result(base_blend)
    core = fit.native.module()
    reference = core.subdivide(feature_layout.layout_for().template.mesh, core.SubdivideOptions(levels=1)).mesh
    F = np.asarray(reference.F)
    assert V.shape == np.asarray(reference.V).shape
    assert np.array_equal(total, (F >= 0).sum(axis=1)) and np.array_equal(loops, F[F >= 0])
    assert keys == [] and report["topology_identical"]
    assert "face" in groups and fit.HEAT_MAP_ATTRIBUTE in colours


def test_adds_a_shape_key_to_a_saved_result(base_blend, sample, tmp_path):
    out = str(tmp_path / "with_key.blend")
    code, stdout, stderr = run("--scan", sample[0], "--landmarks", sample[1], "--out", out,
                               "--add-shape-key-to", base_blend)
    assert code == 0, stdout + stderr
    V, _, keys, _, _, _ = read_result(out)
    assert keys == ["Basis", "face_scan"]
    base_V = read_result(base_blend)[0]
    assert np.array_equal(V, base_V), "the basis stays the first fit"


@pytest.mark.parametrize("case", ["missing scan", "bad landmarks", "missing argument", "topology", "mode",
                                  "keep generic"])
def test_failures_exit_non_zero_with_one_line(case, sample, base_blend, tmp_path):
    out = str(tmp_path / "out.blend")
    scan, landmarks = sample
    args = {
        "missing scan": ["--scan", str(tmp_path / "none.ply"), "--landmarks", landmarks, "--out", out],
        "bad landmarks": ["--scan", scan, "--landmarks", str(tmp_path / "bad.json"), "--out", out],
        "missing argument": ["--scan", scan, "--landmarks", landmarks],  # without --landmarks it detects them
        "topology": ["--scan", scan, "--landmarks", landmarks, "--out", out, "--subdiv", "0",
                     "--add-shape-key-to", base_blend],
        "mode": ["--scan", scan, "--landmarks", landmarks, "--out", out, "--mode", "sideways"],
        "keep generic": ["--scan", scan, "--landmarks", landmarks, "--out", out, "--keep-generic", "scalp, beard"],
    }[case]
    (tmp_path / "bad.json").write_text('{"format": "head_recon.landmarks", "points": [1, 2]}')
    code, stdout, stderr = run(*args)
    lines = error_lines(stderr)
    assert code == 2, stdout + stderr
    assert len(lines) == 1, stderr
    assert "Traceback" not in stderr
    assert not os.path.exists(out)
    expected = {"missing scan": "none.ply", "bad landmarks": "bad.json", "missing argument": "--out",
                "topology": "topology differs", "mode": "sideways",
                "keep generic": "'beard', which the template has no vertex group of; it has: ears, neck, scalp"}[case]
    assert expected in lines[0]


OPENED = r"""
import json, sys
import bpy
blend, out = sys.argv[-2:]
bpy.ops.wm.open_mainfile(filepath=blend)
scene = bpy.context.scene
settings, options = scene.get("head_recon", {}), scene.get("head_recon_fit", {})
result = options.get("result_object")
views = []
for screen in bpy.data.screens:
    for area in screen.areas:
        if area.type == 'VIEW_3D':
            space = area.spaces.active
            views.append({"location": list(space.region_3d.view_location), "distance": space.region_3d.view_distance,
                          "colour_type": space.shading.color_type, "shading": space.shading.type})
scan = settings.get("scan_object")
facts = {"scan": scan.name if scan else None, "result": result.name if result else None,
         "landmarks_file": options.get("landmarks_file", ""), "message": options.get("message", ""),
         "selected": [o.name for o in scene.objects if o.select_get()],
         "active": bpy.context.view_layer.objects.active.name if bpy.context.view_layer.objects.active else None,
         "scan_hidden": scan.hide_get() if scan else None, "views": views,
         "centre": list(sum((result.matrix_world @ __import__("mathutils").Vector(c) for c in result.bound_box),
                            __import__("mathutils").Vector()) / 8.0) if result else None,
         "scan_scale": list(scan.scale) if scan else None}
with open(out, "w") as f:
    json.dump(facts, f)
"""


def test_saved_blend_opens_framed_with_the_panel_filled(base_blend, sample, tmp_path):
    script = tmp_path / "opened.py"
    script.write_text(OPENED)
    out = tmp_path / "opened.json"
    binary = bpy.app.binary_path
    if binary and os.path.basename(binary).startswith("blender"):
        cmd = [binary, "-b", "--factory-startup", "--python-exit-code", "1", "--python", str(script), "--"]
    else:
        cmd = [sys.executable, str(script)]
    environment = {k: v for k, v in os.environ.items() if not k.startswith("HEAD_RECON_")}
    result = subprocess.run(cmd + [base_blend, str(out)], capture_output=True, text=True, timeout=120,
                            env=environment)
    assert result.returncode == 0, result.stdout + result.stderr
    facts = json.loads(out.read_text())
    assert facts["scan"] == "face_scan" and facts["result"] == "face_scan head", facts
    assert facts["landmarks_file"] == os.path.abspath(sample[1]) and facts["message"].startswith("Fitted"), facts
    assert facts["selected"] == ["face_scan head"] and facts["active"] == "face_scan head", facts
    assert facts["scan_hidden"] and facts["scan_scale"] == pytest.approx([0.001] * 3), facts  # mm at real size
    assert facts["views"], "the .blend has a 3D Viewport"
    for view in facts["views"]:  # every 3D Viewport looks at the result, the heat map shown
        assert np.allclose(view["location"], facts["centre"], atol=1e-4), (view, facts["centre"])
        assert 0.05 < view["distance"] < 1.0, view
        assert view["shading"] == 'SOLID' and view["colour_type"] == 'VERTEX', view


# --- outputs and base files the command must refuse, checked before the fit ------------------------------------

def refused(code, stderr, *fragments):
    """Exit 2, one error line holding every fragment, no traceback."""
    lines = error_lines(stderr)
    assert code == 2, stderr[-3000:]
    assert len(lines) == 1 and "Traceback" not in stderr, stderr[-3000:]
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    return lines[0]


@pytest.fixture
def bad_landmarks(tmp_path):
    """A landmark file the fit refuses: an output error reported instead of it was found before the fit."""
    path = tmp_path / "late.json"
    path.write_text('{"format": "head_recon.landmarks", "points": [1, 2]}')
    return str(path)


@pytest.mark.parametrize("case", ["truncated", "text", "empty", "folder"])
def test_unreadable_base_blend_is_bad_input_naming_it(case, base_blend, sample, tmp_path):
    base = tmp_path / "broken.blend"
    data = open(base_blend, "rb").read()
    if case == "truncated":
        base.write_bytes(data[:len(data) // 2])
    elif case == "text":
        base.write_text("not a blend file\n")
    elif case == "empty":
        base.write_bytes(b"")
    else:
        base.mkdir()
    out = str(tmp_path / "out.blend")
    code, _, stderr = run("--scan", sample[0], "--landmarks", sample[1], "--out", out, "--add-shape-key-to", str(base))
    refused(code, stderr, str(base), "--add-shape-key-to")
    assert not os.path.exists(out)


def test_out_that_is_a_folder_is_refused_before_the_fit(sample, bad_landmarks, tmp_path):
    folder = tmp_path / "X.blend"
    folder.mkdir()
    (folder / "keep.txt").write_text("kept")
    code, _, stderr = run("--scan", sample[0], "--landmarks", bad_landmarks, "--out", str(folder))
    refused(code, stderr, str(folder), "is a folder")
    assert (folder / "keep.txt").read_text() == "kept"  # Blender's backup used to rename the folder to X.blend1
    assert sorted(os.listdir(tmp_path)) == ["X.blend", "late.json"]


@pytest.mark.parametrize("which", ["--scan", "--landmarks", "--add-shape-key-to"])
def test_out_that_is_an_input_is_refused(which, sample, base_blend, tmp_path):
    scan, landmarks = str(tmp_path / "scan.ply"), str(tmp_path / "landmarks.json")
    base = str(tmp_path / "base.blend")
    for source, copy in ((sample[0], scan), (sample[1], landmarks), (base_blend, base)):
        with open(source, "rb") as f, open(copy, "wb") as g:
            g.write(f.read())
    link = str(tmp_path / "link")  # the same file by another path
    os.symlink(str(tmp_path), link)
    out = {"--scan": scan, "--landmarks": landmarks, "--add-shape-key-to": base}[which].replace(str(tmp_path), link)
    before = open(out, "rb").read()
    args = ["--scan", scan, "--landmarks", landmarks, "--out", out]
    if which == "--add-shape-key-to":
        args += ["--add-shape-key-to", base]
    code, _, stderr = run(*args)
    refused(code, stderr, out, "it is the %s input" % which)
    assert open(out, "rb").read() == before


def mounted(folder, options, fill=False):
    """A shell prefix that runs a command in a private mount namespace with a tmpfs (mount -o OPTIONS) on
    `folder`, filled to the last byte when `fill`; skips the test where mounting is not allowed."""
    fill_command = ' && (dd if=/dev/zero of="$0/fill" bs=64k 2>/dev/null; true)' if fill else ""
    prefix = ["unshare", "--mount", "--propagation", "private", "sh", "-c",
              'mount -t tmpfs -o %s tmpfs "$0"%s && exec "$@"' % (options, fill_command), folder]
    try:
        probe = subprocess.run(prefix + ["true"], capture_output=True, text=True, timeout=30)
    except FileNotFoundError:
        pytest.skip("unshare(1) is missing: a tmpfs cannot be mounted for this test")
    if probe.returncode != 0:
        pytest.skip("mounting a tmpfs needs root in a mount namespace, not allowed here: " + probe.stderr.strip())
    return prefix


def run_mounted(prefix, *args):
    environment = {k: v for k, v in os.environ.items() if not k.startswith("HEAD_RECON_")}
    result = subprocess.run(prefix + command(*args), capture_output=True, text=True, timeout=300, env=environment)
    return result.returncode, result.stdout, result.stderr


def test_read_only_output_folder_is_refused_before_the_fit(sample, bad_landmarks, tmp_path):
    folder = tmp_path / "read_only"
    folder.mkdir()
    out = str(folder / "out.blend")
    if os.geteuid() == 0:
        prefix = mounted(str(folder), "ro,size=1m")
    else:
        folder.chmod(0o555)
        prefix = []
    code, _, stderr = run_mounted(prefix, "--scan", sample[0], "--landmarks", bad_landmarks, "--out", out)
    refused(code, stderr, out, "EROFS" if prefix else "EACCES")


def test_full_disk_is_refused_before_the_fit(sample, bad_landmarks, tmp_path):
    folder = tmp_path / "full"
    folder.mkdir()
    out = str(folder / "out.blend")
    prefix = mounted(str(folder), "size=1m", fill=True)
    code, _, stderr = run_mounted(prefix, "--scan", sample[0], "--landmarks", bad_landmarks, "--out", out)
    refused(code, stderr, out, "No space left on device (ENOSPC)")


def test_disk_full_at_the_save_says_enospc_and_leaves_nothing(sample, tmp_path):
    folder = tmp_path / "small"
    folder.mkdir()
    out = str(folder / "out.blend")
    listing = str(tmp_path / "listing.txt")
    prefix = mounted(str(folder), "size=256k")  # room for the check, not for the .blend
    # List the tmpfs from inside the namespace once the command is done: it is gone afterwards.
    prefix[6] = prefix[6].replace('exec "$@"', '"$@"; code=$?; ls -A "$0" > %s; exit $code' % listing)
    code, stdout, stderr = run_mounted(prefix, "--scan", sample[0], "--landmarks", sample[1], "--out", out)
    refused(code, stderr, out, "No space left on device (ENOSPC)")
    assert open(listing).read() == "", "no partial .blend or probe is left"
