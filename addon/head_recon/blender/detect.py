"""Detect Landmarks on a scan object: the mesh goes to the detector (core/detect_cli.py, run in
the Python that has mediapipe) as a PLY, and its points come back as the key points to place.

Every key point the detector places is given to the fit as placed. Those it is unsure of
(confidence under core.landmark_detect.REVIEW_BELOW, and those it estimated itself, such as the
ear tops of a face scan) come back in `review`: their empties are marked for checking
(feature_empties.REVIEW_PROP, drawn "(check)" by pins.py) until the artist moves them. Only key
points the detection lacks are `estimated` (estimated from the others, as for a landmark file
that lacks them).

The detection is kept in a folder that outlives the session (output_folder): beside the scan's
source file, else beside the saved .blend, else in ~/head_recon/.
"""

import os
import tempfile
from dataclasses import dataclass

import bpy
import numpy as np

from ..core import detect_cli, landmark_detect, native
from ..core.errors import InputError
from .feature_empties import LandmarkPoints, complete_key_points
from .mesh import mesh_to_arrays

SOURCE_PROP = "head_recon_source"  # the file a scan was imported from (scan_import.import_scan sets it)
USER_FOLDER = os.path.join("~", "head_recon")  # the last resort: a per-user folder that is kept


def _writable_folder(folder):
    return bool(folder) and os.path.isdir(folder) and os.access(folder, os.W_OK | os.X_OK)


def output_folder(scan):
    """Where a scan's detection is written: beside the file it was imported from (the scan's
    "head_recon_source"), else beside the saved .blend, else ~/head_recon/ (created), whichever
    is first a writable folder. Raises InputError when none is."""
    source = scan.get(SOURCE_PROP, "")
    candidates = [os.path.dirname(bpy.path.abspath(source)) if source else "",
                  os.path.dirname(bpy.data.filepath) if bpy.data.filepath else ""]
    for folder in candidates:
        if _writable_folder(folder):
            return folder
    folder = os.path.expanduser(USER_FOLDER)
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as exc:
        raise InputError(f"No folder to save the detection in: {folder} cannot be made ({exc.strerror}).") from None
    if not _writable_folder(folder):
        raise InputError(f"No folder to save the detection in: {folder} is not writable.")
    return folder


def output_paths(scan):
    """(landmark JSON, iBUG-68 JSON): <scan name>_landmarks.json and _ibug68.json in output_folder(scan)."""
    folder = output_folder(scan)
    stem = bpy.path.clean_name(scan.name)
    return (os.path.join(folder, stem + "_landmarks.json"), os.path.join(folder, stem + "_ibug68.json"))


def _triangles(F):
    F = np.asarray(F)
    if F.shape[1] == 3:
        return F.astype(np.int32)
    quads = F[:, 3] >= 0
    return np.vstack([F[:, :3], F[quads][:, [0, 2, 3]]]).astype(np.int32)


@dataclass
class Detected:
    """What detect_on_scan found: the points to place, the detection document and where it was written."""
    points: LandmarkPoints  # name -> xyz in the scan's frame; .review and .estimated name key points
    doc: dict               # the detection JSON (core.landmark_detect.detection_json)
    json_path: str          # the landmark JSON written
    ibug_path: str          # the iBUG-68 list written, or "" (the geometric fallback has none)


def points_from_detection(doc, layout):
    """LandmarkPoints from a detection document: the points the template knows, every key point.

    `review` holds the key points to check (doc's review and estimated lists); `estimated` the
    key points the document lacks, completed from the others (template rule, else the
    registration). Raises InputError when too few are given to complete them.
    """
    given = {n: np.asarray(p, dtype=np.float64) for n, p in doc["points"].items() if n in layout.index}
    missing = [n for n in layout.key_names if n not in given]
    if missing:
        try:
            completed = complete_key_points(given, layout)
        except InputError as exc:
            raise InputError(f"The detection has no {', '.join(missing)} and too little to estimate them ({exc}): "
                             f"place the points by hand.") from None
    else:
        completed = given
    points = LandmarkPoints(completed)
    points.estimated = frozenset(missing)
    unsure = set(doc.get("review", ())) | set(doc.get("estimated", ()))
    points.review = frozenset(n for n in layout.key_names if n in unsure and n in given)
    return points


def detect_on_scan(scan, layout, json_path=None, ibug_path=None):
    """Runs the detector on a scan object; returns a Detected (points in the scan's own frame).

    Writes the detection to json_path and ibug_path (default: output_paths(scan)). Raises
    InputError (with the detector's message) when no face is found or the scan is unusable;
    DetectorMissing when mediapipe is not installed (saying how to install it).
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
        before = _mtime(ibug_path)
        doc = detect_cli.run_detector(path, json_path, ibug_path)
    doc["detection"]["scan"] = scan.name
    landmark_detect.write_json_atomic(json_path, doc)
    points = points_from_detection(doc, layout)
    written = ibug_path and _mtime(ibug_path) not in (None, before)
    return Detected(points, doc, json_path, ibug_path if written else "")


def _mtime(path):
    try:
        return os.stat(path).st_mtime_ns if path else None
    except OSError:
        return None
