"""Detect Landmarks on a scan object: the mesh goes to the detector (core/detect_cli.py, run in
the Python that has mediapipe) as a PLY, and its points come back as the key points to place.

Key points the detector is unsure of (confidence under core.landmark_detect.REVIEW_BELOW)
and those it estimated come back as `estimated`, so the empties are marked for review like
the points a landmark file lacked (pins.py draws them dimmer, "(est.)").
"""

import os
import tempfile

import bpy
import numpy as np

from ..core import detect_cli, landmark_detect, native
from ..core.errors import InputError
from .feature_empties import LandmarkPoints
from .mesh import mesh_to_arrays


def output_paths(scan):
    """Where the detection is kept: beside the saved .blend, else in Blender's temporary folder."""
    folder = os.path.dirname(bpy.data.filepath) if bpy.data.filepath else (bpy.app.tempdir or tempfile.gettempdir())
    stem = bpy.path.clean_name(scan.name)
    return (os.path.join(folder, stem + "_landmarks.json"), os.path.join(folder, stem + "_ibug68.json"))


def _triangles(F):
    F = np.asarray(F)
    if F.shape[1] == 3:
        return F.astype(np.int32)
    quads = F[:, 3] >= 0
    return np.vstack([F[:, :3], F[quads][:, [0, 2, 3]]]).astype(np.int32)


def detect_on_scan(scan, layout, json_path=None, ibug_path=None):
    """(LandmarkPoints in the scan's own frame, the detection document) for a scan object.

    Raises InputError (with the detector's message) when no face is found or the scan is
    unusable; DetectorMissing when mediapipe is not installed (saying how to install it).
    """
    V, F = mesh_to_arrays(scan)
    if len(V) < 3:
        raise InputError(f"The scan '{scan.name}' has {len(V)} vertices: a face needs a surface.")
    if json_path is None:
        json_path, ibug_path = output_paths(scan)
    nat = native.module()
    with tempfile.TemporaryDirectory(prefix="head_recon_detect_") as tmp:
        path = os.path.join(tmp, "scan.ply")
        mesh = nat.Mesh()
        mesh.V = np.asarray(V, dtype=np.float64)
        if len(F):
            mesh.F = _triangles(F)
        native.call("save_mesh", path, mesh)
        doc = detect_cli.run_detector(path, json_path, ibug_path)
    doc["detection"]["scan"] = scan.name
    landmark_detect.write_json_atomic(json_path, doc)
    points = LandmarkPoints((n, np.asarray(p, dtype=np.float64)) for n, p in doc["points"].items()
                            if n in layout.index)
    review = set(doc.get("review", ())) | set(doc.get("estimated", ()))
    points.estimated = {n for n in layout.key_names if n in review or n not in points}
    missing = [n for n in layout.key_names if n not in points]
    if missing:
        raise InputError(f"The detection has no {', '.join(missing)}: place them by hand.")
    return points, doc
