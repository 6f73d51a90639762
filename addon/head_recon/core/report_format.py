"""The fit report for people: units, short panel lines, and the fit-error heat map colours (no bpy)."""

import json
import math

import numpy as np

# Heat map ramp, 0 -> 1: blue, cyan, green, yellow, red (linear RGB).
RAMP = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 1.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
NO_SCAN_COLOUR = (0.35, 0.35, 0.35, 1.0)  # vertices the fine fit left alone, farther than the ramp's end
TEMPLATE_UNITS_IN_MM = {"m": 1000.0, "cm": 10.0, "mm": 1.0}
STAGE_LABELS = {
    "fill_holes": "Fill holes", "reconstruct": "Reconstruct", "register": "Register",
    "feature_points": "Feature points", "rough_fit": "Rough fit", "subdivide": "Subdivide",
    "nonrigid_fit": "Non-rigid fit", "fine_fit": "Fine fit", "seam_smoothing": "Seam smoothing", "repair": "Repair",
    "measure": "Measure",
}


def scan_unit_mm(report, template_units="m"):
    """Millimetres per scan unit, from the registration scale (scan -> template units).

    The template is life-size, so the scale says the scan's unit up to the subject's own
    size; it is rounded to the nearest power of ten (mm, cm, dm, m), which is what
    scanners write. Returns 1.0 when the report has no usable scale.
    """
    per_template_unit = TEMPLATE_UNITS_IN_MM.get(template_units or "m", 1000.0)
    scale = float(report.get("registration", {}).get("scale", 0.0) or 0.0)
    if not math.isfinite(scale) or scale <= 0:
        return 1.0
    return 10.0 ** round(math.log10(scale * per_template_unit))


def heat_map_colours(distances_mm, max_mm, fitted=None):
    """#V by 4 RGBA (linear, alpha 1): distance 0 blue through cyan, green, yellow to red at max_mm and beyond.

    distances_mm: #V distances to the scan in millimetres (inf where unknown). A vertex
    the fine fit did not move onto the scan (fitted == 0) and farther than max_mm has no
    scan under it and is grey, so the back of the head does not read as a fit error.
    Raises ValueError unless max_mm > 0.
    """
    if not max_mm > 0:
        raise ValueError(f"The heat map's range must be positive, got {max_mm} mm.")
    d = np.asarray(distances_mm, dtype=np.float64)
    t = np.clip(np.nan_to_num(d / max_mm, nan=1.0, posinf=1.0), 0.0, 1.0) * (len(RAMP) - 1)
    low = np.minimum(t.astype(np.int64), len(RAMP) - 2)
    w = (t - low)[:, None]
    rgba = np.ones((len(d), 4), dtype=np.float64)
    rgba[:, :3] = RAMP[low] * (1.0 - w) + RAMP[low + 1] * w
    if fitted is not None:
        no_scan = (np.asarray(fitted) == 0) & ~(d <= max_mm)
        rgba[no_scan] = NO_SCAN_COLOUR
    return rgba


def _mm(value, unit_mm):
    return f"{float(value) * unit_mm:.2f} mm"


# What a good fit reaches on a clean scan (mm, counts); a figure over its target is a warning in the panel.
# The scan's own noise (0.1-0.3 mm) sets the floor of the distances.
TARGETS_MM = {"scan_to_result_mean": 0.3, "scan_to_result_p95": 1.0, "landmark": 1.0}
# A fit warns when more than this share of the scan is not followed (scan_unfollowed):
# shoulders, hair, a collar or a prop the head has no surface for, to leave out or crop.
UNFOLLOWED_SHARE = 0.01


def unfollowed(report):
    """(share of the scan, distance in scan units) the result does not follow, or None without the figure."""
    d = report.get("scan_unfollowed") or {}
    if not d.get("of"):
        return None
    return int(d["count"]) / int(d["of"]), float(d["distance"])


def quality(report, unit_mm=1.0, max_residuals=3):
    """(label, value, over_target) rows for the panel, quality first: distances, landmark residuals, intersections,
    flipped triangles, topology. Distances in mm; the `max_residuals` worst landmarks are listed by name."""
    rows = []
    d = report.get("scan_to_result")
    if d:
        rows.append(("Scan→result", f"{_mm(d['mean'], unit_mm)} mean",
                     float(d["mean"]) * unit_mm > TARGETS_MM["scan_to_result_mean"]))
        rows.append(("", f"{float(d['p95']) * unit_mm:.2f} p95, {float(d['max']) * unit_mm:.1f} max",
                     float(d["p95"]) * unit_mm > TARGETS_MM["scan_to_result_p95"]))
    d = report.get("result_to_scan")
    if d:
        rows.append(("Result→scan", f"{_mm(d['mean'], unit_mm)} mean", False))
    share = unfollowed(report)
    if share is not None:
        rows.append(("Not followed", f"{100 * share[0]:.1f}% of the scan > {share[1] * unit_mm:.0f} mm",
                     share[0] > UNFOLLOWED_SHARE))
    residuals = report.get("landmark_residuals", {})
    if residuals:
        values = np.array(list(residuals.values()), dtype=np.float64) * unit_mm
        rows.append(("Landmarks", f"{values.mean():.2f} mm mean", False))
        rows.append(("", f"{values.max():.2f} max", values.max() > TARGETS_MM["landmark"]))
        worst = sorted(residuals.items(), key=lambda item: -item[1])[:max_residuals]
        for name, value in worst:
            rows.append(("  " + name, _mm(value, unit_mm), float(value) * unit_mm > TARGETS_MM["landmark"]))
    estimated = report.get("estimated_key_points") or []
    if estimated:
        rows.append(("Estimated", ", ".join(estimated), False))
    left_out = report.get("scan_left_out")
    if left_out:
        rows.append(("Left out", f"{int(left_out['vertices'])} scan vertices ('{left_out['group']}')", False))
    kept = report.get("kept_generic")
    if kept:
        rows.append(("Kept generic", ", ".join(kept), False))
    for key, label in (("self_intersections", "Intersections"), ("flipped_triangles", "Flipped")):
        d = report.get(key)
        if d is not None:
            after = int(d.get("after", 0))
            rows.append((label, f"{after} ({d.get('before_repair', 0)} repaired)", after > 0))
    if "topology_identical" in report:
        same = bool(report["topology_identical"])
        rows.append(("Topology", "as template" if same else "CHANGED", not same))
    return rows


def warnings(report, unit_mm=1.0):
    """One short line per figure over its target (empty when the fit meets them all)."""
    out = []
    d = report.get("scan_to_result") or {}
    if d and float(d["mean"]) * unit_mm > TARGETS_MM["scan_to_result_mean"]:
        out.append(f"Scan→result mean {_mm(d['mean'], unit_mm)} is over {TARGETS_MM['scan_to_result_mean']} mm")
    if d and float(d["p95"]) * unit_mm > TARGETS_MM["scan_to_result_p95"]:
        out.append(f"Scan→result p95 {_mm(d['p95'], unit_mm)} is over {TARGETS_MM['scan_to_result_p95']} mm")
    share = unfollowed(report)
    if share is not None and share[0] > UNFOLLOWED_SHARE:
        out.append(f"{100 * share[0]:.1f}% of the scan is over {share[1] * unit_mm:.0f} mm from the head "
                   "(shoulders, hair, props?): leave it out of the fit or crop it")
    residuals = report.get("landmark_residuals", {})
    far = [(n, v) for n, v in residuals.items() if float(v) * unit_mm > TARGETS_MM["landmark"]]
    if far:
        name, value = max(far, key=lambda item: item[1])
        more = f" and {len(far) - 1} more" if len(far) > 1 else ""
        out.append(f"Landmark {name} is {_mm(value, unit_mm)} off the scan{more}")
    for key, label in (("self_intersections", "self-intersecting faces"), ("flipped_triangles", "flipped triangles")):
        after = int((report.get(key) or {}).get("after", 0))
        if after:
            out.append(f"{after} {label} left after repair")
    if report.get("topology_identical") is False:
        out.append("The topology differs from the template's")
    return out


def timings(report):
    """(label, seconds text) rows: the total first, then each stage in the order it ran."""
    rows = [("Total", f"{report.get('total_seconds', 0.0):.2f} s")]
    for stage, seconds in report.get("seconds", {}).items():
        rows.append((STAGE_LABELS.get(stage, stage.replace("_", " ").capitalize()), f"{seconds:.2f} s"))
    return rows


def summary(report, unit_mm=1.0, max_residuals=3):
    """(label, value) rows: quality() then timings()."""
    return [(label, value) for label, value, _ in quality(report, unit_mm, max_residuals)] + timings(report)


def to_dict(report, unit_mm=1.0, extra=None):
    """The report as stored on the result object: a copy with the scan unit and any `extra` keys added.

    Keys keep the report's order, so the stages read in the order they ran.
    """
    data = dict(report)
    data["scan_unit_mm"] = unit_mm
    data.update(extra or {})
    return data


def to_json(report, unit_mm=1.0, extra=None):
    """to_dict() as the JSON text stored on the result object."""
    return json.dumps(to_dict(report, unit_mm, extra))
