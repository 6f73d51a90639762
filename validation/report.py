"""The summary: markdown tables and the printed table of a validation run (no bpy).

results: {"cases": [{"name", "description", "methods": {method: figures}}], ...} where
figures are metrics.measure's (without arrays) plus "seconds" and, for drifting cases,
"drift". "ours" is head_recon's fit; the other methods are peers on the same inputs.
"""
from . import peers

TARGETS = {"scan_mean": 0.2, "scan_p95": 1.0, "landmark_max": 2.0}
METHOD_TITLES = {"ours": "head_recon fit_head", "rough_fit": "RBF rough fit (no fine fit)",
                 "shrinkwrap_nearest": "Shrinkwrap, nearest surface point", "shrinkwrap_project": "Shrinkwrap, project",
                 "nricp_amberg": "trimesh nricp_amberg"}


def _f(x, digits=3):
    return "-" if x is None else ("%.*f" % (digits, x))


def _ratio(a, b):
    return None if a is None or b is None or b == 0 else a / b


def row(method, m):
    s, t, lm = m["scan_to_result"], m["truth_to_result"], m["landmarks"]
    drift = m.get("drift")
    return [METHOD_TITLES.get(method, method),
            "%s / %s / %s" % (_f(s["mean"]), _f(s["p95"]), _f(s["max"], 2)),
            "%s / %s / %s" % (_f(t["mean"]), _f(t["p95"]), _f(t["max"], 2)),
            "%s / %s" % (_f(lm["mean"], 2), _f(lm["max"], 2)),
            "-" if not drift else "%s / %s" % (_f(drift["mean"]), _f(drift["p95"])),
            str(m["self_intersections"]), str(m["flips"]), "yes" if m["topology_identical"] else "NO",
            _f(m["seconds"], 2)]


HEADER = ["method", "scan→result mean / P95 / max (mm)", "truth→result mean / P95 / max (mm)",
          "landmarks mean / max (mm)", "drift mean / P95 (mm)", "self-int.", "flips", "topology", "seconds"]


def table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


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


def verdicts(m):
    """The pipeline issue's targets for one result: {target: (figure, met)}."""
    s, lm = m["scan_to_result"], m["landmarks"]
    return {"scan→result mean ≤ %g mm" % TARGETS["scan_mean"]: (s["mean"], s["mean"] <= TARGETS["scan_mean"]),
            "scan→result P95 ≤ %g mm" % TARGETS["scan_p95"]: (s["p95"], s["p95"] <= TARGETS["scan_p95"]),
            "landmarks ≤ %g mm (max)" % TARGETS["landmark_max"]: (lm["max"], lm["max"] <= TARGETS["landmark_max"]),
            "0 self-intersections": (m["self_intersections"], m["self_intersections"] == 0),
            "0 flips": (m["flips"], m["flips"] == 0),
            "topology identical": (m["topology_identical"], m["topology_identical"])}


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


def markdown(results):
    """The whole summary as markdown."""
    out = ["# head_recon validation\n", results.get("preamble", ""), ""]
    tm = peers.thesis_means()
    summary = []
    for case in results["cases"]:
        ours = case["methods"].get("ours")
        if ours is None:
            continue
        cmp = ours.get("thesis_comparable_seconds")
        r = ratios(case)
        summary.append([case["name"], _f(ours["scan_to_result"]["mean"]), _f(ours["scan_to_result"]["p95"]),
                        _f(ours["truth_to_result"]["mean"]),
                        "%s (%s)" % (_f(ours["landmarks"]["max"], 2), _f(ours["landmarks"].get("truth_off_scan"), 2)),
                        "-" if not ours.get("drift") else _f(ours["drift"]["mean"]),
                        str(ours["self_intersections"]), str(ours["flips"]),
                        "yes" if ours["topology_identical"] else "NO", _f(ours["seconds"], 2)]
                       + ["%s (×%s, t×%s)" % (_f(case["methods"][p]["scan_to_result"]["mean"]),
                                              _f(r[p][0], 2), _f(r[p][2], 2))
                          if p in case["methods"] else "-"
                          for p in ("shrinkwrap_nearest", "shrinkwrap_project", "nricp_amberg")]
                       + ["%s (×%s); t×%s" % (_f(tm["in_out_mean"], 4),
                                              _f(_ratio(ours["scan_to_result"]["mean"], tm["in_out_mean"]), 0),
                                              _f(_ratio(cmp, peers.THESIS_FIT_SECONDS), 3))])
    out.append("## Summary\n")
    out.append("Per case: head_recon's figures; each peer's scan→result mean with (×error ratio peer/ours, "
               "t×time ratio peer/ours); the thesis's mean input→output error over Tables 4.5–4.8 with "
               "(×ours/thesis) and the time ratio ours/thesis for registration..repair (Table 4.9, %.1f s).\n"
               % peers.THESIS_FIT_SECONDS)
    out.append(table(["case", "scan→res mean", "scan→res P95", "truth→res mean", "landmark max (truth off scan)",
                      "drift mean",
                      "SI", "flips", "topo", "s", "Shrinkwrap nearest", "Shrinkwrap project", "nricp_amberg",
                      "thesis 4.5–4.9"], summary))
    out.append("\nAll distances in mm over the face; targets: scan→result mean ≤ %g, P95 ≤ %g, landmarks ≤ %g "
               "(max), 0 self-intersections, 0 flips, topology identical. \"Truth off scan\": the truth's key "
               "landmark farthest from the scan surface, a floor for any result lying on the scan.\n"
               % (TARGETS["scan_mean"], TARGETS["scan_p95"], TARGETS["landmark_max"]))
    for case in results["cases"]:
        out.append("## %s\n\n%s\n" % (case["name"], case["description"]))
        out.append(table(HEADER, [row(k, m) for k, m in case["methods"].items()]))
        ours = case["methods"].get("ours")
        if ours:
            out.append("\nTargets: " + "; ".join("%s: %s %s" % (k, v if isinstance(v, bool) else _f(v), "met" if ok
                                                                 else "MISSED")
                                                  for k, (v, ok) in verdicts(ours).items()))
            out.append("\nSeconds per stage: " + ", ".join("%s %.3f" % kv for kv in ours.get("stages", {}).items()))
        for p, (rs, rt, rsec) in ratios(case).items():
            out.append("\n- %s / ours: scan→result mean ×%s, truth→result mean ×%s, time ×%s"
                       % (METHOD_TITLES.get(p, p), _f(rs, 2), _f(rt, 2), _f(rsec, 2)))
        if case.get("images"):
            out.append("\n" + " ".join("![%s](%s)" % (img, img) for img in case["images"]))
        out.append("")
    out.append(thesis_section())
    return "\n".join(out)


def printed(results):
    """A compact plain-text table for the console."""
    lines = ["%-22s %-20s %6s %6s %6s %6s %6s %4s %5s %4s %7s %8s %8s" % (
        "case", "method", "s-mean", "s-P95", "t-mean", "lm-max", "drift", "SI", "flips", "topo", "seconds",
        "err×ours", "time×ours")]
    for case in results["cases"]:
        r = ratios(case)
        for method, m in case["methods"].items():
            rs = r.get(method, (None, None, None))
            lines.append("%-22s %-20s %6.3f %6.3f %6.3f %6.2f %6s %4d %5d %4s %7.2f %8s %8s" % (
                case["name"][:22], method[:20], m["scan_to_result"]["mean"], m["scan_to_result"]["p95"],
                m["truth_to_result"]["mean"], m["landmarks"]["max"],
                _f(m["drift"]["mean"]) if m.get("drift") else "-", m["self_intersections"], m["flips"],
                "same" if m["topology_identical"] else "DIFF", m["seconds"], _f(rs[0], 2), _f(rs[2], 2)))
    return "\n".join(lines)
