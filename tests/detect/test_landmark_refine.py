"""The detector's two refinements (addon/head_recon/core/landmark_detect.py): the outline
search that moves the face-outline points out from MediaPipe's face oval to where the face
turns away, and the transfer that carries the template's own points onto the scan through
the template's MediaPipe points.

Runs under the Python that has mediapipe 0.10.14 (scripts/setup.sh installs it):
    /opt/head_recon/mediapipe/bin/python -m pytest tests/detect
Scans: an ellipsoid, the generic head moved, scaled and bent (the transfer's truth is known
there), the embedded sample; no benchmark data.
"""
import os
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.realpath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "addon"))

from head_recon.core import feature_layout  # noqa: E402
from head_recon.core import landmark_detect as ld  # noqa: E402

pytest.importorskip("mediapipe", reason="mediapipe is not installed: bash scripts/setup.sh")


@pytest.fixture(scope="module")
def layout():
    return feature_layout.layout_for()


def ellipsoid(radii, n_u=90, n_v=120):
    u, v = np.meshgrid(np.linspace(0, np.pi, n_u)[1:-1], np.linspace(0, 2 * np.pi, n_v, endpoint=False))
    V = np.stack([np.sin(u) * np.cos(v), np.sin(u) * np.sin(v), np.cos(u)], -1).reshape(-1, 3) * radii
    ring = n_u - 2
    F = []
    for i in range(n_v):
        for j in range(ring - 1):
            a, b = i * ring + j, ((i + 1) % n_v) * ring + j
            F += [(a, b, b + 1), (a, b + 1, a + 1)]
    return V, np.array(F, dtype=np.int64)


def test_outline_search_reaches_where_the_surface_turns_away(nat):
    # an ellipsoid facing the camera along -z (radii 70, 90, 60 mm); the "oval" points lie on
    # its front at 75% of the silhouette, as MediaPipe's oval lies inside a face's outline
    radii = np.array([70.0, 90.0, 60.0])
    V, F = ellipsoid(radii)
    scan = ld.Scan(V, F, native=nat)
    forward, up = np.array([0.0, 0.0, -1.0]), np.array([0.0, 1.0, 0.0])
    cam = ld._framing(scan, forward, up, 384, np.zeros(3), 220.0)
    rnd = ld.render(scan, cam, use_colours=False)
    a = np.linspace(np.pi * 1.05, np.pi * 1.95, 17)[::-1]  # right temple (image left) over the chin to the left
    x, y = 0.75 * radii[0] * np.cos(a), 0.75 * radii[1] * np.sin(a)
    oval = np.stack([x, y, radii[2] * np.sqrt(1 - 0.75 ** 2) * np.ones(17)], 1)
    nose = np.array([0.0, 0.0, radii[2]])
    out = ld._outline(rnd, oval, nose, 60.0, ld.DetectOptions())
    assert np.isfinite(out).all()
    # at the silhouette ellipse in the image: it stops where the depth falls more than
    # outline_jump (4.8 mm here) from one pixel (1.15 mm) to the next, 96-99% of the way out
    rim = np.sqrt((out[:, 0] / radii[0]) ** 2 + (out[:, 1] / radii[1]) ** 2)
    assert ((rim > 0.95) & (rim < 1.001)).all(), rim
    on = (out / radii) ** 2
    assert np.abs(np.sqrt(on.sum(1)) - 1).max() < 0.01
    # the oval itself was 25% inside: the search moved every point
    assert (np.linalg.norm(out[:, :2] - oval[:, :2], axis=1) > 10.0).all()


def test_outline_search_keeps_points_it_cannot_place(nat):
    V, F = ellipsoid(np.array([70.0, 90.0, 60.0]))
    scan = ld.Scan(V, F, native=nat)
    cam = ld._framing(scan, np.array([0.0, 0.0, -1.0]), np.array([0.0, 1.0, 0.0]), 256, np.zeros(3), 220.0)
    rnd = ld.render(scan, cam, use_colours=False)
    oval = np.full((17, 3), np.nan)
    assert np.isnan(ld._outline(rnd, oval, np.zeros(3), 60.0, ld.DetectOptions())).all()
    oval[:3] = [[-50.0, 0.0, 40.0], [-48.0, -20.0, 40.0], [-44.0, -40.0, 40.0]]
    # too few oval points to know which way is out
    assert np.isnan(ld._outline(rnd, oval, np.zeros(3), 60.0, ld.DetectOptions())).all()


def bent_template(layout, s=1000.0):
    """The generic head in mm, turned, moved and bent (a smooth map M), with M itself."""
    a = np.radians(35.0)
    R = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    t = np.array([12.0, -40.0, 300.0])

    def M(P):
        P = np.asarray(P, dtype=np.float64) * s
        P = P + np.stack([0.08 * P[:, 1] ** 2 / 100.0, 0.05 * P[:, 0], np.zeros(len(P))], 1)  # a bend and a shear
        return P @ R.T + t
    mesh = layout.template.mesh
    return M(mesh.V), np.asarray(mesh.F), M


def test_transfer_carries_the_template_points_onto_the_scan(nat, layout, tmp_path, monkeypatch):
    monkeypatch.setenv("HEAD_RECON_CACHE", str(tmp_path))
    T = ld.template_face_mesh(layout)
    assert T is not None and T.shape == (468, 3)
    assert np.isfinite(T).sum() > 400 * 3
    V, F, M = bent_template(layout)
    scan = ld.Scan(V, F, native=nat)
    rng = np.random.default_rng(3)
    good = np.isfinite(T).all(1)
    pts = np.full((468, 3), np.nan)
    pts[good] = M(T[good]) + rng.normal(scale=0.5, size=(good.sum(), 3))  # placement noise, mm
    conf = np.ones(468)
    names = ld._ibug_names(layout)
    want = M(np.array([ld._position(layout, names[i]) for i in range(68)]))
    got = ld._transfer(scan, layout, pts, conf, names, ld.DetectOptions())
    err = np.linalg.norm(got - want, axis=1)
    # the warp smooths the noise away (a warp that followed it, or bent the wrong way, would not)
    assert np.median(err) < 0.6 and err.max() < 2.0, err
    # unsure points carry nothing: with most points unsure, no transfer
    assert ld._transfer(scan, layout, pts, np.where(np.arange(468) < 30, 1.0, 0.0), names, ld.DetectOptions()) is None


def test_template_points_are_found_once_and_kept(layout, tmp_path, monkeypatch):
    monkeypatch.setenv("HEAD_RECON_CACHE", str(tmp_path))
    monkeypatch.setattr(ld, "_template_points", {})
    first = ld.template_face_mesh(layout)
    files = list(tmp_path.glob("template_face_mesh_*.npy"))
    assert len(files) == 1
    monkeypatch.setattr(ld, "_template_points", {})

    def no_detect(*a, **k):
        raise AssertionError("detected again")
    real_detect = ld.detect
    monkeypatch.setattr(ld, "detect", no_detect)
    np.testing.assert_array_equal(ld.template_face_mesh(layout), first)  # from the file
    # a damaged file is found again, and rewritten
    files[0].write_bytes(b"not an array")
    monkeypatch.setattr(ld, "_template_points", {})
    monkeypatch.setattr(ld, "detect", real_detect)
    np.testing.assert_allclose(ld.template_face_mesh(layout), first, equal_nan=True)
    assert np.load(files[0]).shape == (468, 3)


def test_unwritable_cache_keeps_the_points_in_memory(layout, tmp_path, monkeypatch):
    blocked = tmp_path / "file"
    blocked.write_text("a file where the cache folder would be")
    monkeypatch.setenv("HEAD_RECON_CACHE", str(blocked))
    monkeypatch.setattr(ld, "_template_points", {})
    assert ld.template_face_mesh(layout).shape == (468, 3)


def test_sample_brows_and_lips_follow_the_template(nat, sample):
    # the sample's truth is the template's own points on a deformed generic: the transferred
    # points (brows, lip centres) land on them; MediaPipe's brow rows alone are 5-10 mm off
    out, truth = sample
    scan = ld.load_scan(str(out / "face_scan.ply"), nat)
    det = ld.detect(scan)
    names = ld._ibug_names(feature_layout.layout_for())
    for name in ("brow_middle_left", "brow_middle_right", "upper_lip_center"):
        assert name in ld.TRANSFERRED
        e = float(np.linalg.norm(det.points[name] - truth[name]))
        assert e < 5.0, (name, e)
        i = [k for k, v in names.items() if v == name][0]
        np.testing.assert_allclose(det.points[name], det.transfer68[i])


def test_detection_without_the_template_points_keeps_mediapipes(nat, sample, monkeypatch):
    out, _ = sample
    monkeypatch.setattr(ld, "template_face_mesh", lambda layout, options=None: None)
    scan = ld.load_scan(str(out / "face_scan.ply"), nat)
    det = ld.detect(scan)
    assert det.method == "mediapipe" and det.transfer68 is None
    assert any(v["name"] == "template transfer" and not v["used"] for v in det.views)
    names = ld._ibug_names(feature_layout.layout_for())
    for i in range(17, 68):  # the outline search still runs on 0-16
        np.testing.assert_allclose(det.points[names[i]], det.direct68[i])
