"""Inputs for the Fit tests: the sample front range scan (its own grid tessellation, not the generic's) and its landmarks."""

import os
import subprocess

import bpy

from conftest import REPO
from head_recon.blender import fit, scan_import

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
    options.message = ""
    yield scene
    # Result collections, and any other a test added (feature points).
    for collection in [c for c in bpy.data.collections if fit.RESULT_OF_PROP in c or c.name not in collections]:
        bpy.data.collections.remove(collection)
