"""Inputs for the Fit tests: the sample front range scan (its own grid tessellation, not the generic's) and its landmarks."""

import json
import os
import subprocess

import bpy
import numpy as np

from conftest import REPO
from head_recon.blender import fit, scan_import
from head_recon.core import native

SAMPLE_SCRIPT = os.path.join(REPO, "samples", "make_sample.py")


def make_sample(directory):
    """(scan .ply path, landmark .json path) written by samples/make_sample.py into `directory`."""
    directory = str(directory)
    scan = os.path.join(directory, "face_scan.ply")
    if not os.path.isfile(scan):
        subprocess.run(["/usr/bin/python3", SAMPLE_SCRIPT, directory], check=True, capture_output=True)
    return scan, os.path.join(directory, "face_landmarks.json")


def scene_with_sample(scene, sample):
    """Yields `scene` holding the imported sample scan as the scan, the Fit reading landmarks from its file into a new
    object; removes the result collections and any other collection the test added afterwards (a fixture body:
    `yield from`)."""
    scan_path, landmarks_path = sample
    collections = {c.name for c in bpy.data.collections}  # names: undo replaces the data-blocks
    scan = scan_import.import_scan(scan_path, scene.collection)
    scene.head_recon.scan_object = scan
    options = scene.head_recon_fit
    options.landmark_source = 'FILE'
    options.landmarks_file = landmarks_path
    options.add_to_existing = False
    options.target_object = None
    options.leave_out_group = ""
    options.keep_generic = set()
    options.message = ""
    yield scene
    # Result collections, and any other a test added (feature points).
    for collection in [c for c in bpy.data.collections if fit.RESULT_OF_PROP in c or c.name not in collections]:
        bpy.data.collections.remove(collection)


def make_expression(sample, directory, lift_mm=4.0, radius_mm=12.0):
    """(scan, landmarks) of a smile on the sample scan: the mouth corners drawn up and out by up to `lift_mm`,
    falling off over `radius_mm` (the sample is in mm), the corners' landmarks moved with them."""
    scan_path, landmarks_path = sample
    directory = str(directory)
    os.makedirs(directory, exist_ok=True)
    core = native.module()
    mesh = core.load_mesh(scan_path)
    V = np.array(mesh.V, dtype=np.float64)
    with open(landmarks_path) as f:
        data = json.load(f)
    points = {k: np.array(v, dtype=np.float64) for k, v in data["points"].items()}
    mouth = 0.5 * (points["mouth_corner_left"] + points["mouth_corner_right"])
    eyes = 0.5 * (points["eye_outer_corner_left"] + points["eye_outer_corner_right"])
    up = (eyes - mouth) / np.linalg.norm(eyes - mouth)
    for name in ("mouth_corner_left", "mouth_corner_right"):
        corner = points[name]
        out = (corner - mouth) / np.linalg.norm(corner - mouth)
        direction = (up + 0.5 * out) / np.linalg.norm(up + 0.5 * out)
        weight = np.exp(-np.sum((V - corner) ** 2, axis=1) / (2.0 * radius_mm ** 2))
        V += lift_mm * weight[:, None] * direction
        points[name] = corner + lift_mm * direction
        data["points"][name] = points[name].tolist()
    out_scan = os.path.join(directory, "smile_scan.ply")
    core.save_mesh(out_scan, core.Mesh(V, np.asarray(mesh.F, dtype=np.int32)))
    out_landmarks = os.path.join(directory, "smile_landmarks.json")
    with open(out_landmarks, "w") as f:
        json.dump(data, f, indent=1)
    return out_scan, out_landmarks
