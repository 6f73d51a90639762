"""Detect Landmarks in the add-on, and scripts/fit_blend.py without a landmark file.

The detector runs in the Python that has mediapipe (scripts/setup.sh installs it into
/opt/head_recon/mediapipe); without it these tests are skipped, except the one that checks
the message saying how to install it.
"""

import os
import subprocess

import bpy
import numpy as np
import pytest

from head_recon.blender import feature_empties
from head_recon.core import detect_cli, feature_layout
from points_scans import points_scene, scan_file, write_mesh  # noqa: F401 (fixtures)

HAVE_DETECTOR = os.path.isfile(detect_cli.mediapipe_python())
needs_detector = pytest.mark.skipif(not HAVE_DETECTOR, reason="mediapipe is not installed: bash scripts/setup.sh")
REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.realpath(__file__))))
INNER = ["eye_outer_corner_left", "eye_outer_corner_right", "eye_inner_corner_left", "eye_inner_corner_right",
         "nose_wing_left", "nose_wing_right", "mouth_corner_left", "mouth_corner_right", "upper_lip_center",
         "lower_lip_center", "nasion"]


def positions(scan, names):
    collection = feature_empties.points_collection(scan)
    empties = {o[feature_empties.POINT_PROP]: o for o in collection.objects}
    return np.array([tuple(empties[n].location) for n in names])


@needs_detector
def test_detect_places_every_key_point(points_scene, scan_file, tmp_path):
    path, _, _, truth = scan_file
    layout = feature_layout.layout_for()
    assert bpy.ops.head_recon.import_scan(filepath=path) == {'FINISHED'}
    assert bpy.ops.head_recon.detect_landmarks() == {'FINISHED'}
    scan = points_scene.head_recon.scan_object
    collection = feature_empties.points_collection(scan)
    assert collection is not None
    P = positions(scan, layout.key_names)
    assert np.isfinite(P).all()
    err = {n: np.linalg.norm(positions(scan, [n])[0] - truth[layout.index[n]]) for n in INNER}
    assert np.median(list(err.values())) < 0.004, err  # metres: the scan is in the template's units
    assert max(err.values()) < 0.012, err
    # the ears of a front scan are estimates: marked for review
    assert {"ear_top_left", "ear_top_right"} <= set(feature_empties.estimated_points(collection))
    saved = bpy.path.abspath(points_scene.head_recon.landmarks_file)
    assert os.path.isfile(saved) and saved.endswith("_landmarks.json")


def test_detect_without_mediapipe_says_how_to_install(points_scene, scan_file, monkeypatch, tmp_path):
    path, _, _, _ = scan_file
    monkeypatch.setenv(detect_cli.MEDIAPIPE_ENV, str(tmp_path / "absent"))
    assert bpy.ops.head_recon.import_scan(filepath=path) == {'FINISHED'}
    with pytest.raises(RuntimeError, match="mediapipe is not installed.*setup.sh"):
        bpy.ops.head_recon.detect_landmarks()
    assert feature_empties.points_collection(points_scene.head_recon.scan_object) is None


@needs_detector
def test_detect_on_a_sphere_says_no_face(points_scene, tmp_path):
    u, v = np.meshgrid(np.linspace(0.05, np.pi - 0.05, 40), np.linspace(0, 2 * np.pi, 60, endpoint=False))
    V = np.stack([np.sin(u) * np.cos(v), np.sin(u) * np.sin(v), np.cos(u)], -1).reshape(-1, 3) * 0.1
    F = []
    for i in range(60):
        for j in range(39):
            a, b = i * 40 + j, ((i + 1) % 60) * 40 + j
            F += [(a, b, b + 1), (a, b + 1, a + 1)]
    path = write_mesh(tmp_path / "sphere.ply", V, np.array(F))
    assert bpy.ops.head_recon.import_scan(filepath=path) == {'FINISHED'}
    with pytest.raises(RuntimeError, match="no face found"):
        bpy.ops.head_recon.detect_landmarks()


def _fit_blend(args):
    return subprocess.run([bpy.app.binary_path, "-b", "--factory-startup", "-P",
                           os.path.join(REPO, "scripts", "fit_blend.py"), "--"] + args,
                          capture_output=True, text=True, timeout=600)


@needs_detector
@pytest.mark.skipif(not bpy.app.binary_path or "python" in os.path.basename(bpy.app.binary_path),
                    reason="needs the blender executable")
def test_fit_blend_without_landmarks_detects_them(tmp_path):
    subprocess.run(["/usr/bin/python3",
                    os.path.join(REPO, "samples", "make_sample.py"), str(tmp_path)], check=True, capture_output=True)
    out = tmp_path / "head.blend"
    p = _fit_blend(["--scan", str(tmp_path / "face_scan.ply"), "--out", str(out), "--subdiv", "0"])
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    assert out.is_file() and (tmp_path / "head_landmarks.json").is_file()
    assert "landmarks detected by mediapipe" in p.stdout
