"""Inputs for the Fit tests: the sample front range scan (its own grid tessellation, not the generic's) and its landmarks."""

import os
import subprocess

from conftest import REPO

SAMPLE_SCRIPT = os.path.join(REPO, "samples", "make_sample.py")


def make_sample(directory):
    """(scan .ply path, landmark .json path) written by samples/make_sample.py into `directory`."""
    directory = str(directory)
    scan = os.path.join(directory, "face_scan.ply")
    if not os.path.isfile(scan):
        subprocess.run(["/usr/bin/python3", SAMPLE_SCRIPT, directory], check=True, capture_output=True)
    return scan, os.path.join(directory, "face_landmarks.json")
