"""Detect Landmarks in the add-on, and scripts/fit_blend.py without a landmark file.

The detector runs in the Python that has mediapipe (scripts/setup.sh installs it into
/opt/head_recon/mediapipe); without it these tests are skipped, except the ones that check
the message saying how to install it and where the detection is saved. The embedded
samples (samples/make_sample.py) give a face scan in millimetres and an unknown pose
(face_scan.ply) and a head-like surface with no face on it (scan.ply: the detector falls
back to the geometry).
"""

import json
import os
import subprocess

import bpy
import numpy as np
import pytest
from mathutils import Vector

from conftest import needs_blender_binary
from head_recon.blender import detect, feature_empties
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
    # the ears of a front scan are the detector's estimates: given, marked for checking
    assert {"ear_top_left", "ear_top_right"} <= set(feature_empties.review_points(collection))
    assert feature_empties.estimated_points(collection) == []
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


@pytest.fixture(scope="module")
def samples(tmp_path_factory):
    """The embedded samples' folder (face_scan.ply, scan.ply)."""
    out = tmp_path_factory.mktemp("samples")
    subprocess.run(["/usr/bin/python3", os.path.join(REPO, "samples", "make_sample.py"), str(out)], check=True,
                   capture_output=True)
    return out


def detect_sample(scene, path):
    """Imports a scan file and presses Detect Landmarks; returns (scan, collection, the saved detection)."""
    scene.head_recon_fit.message, scene.head_recon_fit.message_is_error = "", False
    assert bpy.ops.head_recon.import_scan(filepath=str(path)) == {'FINISHED'}
    assert bpy.ops.head_recon.detect_landmarks() == {'FINISHED'}
    scan = scene.head_recon.scan_object
    with open(bpy.path.abspath(scene.head_recon.landmarks_file)) as f:
        doc = json.load(f)
    return scan, feature_empties.points_collection(scan), doc


@needs_detector
def test_unsure_detected_points_are_given_to_the_fit_marked_for_checking(points_scene, samples):
    layout = feature_layout.layout_for()
    scan, collection, doc = detect_sample(points_scene, samples / "face_scan.ply")
    unsure = set(doc["review"]) | set(doc["estimated"])
    review = set(feature_empties.review_points(collection))
    # On the sample the detector is unsure of 11 key points, the mouth corners and the chin among them.
    assert {"mouth_corner_left", "mouth_corner_right", "chin"} <= review
    assert review == unsure & set(layout.key_names)
    # None of them is estimated: every key point the detector placed goes to the fit where it placed it.
    assert feature_empties.estimated_points(collection) == []
    given = feature_empties.landmarks_from_empties(points_scene)
    assert set(layout.key_names) <= set(given)
    for name in layout.key_names:
        assert np.allclose(given[name], doc["points"][name], atol=1e-9), name
    # The others are not marked.
    marked = {o[feature_empties.POINT_PROP] for o in collection.objects if o.get(feature_empties.REVIEW_PROP)}
    assert marked == review


@needs_detector
def test_a_fallback_detection_places_every_point_for_checking_and_stands_the_scan_up(points_scene, samples):
    layout = feature_layout.layout_for()
    scan, collection, doc = detect_sample(points_scene, samples / "scan.ply")
    assert doc["detection"]["method"] == "geometric"
    assert feature_empties.review_points(collection) == sorted(layout.key_names)
    assert feature_empties.estimated_points(collection) == []
    assert set(layout.key_names) <= set(feature_empties.landmarks_from_empties(points_scene))
    message = points_scene.head_recon_fit.message
    assert "geometric" in message and "20 marked (check)" in message, message
    # stood up: the face looks to -y (Blender's front view), as the generic head does
    P = {n: np.array(scan.matrix_world @ Vector(p)) for n, p in feature_empties.landmarks_from_empties(points_scene).items()}
    across = P["eye_outer_corner_left"] - P["eye_outer_corner_right"]
    assert across[0] > 0.8 * np.linalg.norm(across)
    assert bpy.ops.head_recon.stand_scan_up() == {'FINISHED'}


@needs_detector
def test_moving_a_point_to_check_clears_its_mark(points_scene, samples):
    scan, collection, _ = detect_sample(points_scene, samples / "face_scan.ply")
    empties = {o[feature_empties.POINT_PROP]: o for o in collection.objects}
    assert "mouth_corner_left" in feature_empties.review_points(collection)
    before = set(feature_empties.review_points(collection))
    corner = empties["mouth_corner_left"]
    corner.location = corner.location + scan.matrix_world.to_3x3().inverted() @ Vector((0.001, 0.0, 0.0))
    bpy.context.view_layer.update()
    assert set(feature_empties.review_points(collection)) == before - {"mouth_corner_left"}
    assert feature_empties.REVIEW_PROP not in corner


@needs_detector
def test_the_detection_is_kept_beside_the_scan_file_and_the_panel_says_where(points_scene, samples):
    assert not bpy.data.filepath  # an unsaved .blend: Blender's temporary folder goes when it quits
    scan, collection, doc = detect_sample(points_scene, samples / "face_scan.ply")
    saved = str(samples / "face_scan_landmarks.json")
    assert bpy.path.abspath(points_scene.head_recon.landmarks_file) == saved
    assert doc["detection"]["scan"] == "face_scan"
    assert os.path.isfile(samples / "face_scan_ibug68.json")
    options = points_scene.head_recon_fit
    assert not options.message_is_error
    review = len(feature_empties.review_points(collection))
    for part in ("Detected 20 of 20 key points on 'face_scan'", "placed 138 feature points",
                 f"{review} marked (check)", "saved " + saved):
        assert part in options.message, options.message


@needs_detector
def test_detection_without_a_face_says_so_in_the_panel(points_scene, tmp_path):
    points_scene.head_recon_fit.message = ""
    u, v = np.meshgrid(np.linspace(0.05, np.pi - 0.05, 40), np.linspace(0, 2 * np.pi, 60, endpoint=False))
    V = np.stack([np.sin(u) * np.cos(v), np.sin(u) * np.sin(v), np.cos(u)], -1).reshape(-1, 3) * 0.1
    F = [(i * 40 + j, ((i + 1) % 60) * 40 + j, ((i + 1) % 60) * 40 + j + 1) for i in range(60) for j in range(39)]
    assert bpy.ops.head_recon.import_scan(filepath=write_mesh(tmp_path / "ball.ply", V, np.array(F))) == {'FINISHED'}
    with pytest.raises(RuntimeError, match="no face found"):
        bpy.ops.head_recon.detect_landmarks()
    options = points_scene.head_recon_fit
    assert options.message_is_error and "no face found" in options.message, options.message


def test_without_a_scan_file_or_a_saved_blend_the_detection_goes_to_the_user_folder(points_scene, monkeypatch,
                                                                                    tmp_path, scan_file):
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert bpy.ops.head_recon.import_scan(filepath=scan_file[0]) == {'FINISHED'}
    scan = points_scene.head_recon.scan_object
    assert detect.output_folder(scan) == os.path.dirname(scan_file[0])
    del scan[detect.SOURCE_PROP]  # a scan made in Blender, not imported
    folder = str(tmp_path / "home" / "head_recon")
    assert detect.output_paths(scan) == (os.path.join(folder, "face_scan_landmarks.json"),
                                         os.path.join(folder, "face_scan_ibug68.json"))
    assert os.path.isdir(folder)
    scan[detect.SOURCE_PROP] = str(tmp_path / "gone" / "face_scan.ply")  # imported from a folder since removed
    assert detect.output_folder(scan) == folder


@needs_blender_binary
def test_with_a_saved_blend_and_no_scan_file_the_detection_goes_beside_the_blend(tmp_path):
    code = (f"import sys; sys.path.insert(0, {os.path.join(REPO, 'addon')!r}); import bpy, head_recon; "
            f"bpy.ops.wm.save_as_mainfile(filepath={str(tmp_path / 'work.blend')!r}); "
            "from head_recon.blender import detect; "
            "print('FOLDER=' + detect.output_folder(bpy.data.objects['Cube']))")
    p = subprocess.run([bpy.app.binary_path, "-b", "--factory-startup", "--python-exit-code", "1",
                        "--python-expr", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr
    assert f"FOLDER={tmp_path}" in p.stdout.splitlines(), p.stdout
