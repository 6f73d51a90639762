"""Landmark detection (addon/head_recon/core/landmark_detect.py, scripts/head-recon-detect).

Runs under the Python that has mediapipe 0.10.14 (scripts/setup.sh installs it):
    /opt/head_recon/mediapipe/bin/python -m pytest tests/detect
The scans are the embedded sample's face scan (samples/make_sample.py: the generic head
deformed into another person, its own tessellation, 0.1 mm noise, mm, unknown pose), turned,
as a point cloud with no normals, and a sphere; no benchmark data.
"""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.realpath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "addon"))

from head_recon.core import feature_layout  # noqa: E402
from head_recon.core import landmark_detect as ld  # noqa: E402

pytest.importorskip("mediapipe", reason="mediapipe is not installed: bash scripts/setup.sh")

DETECT = os.path.join(ROOT, "scripts", "head-recon-detect")
CLI = os.path.join(os.environ.get("HEAD_RECON_BUILD_DIR", os.path.join(ROOT, "build")), "head-recon")
# points the detector must place well on the sample (the outline, brows and forehead depend
# on convention and are not held here). The sample's truth is the template's own points on
# the deformed generic head, whose conventions (nose wings, lip edges) differ from iBUG's by
# a few millimetres; 12 mm or more would be another feature (the eye corners are 30 mm apart).
INNER = ["eye_outer_corner_left", "eye_outer_corner_right", "eye_inner_corner_left", "eye_inner_corner_right",
         "nose_wing_left", "nose_wing_right", "mouth_corner_left", "mouth_corner_right", "upper_lip_center",
         "lower_lip_center", "nasion", "chin"]


def errors(det, truth, R=None, t=None):
    out = {}
    for n in INNER:
        p = truth[n] if R is None else truth[n] @ R.T + t
        out[n] = float(np.linalg.norm(det.points[n] - p))
    return out


def check_inner(e, label):
    values = np.array(list(e.values()))
    assert np.median(values) < 6.0, (label, e)
    assert values.max() < 12.0, (label, e)  # no point on another feature (they are 15 mm or more apart)
    assert max(e[n] for n in INNER[:4]) < 6.0, (label, e)


def test_sample_scan(nat, sample):
    out, truth = sample
    scan = ld.load_scan(str(out / "face_scan.ply"), nat)
    det = ld.detect(scan)
    assert det.method == "mediapipe"
    assert det.ibug68.shape == (68, 3) and np.isfinite(det.ibug68).all()
    assert set(feature_layout.layout_for().key_names) <= set(det.points)
    check_inner(errors(det, truth), "sample")
    assert all(0 <= c <= 1 for c in det.confidence.values())
    assert {"ear_top_left", "ear_top_right"} <= set(det.estimated)


def rotation(axis, degrees):
    a = np.radians(degrees)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * K @ K


@pytest.mark.parametrize("name,axis,degrees", [
    ("on its side", (0, 0, 1), 90), ("upside down", (0, 0, 1), 180), ("facing away", (0, 1, 0), 180),
    ("tilted", (1, 1, 0), 120)])
def test_turned_sample(nat, sample, name, axis, degrees):
    out, truth = sample
    mesh = nat.load_mesh(str(out / "face_scan.ply"))
    V = np.asarray(mesh.V)
    c = V.mean(0)
    ax = np.array(axis, dtype=float)
    R = rotation(ax / np.linalg.norm(ax), degrees)
    t = c - R @ c
    scan = ld.Scan(V @ R.T + t, np.asarray(mesh.F), native=nat)
    det = ld.detect(scan)
    assert det.method == "mediapipe", name
    check_inner(errors(det, truth, R, t), name)


def test_point_cloud_without_normals(nat, sample, tmp_path):
    out, truth = sample
    V = np.asarray(nat.load_mesh(str(out / "face_scan.ply")).V)
    path = tmp_path / "cloud.xyz"
    np.savetxt(path, V)
    scan = ld.load_scan(str(path), nat)
    assert scan.is_cloud
    det = ld.detect(scan)
    assert det.method == "mediapipe"
    e = errors(det, truth)
    # a cloud has no eye slit (the splats close it), so the eye corners are looser than a mesh's
    assert np.median(list(e.values())) < 8.0, e
    assert max(e.values()) < 14.0, e
    assert e["nasion"] < 9.0 and e["chin"] < 9.0, e


def sphere(nat, path):
    m = nat.Mesh()
    u, v = np.meshgrid(np.linspace(0, np.pi, 60)[1:-1], np.linspace(0, 2 * np.pi, 80, endpoint=False))
    V = np.stack([np.sin(u) * np.cos(v), np.sin(u) * np.sin(v), np.cos(u)], -1).reshape(-1, 3) * 90.0
    n_ring = 58
    F = []
    for i in range(80):
        for j in range(n_ring - 1):
            a, b = i * n_ring + j, ((i + 1) % 80) * n_ring + j
            F += [(a, b, b + 1), (a, b + 1, a + 1)]
    m.V = V
    m.F = np.array(F, dtype=np.int32)
    nat.save_mesh(str(path), m)
    return str(path)


def test_sphere_has_no_face(nat, tmp_path):
    scan = ld.load_scan(sphere(nat, tmp_path / "sphere.ply"), nat)
    with pytest.raises(ld.NoFaceFound, match="no face found"):
        ld.detect(scan)


def run(args, **kw):
    return subprocess.run([DETECT] + args, capture_output=True, text=True, **kw)


def test_script_writes_readable_landmark_files(nat, sample, tmp_path):
    out, truth = sample
    lj, ij, png = tmp_path / "l.json", tmp_path / "i.json", tmp_path / "p.png"
    p = run([str(out / "face_scan.ply"), "--out", str(lj), "--ibug68", str(ij), "--picture", str(png)])
    assert p.returncode == 0, p.stderr
    assert len(p.stdout.strip().splitlines()) == 1
    doc = json.load(open(lj))
    assert doc["detection"]["method"] == "mediapipe"
    assert set(doc["confidence"]) == set(doc["points"])
    t = nat.load_template(os.path.join(ROOT, "blend_templates"))
    a = nat.load_landmarks(str(lj), t)
    b = nat.load_landmarks(str(ij), t)
    assert len(b.points) == 68
    assert np.allclose(a.points["nose_tip"], b.points["nose_tip"])
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("case", ["missing", "garbage", "empty", "no folder", "no face"])
def test_script_bad_input(nat, sample, tmp_path, case):
    out, _ = sample
    scan, dest = str(out / "face_scan.ply"), str(tmp_path / "l.json")
    if case == "missing":
        scan = str(tmp_path / "nothing.ply")
    elif case == "garbage":
        (tmp_path / "g.ply").write_bytes(b"ply\nformat nonsense\n\x00\x01")
        scan = str(tmp_path / "g.ply")
    elif case == "empty":
        (tmp_path / "e.obj").write_text("")
        scan = str(tmp_path / "e.obj")
    elif case == "no folder":
        dest = str(tmp_path / "absent" / "l.json")
    elif case == "no face":
        scan = sphere(nat, tmp_path / "s.ply")
    p = run([scan, "--out", dest])
    assert p.returncode == 2, (case, p.stdout, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("head-recon-detect: error: "), (case, p.stderr)
    assert not os.path.exists(dest)


def test_missing_mediapipe_says_how_to_install(sample, tmp_path):
    out, _ = sample
    p = subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "scripts", "detect_landmarks.py"),
                        str(out / "face_scan.ply"), "--out", str(tmp_path / "l.json")], capture_output=True, text=True)
    if p.returncode == 0:
        pytest.skip("Debian's Python has mediapipe")
    assert p.returncode == 2
    assert "mediapipe is not installed" in p.stderr and "scripts/setup.sh" in p.stderr
    p = subprocess.run([DETECT, str(out / "face_scan.ply"), "--out", str(tmp_path / "l.json")],
                       capture_output=True, text=True, env=dict(os.environ, HEAD_RECON_MEDIAPIPE=str(tmp_path / "none")))
    assert p.returncode == 2 and "scripts/setup.sh" in p.stderr


@pytest.mark.skipif(not os.path.exists(CLI), reason="the CLI is not built")
def test_cli_fit_without_landmarks_on_no_face(nat, tmp_path):
    scan = sphere(nat, tmp_path / "s.ply")
    p = subprocess.run([CLI, "fit", "--scan", scan, "--out", str(tmp_path / "h.obj")], capture_output=True, text=True)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "no face found" in lines[0] and "--landmarks" in lines[0], p.stderr
    assert not (tmp_path / "h.obj").exists()


@pytest.mark.skipif(not os.path.exists(CLI), reason="the CLI is not built")
def test_cli_fit_without_landmarks_detects_them(sample, tmp_path):
    out, truth = sample
    head = tmp_path / "head.obj"
    report = tmp_path / "report.json"
    p = subprocess.run([CLI, "fit", "--scan", str(out / "face_scan.ply"), "--out", str(head), "--subdiv", "0",
                        "--report", str(report)], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert "by mediapipe" in p.stdout and p.stderr == "", (p.stdout, p.stderr)
    assert head.is_file() and (tmp_path / "head_landmarks.json").is_file() and (tmp_path / "head_ibug68.json").is_file()
    r = json.load(open(report))
    assert r["landmarks_detected"] is True and r["landmarks"].endswith("head_landmarks.json")
