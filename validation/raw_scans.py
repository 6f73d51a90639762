"""The benchmark's scans that have no ground truth: fitted as they come and looked at.

menpo3d's James (a raw partial face scan with 68 iBUG points) and MeshMonk's demo face (a
raw head-and-shoulders scan with 5 points) are fitted from their own landmark files, in
their own frames and units. There is no truth to compare with, so the figures are the
pipeline's own report (self-intersections, flips, topology, seconds, scan→result over
the whole scan) and scan→result over the face and the renders: the scan front and side, the result front,
side and back, and a heat map of each result vertex's distance to the scan.

Nothing of the benchmark folder is copied into the repository: the demo face's five
points are named at run time into a landmark file in the output folder.
"""
import os
import time

import numpy as np

# The demo face's DemoFaceLandmarks.csv, in file order (the subject's right has the
# smaller x: the scan looks down +z).
DEMOFACE_NAMES = ("eye_inner_corner_right", "eye_inner_corner_left", "nose_tip", "mouth_corner_right",
                  "mouth_corner_left")

SCANS = (
    {"name": "menpo3d_james", "scan": "menpo3d-james/james.obj", "landmarks": "menpo3d-james/james.ljson",
     "description": "menpo3d's James: a raw partial face scan (6,393 vertices, ~mm) with its 68 iBUG points."},
    {"name": "meshmonk_demoface", "scan": "meshmonk-demoface/DemoFace_10K.obj",
     "landmarks": "meshmonk-demoface/DemoFaceLandmarks.csv", "names": DEMOFACE_NAMES, "units": "mm",
     "description": "MeshMonk's demo face: a raw head-and-shoulders scan with collar and hair spikes "
                    "(10,000 vertices, mm) and 5 points (inner eye corners, nose tip, mouth corners); "
                    "the other 15 key points are the template's, carried by the similarity of the 5 and "
                    "snapped onto the scan, not adjusted."},
)


def available(bench):
    """The entries of SCANS whose files are in bench."""
    if not bench:
        return []
    return [s for s in SCANS
            if os.path.isfile(os.path.join(bench, s["scan"])) and os.path.isfile(os.path.join(bench, s["landmarks"]))]


def named_landmarks(csv_path, names, units, scan, out_path, snap_mm=20.0):
    """Writes the CSV's points (one x,y,z per line, in file order) with the given names as
    a head_recon landmark file, completed with the key points they do not give: the
    template's, carried onto the scan by the similarity of the given points and snapped
    onto the scan along their view (the first guess the add-on's feature-point empties
    start from, not adjusted by hand). Returns (out_path, names of the guessed points)."""
    from head_recon.core import feature_layout, native
    rows = [line.strip() for line in open(csv_path) if line.strip()]
    points = [[float(x) for x in row.split(",")] for row in rows]
    if len(points) != len(names):
        raise ValueError("%s has %d points, expected %d" % (csv_path, len(points), len(names)))
    given = dict(zip(names, points))
    layout = feature_layout.layout_for()
    to_generic = np.asarray(layout.registration(given).matrix())
    guessed = {n: p for n, p in layout.key_points_from(np.linalg.inv(to_generic)).items() if n not in given}
    surface = feature_layout.surface_of(np.asarray(scan.V), np.asarray(scan.F))
    order = sorted(guessed)
    snapped, _ = feature_layout.snap(surface, [guessed[n] for n in order],
                                     [layout.view_direction(n) for n in order], snap_mm)
    points_out = dict(given)
    points_out.update({n: [float(x) for x in p] for n, p in zip(order, snapped)})
    core = native.module()
    core.save_landmarks(out_path, core.Landmarks(points=points_out, units=units, source=csv_path))
    return out_path, order


def run_scan(core, template, bench, entry, out_dir, levels, with_render=True, resolution=600, ref=None):
    """Fits one scan; returns its summary entry (figures from the pipeline's report). ref:
    metrics.reference(core, template, levels), built here when not given."""
    case_dir = os.path.join(out_dir, "raw_scans", entry["name"])
    os.makedirs(case_dir, exist_ok=True)
    scan = core.load_mesh(os.path.join(bench, entry["scan"]))
    lm_path = os.path.join(bench, entry["landmarks"])
    guessed = []
    if "names" in entry:
        lm_path, guessed = named_landmarks(lm_path, entry["names"], entry["units"], scan,
                                           os.path.join(case_dir, "landmarks.json"))
    landmarks = core.load_landmarks(lm_path, template)
    start = time.perf_counter()
    options = core.FitOptions(subdivide=core.SubdivideOptions(levels=levels))
    mesh, fitted, rep = core.fit_head(scan, landmarks, template, options)
    seconds = time.perf_counter() - start
    core.save_mesh(os.path.join(case_dir, "result.obj"), mesh)
    from validation import metrics
    if ref is None:
        ref = metrics.reference(core, template, levels)
    facial = np.asarray(ref.labels)
    # Over the face: the scan points whose closest result point is on a facial face (a
    # head-and-shoulders scan's shoulders are no part of a head).
    over_face, _ = metrics.distances_over_face(core, np.asarray(scan.V), np.asarray(mesh.V), np.asarray(mesh.F),
                                               facial)
    result = {"name": entry["name"], "description": entry["description"], "seconds": seconds,
              "scan_vertices": int(np.asarray(scan.V).shape[0]), "report": rep, "guessed_key_points": guessed,
              "scan_to_result_face": metrics.stats(over_face)}
    if with_render:
        from validation import render
        surface = core.ScanSurface(np.asarray(scan.V), np.asarray(scan.F))
        distances = np.asarray(core.point_distances(np.asarray(mesh.V), surface))
        given = np.array([np.asarray(p) for p in landmarks.points.values()])
        paths = render.render_case(case_dir, entry["name"], np.asarray(scan.V), np.asarray(scan.F),
                                   np.asarray(mesh.V), np.asarray(mesh.F), distances, facial, given.mean(axis=0),
                                   resolution, given)
        result["images"] = [os.path.relpath(p, out_dir) for p in paths]
    return result


def run(core, template, bench, out_dir, names, levels, with_render=True, resolution=600, log=print, ref=None):
    """Every available raw scan (those in names, when given); returns the summary entries.
    levels: subdivision levels. ref: as run_scan's, shared by every scan."""
    results = []
    for entry in available(bench):
        if names and entry["name"] not in names:
            continue
        log("validate: %s (raw scan, no ground truth)" % entry["name"])
        try:
            results.append(run_scan(core, template, bench, entry, out_dir, levels, with_render, resolution, ref))
        except ValueError as error:  # InvalidInput: the scan or its landmarks cannot be fitted
            log("validate: %s could not be fitted: %s" % (entry["name"], error))
            results.append({"name": entry["name"], "description": entry["description"], "error": str(error)})
    return results


def markdown(raw):
    """The raw scans' section of summary.md."""
    if not raw:
        return ""
    out = ["## Scans without ground truth\n",
           "Fitted from their own landmark files, in their own frames and units (mm). Over the face: the scan "
           "points whose closest result point is on the face; the whole scan also holds hair, neck and "
           "shoulders. The heat map is each result vertex's distance to the scan "
           "(blue 0 to red 2 mm and beyond, grey off the face).\n",
           "| scan | scan→result over the face, mean / P95 (points) | scan→result, whole scan, mean / P95 | "
           "self-intersections | flips | topology | s |",
           "|---|---|---|---|---|---|---|"]
    for r in raw:
        if "error" in r:
            out.append("| %s | not fitted: %s | | | | | |" % (r["name"], r["error"]))
            continue
        rep, face = r["report"], r["scan_to_result_face"]
        out.append("| %s | %.3f / %.3f (%d) | %.3f / %.3f | %d | %d | %s | %.2f |" % (
            r["name"], face["mean"], face["p95"], face["count"], rep["scan_to_result"]["mean"],
            rep["scan_to_result"]["p95"], rep["self_intersections"]["after"], rep["flipped_triangles"]["after"],
            "identical" if rep["topology_identical"] else "DIFFERENT", r["seconds"]))
    for r in raw:
        out.append("\n### %s\n\n%s\n" % (r["name"], r["description"]))
        if r.get("images"):
            out.append(" ".join("![%s](%s)" % (img, img) for img in r["images"]))
    return "\n".join(out) + "\n"
