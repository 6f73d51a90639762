"""The summary: markdown tables and the printed tables of a validation run (no bpy).

results: {"cases": [{"name", "description", "half", "person", "spec", "scan_faces",
"methods": {method: figures}}], ...} where figures are metrics.measure's (without arrays)
plus "seconds" and, for a person's non-neutral cases, "drift". "ours" is head_recon's fit;
the other methods are peers on the same inputs. The targets are the project's, judged per
case for ours and summed up per half of the identity split.
"""
import numpy as np

from . import peers

HALF_NAMES = ("tune", "held")
MESH_SECONDS_FACES = (150000, 250000)  # a "200k-triangle mesh" for the time target
CLOUD_SECONDS_POINTS = (80000, 120000)  # a "100k-point cloud"


def _drift(m, entry):
    return m["drift"]["mean"] if m.get("drift") else None


def _mesh_seconds(m, entry):
    lo, hi = MESH_SECONDS_FACES
    return m["seconds"] if entry["scan_faces"] and lo <= entry["scan_faces"] <= hi else None


def _cloud_seconds(m, entry):
    lo, hi = CLOUD_SECONDS_POINTS
    return m["seconds"] if not entry["scan_faces"] and lo <= entry["scan_vertices"] <= hi else None


# (key, label, figure of (figures, case entry) or None where it does not apply, limit,
# part of a case's badness). Distances in mm over everything the scan covers.
TARGETS = (
    ("scan_mean", "scan→result mean ≤ 0.15 mm", lambda m, e: m["scan_to_result"]["mean"], 0.15, True),
    ("scan_p95", "scan→result P95 ≤ 0.6 mm", lambda m, e: m["scan_to_result"]["p95"], 0.6, True),
    ("scan_max", "scan→result max ≤ 3 mm", lambda m, e: m["scan_to_result"]["max"], 3.0, True),
    ("truth_mean", "truth→result mean ≤ 0.3 mm", lambda m, e: m["truth_to_result"]["mean"], 0.3, True),
    ("truth_p95", "truth→result P95 ≤ 1 mm", lambda m, e: m["truth_to_result"]["p95"], 1.0, True),
    ("landmark_max", "landmarks ≤ 1 mm (max)", lambda m, e: m["landmarks"]["max"], 1.0, True),
    ("outline_max", "outline ≤ 1 mm (max, to the jaw line)", lambda m, e: m["outline"]["max"], 1.0, True),
    ("drift_mean", "drift ≤ 1.5 mm (mean)", _drift, 1.5, True),
    ("self_intersections", "0 self-intersections", lambda m, e: m["self_intersections"], 0, True),
    ("flips", "0 flips", lambda m, e: m["flips"], 0, True),
    ("topology", "topology identical", lambda m, e: 0 if m["topology_identical"] else 1, 0, True),
    ("mesh_seconds", "200k-triangle mesh ≤ 0.5 s", _mesh_seconds, 0.5, False),
    ("cloud_seconds", "100k-point cloud ≤ 3 s", _cloud_seconds, 3.0, False),
)
METHOD_TITLES = {"ours": "head_recon fit_head", "rough_fit": "RBF rough fit (no fine fit)",
                 "shrinkwrap_nearest": "Shrinkwrap, nearest surface point", "shrinkwrap_project": "Shrinkwrap, project",
                 "nricp_amberg": "trimesh nricp_amberg"}


def _f(x, digits=3):
    return "-" if x is None else ("%.*f" % (digits, x))


def _ratio(a, b):
    return None if a is None or b is None or b == 0 else a / b


def verdicts(m, entry):
    """{target key: (label, figure, met)} of the targets that apply to this case."""
    out = {}
    for key, label, figure, limit, _ in TARGETS:
        value = figure(m, entry)
        if value is not None:
            out[key] = (label, value, value <= limit)
    return out


def badness(m, entry):
    """How far a result is from its targets: over the quality targets, the sum of log2 of
    how many times its limit each figure is (0 when met; a count target missed is 1 + its
    count times over), so no one target decides alone."""
    total = 0.0
    for key, label, figure, limit, quality in TARGETS:
        value = figure(m, entry)
        if not quality or value is None:
            continue
        times = value / limit if limit > 0 else 1.0 + value
        total += float(np.log2(times)) if times > 1.0 else 0.0
    return total


def worst(entries, half, n):
    """Names of the n cases of a half with the largest badness, worst first."""
    ranked = [e for e in entries if e["half"] == half and "ours" in e["methods"]]
    ranked.sort(key=lambda e: -badness(e["methods"]["ours"], e))
    return [e["name"] for e in ranked[:n]]


def half_summary(entries, half):
    """Per target of one half: {key: {"applies", "met", "median", "worst", "worst_case",
    "misses": [(case, figure)]}}."""
    out = {}
    for key, label, figure, limit, _ in TARGETS:
        values = []
        for e in entries:
            if e["half"] != half or "ours" not in e["methods"]:
                continue
            v = figure(e["methods"]["ours"], e)
            if v is not None:
                values.append((e["name"], float(v)))
        if not values:
            out[key] = {"applies": 0, "met": 0, "median": None, "worst": None, "worst_case": "", "misses": []}
            continue
        worst_case, worst_value = max(values, key=lambda nv: nv[1])
        out[key] = {"applies": len(values), "met": sum(v <= limit for _, v in values),
                    "median": float(np.median([v for _, v in values])), "worst": worst_value, "worst_case": worst_case,
                    "misses": sorted([(n, v) for n, v in values if v > limit], key=lambda nv: -nv[1])}
    return out


def floors_text(entries, half):
    """What the input itself puts out of reach, over one half: the scans' noise (scan ->
    truth mean, the scan -> result mean of a result on the truth) and the placement noise of
    the given outline (each case's worst given outline point against the truth's jaw line,
    the outline figure of a result pinned to the given points). Median and worst; "" when
    the half's entries carry neither."""
    mine = [e for e in entries if e["half"] == half]
    parts = []
    for label, figure in (("scan→truth mean", lambda e: e["scan_to_truth"]["mean"] if e.get("scan_to_truth") else None),
                          ("the given outline's worst point to the truth's jaw line",
                           lambda e: e["given_outline"]["max"] if e.get("given_outline") else None)):
        values = [(e["name"], figure(e)) for e in mine if figure(e) is not None]
        if values:
            name, top = max(values, key=lambda nv: nv[1])
            parts.append("%s: median %s, worst %s (%s)" % (label, _f(float(np.median([v for _, v in values]))),
                                                         _f(top), name))
    return "; ".join(parts)


def table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _mpm(s, digits=3):
    return "%s / %s / %s" % (_f(s["mean"], digits), _f(s["p95"], digits), _f(s["max"], 2))


def row(method, m):
    drift = m.get("drift")
    return [METHOD_TITLES.get(method, method), _mpm(m["scan_to_result"]), _f(m["scan_to_result_face"]["mean"]),
            _mpm(m["truth_to_result"]),
            "%s / %s (%d off scan)" % (_f(m["landmarks"]["mean"], 2), _f(m["landmarks"]["max"], 2),
                                       m["landmarks"].get("off_scan", 0)),
            "%s / %s" % (_f(m["outline"]["mean"], 2), _f(m["outline"]["max"], 2)),
            "-" if not drift else "%s / %s" % (_f(drift["mean"]), _f(drift["p95"])),
            str(m["self_intersections"]), str(m["flips"]), "yes" if m["topology_identical"] else "NO",
            _f(m["seconds"], 2)]


HEADER = ["method", "scan→result mean / P95 / max (mm)", "over the face mean", "truth→result mean / P95 / max (mm)",
          "landmarks mean / max (mm)", "outline mean / max (mm)", "drift mean / P95 (mm)", "self-int.", "flips",
          "topology", "seconds"]


def ratios(case):
    """Per peer: (scan->result mean, truth->result mean, seconds) of the peer over ours."""
    ours = case["methods"].get("ours")
    out = {}
    for method, m in case["methods"].items():
        if method == "ours" or ours is None:
            continue
        out[method] = (_ratio(m["scan_to_result"]["mean"], ours["scan_to_result"]["mean"]),
                       _ratio(m["truth_to_result"]["mean"], ours["truth_to_result"]["mean"]),
                       _ratio(m["seconds"], ours["seconds"]))
    return out


def thesis_section():
    e = peers.THESIS["errors"]
    rows = [[r["table"], r["case"], _f(r["input_to_output"]["mean"], 6), _f(r["input_to_output"]["max"], 6),
             _f(r["output_to_input"]["mean"], 6), _f(r["output_to_input"]["max"], 6)] for r in e]
    s = peers.THESIS["seconds"]
    times = ", ".join("%s %g s" % (k.replace("_", " "), v) for k, v in s.items() if k != "table")
    return ("### The thesis's own figures (quoted)\n\n" +
            table(["table", "case", "input→output mean (mm)", "input→output max (mm)", "output→input mean (mm)",
                   "output→input max (mm)"], rows) +
            "\n\nTable 4.9, average seconds per process (Intel i7 2.67 GHz, scans of 163k–214k faces): %s; "
            "registration through repairing %.1f s.\n" % (times, peers.THESIS_FIT_SECONDS))


def _scan_text(e):
    s = e.get("spec", {})
    what = ("%dk pts" % (e["scan_vertices"] // 1000)) if not e["scan_faces"] else ("%dk tri" % round(e["scan_faces"]
                                                                                                  / 1000))
    return "%s, %s, %s mm" % (s.get("coverage", "?").replace("_", "-"), what, _f(s.get("edge_mm"), 2))


def _floor(e):
    s = e.get("scan_to_truth")
    return "-" if not s else "%s / %s" % (_f(s["mean"]), _f(s["p95"]))


def _halves_present(entries):
    return [h for h in HALF_NAMES if any(e["half"] == h for e in entries)]


def halves_markdown(entries):
    """The halves side by side: every target per half, its misses named with their figures,
    the worst five cases of each half."""
    present = _halves_present(entries)
    if not present:
        return ""
    summaries = {h: half_summary(entries, h) for h in present}
    header = ["target"]
    for h in present:
        n = sum(e["half"] == h for e in entries)
        header += ["%s (%d cases): met" % (h, n), "%s: median" % h, "%s: worst (case)" % h]
    rows = []
    for key, label, _, _, _ in TARGETS:
        r = [label]
        for h in present:
            s = summaries[h][key]
            if not s["applies"]:
                r += ["-", "-", "-"]
                continue
            digits = 0 if key in ("self_intersections", "flips", "topology") else 3
            r += ["%d / %d%s" % (s["met"], s["applies"], "" if s["met"] == s["applies"] else " MISSED"),
                  _f(s["median"], digits), "%s (%s)" % (_f(s["worst"], digits), s["worst_case"])]
        rows.append(r)
    out = ["## The two halves of the identity split\n",
           "Tune: people from the identity modes %s; held: from %s (never tuned on). Per target: the cases "
           "that meet it of those it applies to, the median and the worst figure of the half (ours). Distances "
           "in mm over everything the scan covers: scan→result over every scan point, truth→result over the "
           "truth vertices the scanner saw; landmarks: each given landmark's result vertex against its place on "
           "the scan; outline: iBUG 0–16 against the truth's jaw line; drift: against the person's neutral case."
           " Times: mesh cases of %dk–%dk triangles, clouds of %dk–%dk points. The scans' noise (0.1–0.3 mm) "
           "puts a result on the truth 0.08–0.24 mm from the scan on average (scan→truth in the tables below).\n"
           % ("identity000–002, 010–012", "identity013–019", MESH_SECONDS_FACES[0] // 1000,
              MESH_SECONDS_FACES[1] // 1000, CLOUD_SECONDS_POINTS[0] // 1000, CLOUD_SECONDS_POINTS[1] // 1000),
           table(header, rows), ""]
    for h in present:
        floors = floors_text(entries, h)
        if floors:
            out.append("Floors of the %s half (the input itself, mm): %s.\n" % (h, floors))
    for h in present:
        out.append("### Misses, %s half\n" % h)
        any_miss = False
        for key, label, _, _, _ in TARGETS:
            misses = summaries[h][key]["misses"]
            if misses:
                any_miss = True
                digits = 0 if key in ("self_intersections", "flips", "topology") else 3
                out.append("- %s: %s" % (label, ", ".join("%s %s" % (n, _f(v, digits)) for n, v in misses)))
        if not any_miss:
            out.append("Every target met.")
        out.append("")
    by_name = {e["name"]: e for e in entries}
    for h in present:
        out.append("### The five worst cases, %s half\n" % h)
        rows = []
        for rank, name in enumerate(worst(entries, h, 5), 1):
            e = by_name[name]
            m = e["methods"]["ours"]
            v = verdicts(m, e).values()
            rows.append([str(rank), name, _f(badness(m, e), 1), _scan_text(e), _floor(e)] + row("ours", m)[1:] +
                        ["%d of %d" % (sum(not ok for _, _, ok in v), len(v))])
        out.append(table(["rank", "case", "badness", "scan", "scan→truth mean / P95"] + HEADER[1:] +
                         ["targets missed"], rows))
        out.append("\nWhere their scan→result lies (each region's share of the sum of the distances, "
                   "its mean and P95 in mm; the region of the closest point on the result):\n")
        for name in worst(entries, h, 5):
            out.append("- %s: %s" % (name, regions_text(by_name[name]["methods"]["ours"])))
        out.append("\nAnd their truth→result (likewise, over the truth vertices the scanner saw):\n")
        for name in worst(entries, h, 5):
            out.append("- %s: %s" % (name, regions_text(by_name[name]["methods"]["ours"],
                                                         key="truth_to_result_regions")))
        for name in worst(entries, h, 5):
            if by_name[name].get("images"):
                out.append("\n**%s** — %s\n\n" % (name, by_name[name]["description"]) +
                           " ".join("![%s](%s)" % (img, img) for img in by_name[name]["images"]))
        out.append("")
    return "\n".join(out)


def regions_text(m, shown=4, key="scan_to_result_regions"):
    """The largest shares of m[key] (scan_to_result_regions or truth_to_result_regions),
    "neck 71% (3.50 / 26.57), ..."."""
    regions = m.get(key) or {}
    if not regions:
        return "-"
    top = sorted(regions.items(), key=lambda kv: -kv[1]["share"])[:shown]
    return ", ".join("%s %.0f%% (%s / %s)" % (k, 100 * r["share"], _f(r["mean"], 2), _f(r["p95"], 2)) for k, r in top)


def markdown(results):
    """The whole summary as markdown."""
    entries = results["cases"]
    out = ["# head_recon validation\n", results.get("preamble", ""), "", halves_markdown(entries)]
    tm = peers.thesis_means()
    summary = []
    for case in entries:
        ours = case["methods"].get("ours")
        if ours is None:
            continue
        cmp = ours.get("thesis_comparable_seconds")
        r = ratios(case)
        summary.append([case["name"], case["half"] or "-", _scan_text(case), _floor(case)] + row("ours", ours)[1:]
                       + ["%s (×%s, t×%s)" % (_f(case["methods"][p]["scan_to_result"]["mean"]),
                                              _f(r[p][0], 2), _f(r[p][2], 2))
                          if p in case["methods"] else "-"
                          for p in ("shrinkwrap_nearest", "shrinkwrap_project", "nricp_amberg")]
                       + ["%s (×%s); t×%s" % (_f(tm["in_out_mean"], 4),
                                              _f(_ratio(ours["scan_to_result"]["mean"], tm["in_out_mean"]), 0),
                                              _f(_ratio(cmp, peers.THESIS_FIT_SECONDS), 3))])
    out.append("## Every case\n")
    out.append("Per case: head_recon's figures; each peer's scan→result mean with (×error ratio peer/ours, "
               "t×time ratio peer/ours); the thesis's mean input→output error over Tables 4.5–4.8 with "
               "(×ours/thesis) and the time ratio ours/thesis for registration..repair (Table 4.9, %.1f s). "
               "scan→truth: the scan's own distance to the truth (its noise), what a result on the truth gives "
               "for scan→result. "
               "\"Off scan\": given landmarks more than 5 mm from the scan surface, measured against the given "
               "point.\n" % peers.THESIS_FIT_SECONDS)
    out.append(table(["case", "half", "scan", "scan→truth mean / P95"] + HEADER[1:] + ["Shrinkwrap nearest",
                                                                                      "Shrinkwrap project",
                                                              "nricp_amberg", "thesis 4.5–4.9"], summary))
    out.append("")
    for case in entries:
        if len(case["methods"]) < 2 and not case.get("images"):
            continue
        out.append("## %s\n\n%s\n" % (case["name"], case["description"]))
        out.append(table(HEADER, [row(k, m) for k, m in case["methods"].items()]))
        ours = case["methods"].get("ours")
        if ours:
            out.append("\nTargets: " + "; ".join("%s: %s %s" % (label, _f(v), "met" if ok else "MISSED")
                                                  for label, v, ok in verdicts(ours, case).values()))
            out.append("\nSeconds per stage: " + ", ".join("%s %.3f" % kv for kv in ours.get("stages", {}).items()))
        for p, (rs, rt, rsec) in ratios(case).items():
            out.append("\n- %s / ours: scan→result mean ×%s, truth→result mean ×%s, time ×%s"
                       % (METHOD_TITLES.get(p, p), _f(rs, 2), _f(rt, 2), _f(rsec, 2)))
        if case.get("images"):
            out.append("\n" + " ".join("![%s](%s)" % (img, img) for img in case["images"]))
        out.append("")
    out.append(thesis_section())
    return "\n".join(out)


CONSOLE = "%-15s %-4s %-27s %6s %6s %6s %6s %6s %6s %6s %6s %3s %5s %4s %6s %6s"


def case_line(entry, method="ours"):
    """One console line of a case's figures (for one method)."""
    m = entry["methods"][method]
    return CONSOLE % (
        entry["name"][:15], entry["half"] or "-", _scan_text(entry)[:27], _f(m["scan_to_result"]["mean"]),
        _f(m["scan_to_result"]["p95"]), _f(m["scan_to_result"]["max"], 2), _f(m["truth_to_result"]["mean"]),
        _f(m["truth_to_result"]["p95"]), _f(m["landmarks"]["max"], 2), _f(m["outline"]["max"], 2),
        _f(m["drift"]["mean"]) if m.get("drift") else "-", m["self_intersections"], m["flips"],
        "same" if m["topology_identical"] else "DIFF", _f(m["seconds"], 2), _f(entry.get("simulation_seconds"), 2))


def printed(results):
    """The console summary: every case (ours), the targets per half, the five worst."""
    entries = results["cases"]
    lines = [CONSOLE % ("case", "half", "scan", "s-mean", "s-P95", "s-max", "t-mean", "t-P95", "lm-max", "ol-max",
                        "drift", "SI", "flips", "topo", "fit s", "sim s")]
    lines += [case_line(e) for e in entries if "ours" in e["methods"]]
    by_name = {e["name"]: e for e in entries}
    for h in _halves_present(entries):
        s = half_summary(entries, h)
        lines.append("\n%s half (%d cases): target, met, median, worst (case)" % (h, sum(e["half"] == h
                                                                                         for e in entries)))
        for key, label, _, _, _ in TARGETS:
            t = s[key]
            if t["applies"]:
                lines.append("  %-40s %3d / %-3d %8s %8s (%s)%s" % (label, t["met"], t["applies"], _f(t["median"]),
                                                                  _f(t["worst"]), t["worst_case"],
                                                                  "" if t["met"] == t["applies"] else "  MISSED"))
        floors = floors_text(entries, h)
        if floors:
            lines.append("  floors (the input itself): " + floors)
        five = [by_name[n] for n in worst(entries, h, 5)]
        lines.append("  five worst: " + ", ".join("%s (%.2f)" % (e["name"], badness(e["methods"]["ours"], e))
                                                 for e in five))
        for e in five:
            share = e["methods"]["ours"].get("scan_unfollowed_share")
            if share is not None:
                lines.append("    %s not followed (more than 5 mm from the head, the fit's own count): %.1f%% of the "
                             "scan" % (e["name"], 100 * share))
            lines.append("    %s scan->result by region: %s" % (e["name"], regions_text(e["methods"]["ours"])))
            lines.append("    %s truth->result by region: %s" % (e["name"], regions_text(
                e["methods"]["ours"], key="truth_to_result_regions")))
    return "\n".join(lines)
