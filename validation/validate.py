"""Validation of head_recon's fit against ground truth, peers and the thesis: one command.

    blender -b --factory-startup --python-exit-code 1 -P validation/validate.py -- \\
        [--bench ../shared/bench] [--out out/validation] [--fast] [--cases NAME ...] \\
        [--no-peers] [--no-nricp] [--no-render] [--subdiv N] [--landmark-noise 0.5]

Makes the cases (validation/ground_truth.py: the synthetic subject always, the ICT and
Lee Perry-Smith cases when the benchmark folder is there) and fits the benchmark's scans
without ground truth (validation/raw_scans.py: menpo3d's James, MeshMonk's demo face), fits each with
head_recon._native.fit_head, runs the peers on the same inputs (Shrinkwrap in both
modes on the RBF rough fit, trimesh's nricp_amberg), measures all of them
(validation/metrics.py), renders the scan, our result and a heat map per case, and writes
OUT/summary.md, OUT/results.json, OUT/cases/NAME/* (scan, landmarks, results, renders).
--fast runs the synthetic subject and the ICT id000 neutral/smile pair, without nricp.
trimesh is looked for on sys.path and in $HEAD_RECON_PYDEPS (default /opt/head_recon/pydeps).
"""
import argparse
import json
import os
import sys
import time

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
for _path in (REPO, os.path.join(REPO, "addon")):
    if _path not in sys.path:
        sys.path.insert(0, _path)
PYDEPS = os.environ.get("HEAD_RECON_PYDEPS", "/opt/head_recon/pydeps")
if os.path.isdir(PYDEPS) and PYDEPS not in sys.path:
    sys.path.append(PYDEPS)

from validation import ground_truth, metrics, peers, raw_scans, report  # noqa: E402

FAST_CASES = ("synthetic_range_scan", "ict_id000_neutral", "ict_id000_smile")


def load_trimesh():
    try:
        import trimesh
        import trimesh.registration  # noqa: F401
        return trimesh
    except ImportError:
        return None


def make_cases(core, template, bench, out_dir, names=None, landmark_noise=0.5, log=print):
    """The synthetic case and, when bench has them, the ICT and Lee Perry-Smith cases."""
    wanted = lambda n: not names or n in names
    cases = []
    if wanted("synthetic_range_scan"):
        cases.append(ground_truth.synthetic_case(core, template, landmark_noise=landmark_noise))
    if bench and os.path.isfile(os.path.join(bench, "ict-facekit", "generic_neutral_mesh.obj")):
        cases += ground_truth.ict_cases(core, template, bench, names, landmark_noise)
        if wanted("lee_perry_smith"):
            try:
                cases.append(ground_truth.lee_perry_smith_case(core, template, bench, out_dir, load_trimesh(),
                                                               landmark_noise))
            except (RuntimeError, OSError, ValueError) as error:
                log("validate: Lee Perry-Smith skipped: %s" % error)
    elif bench:
        log("validate: benchmark data not found in %s; only the synthetic subject runs" % bench)
    return cases


def _scan_mesh(core, case):
    mesh = core.Mesh(case.scan_V, case.scan_F)
    if case.is_point_cloud:
        mesh.N = case.scan_N
    return mesh


def _in_head_frame(case, mesh):
    return case.to_scan.inverse_apply(np.asarray(mesh.V))


def run_case(core, template, ref, case, case_dir, levels, with_peers=True, with_nricp=True, trimesh=None):
    """Fits and measures one case; returns (figures per method, head-frame vertices per
    method, extra data for drift and renders)."""
    os.makedirs(case_dir, exist_ok=True)
    scan = _scan_mesh(core, case)
    core.save_mesh(os.path.join(case_dir, "scan.ply"), scan)
    lm_path = os.path.join(case_dir, "landmarks_ibug68.json")
    ground_truth.write_landmarks(lm_path, case)
    landmarks = core.load_landmarks(lm_path, template)

    start = time.perf_counter()
    cpu = time.process_time()
    options = core.FitOptions(subdivide=core.SubdivideOptions(levels=levels))
    mesh, fitted, fit_report = core.fit_head(scan, landmarks, template, options)
    seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
    core.save_mesh(os.path.join(case_dir, "result.obj"), mesh)
    results = {}
    context = metrics.CaseContext(core, case, template)
    m = metrics.measure(core, case, mesh, ref, template, context)
    heat = m.pop("vertex_truth_distance")
    m.update(seconds=seconds, processor_seconds=cpu, stages=dict(fit_report["seconds"]),
             thesis_comparable_seconds=peers.comparable_seconds(fit_report),
             report_total_seconds=fit_report["total_seconds"],
             report_result_to_scan_mm={k: v / case.to_scan.scale for k, v in fit_report["result_to_scan"].items()})
    results["ours"] = m
    vertices = {"ours": _in_head_frame(case, mesh)}
    extra = {"fitted": np.asarray(fitted).ravel(), "heat": heat}

    if with_peers:
        rough = peers.rough_fit(core, template, scan, landmarks, levels)
        rough_mesh = peers.mesh_like(core, rough["to_generic"].inverse().apply(np.asarray(rough["mesh"].V)),
                                      rough["mesh"])
        extra["surface_head"] = (case.to_scan.inverse_apply(rough["to_generic"].inverse().apply(
            np.asarray(rough["surface"].V))), np.asarray(rough["surface"].F))
        peer_meshes = {"rough_fit": (rough_mesh, rough["seconds"])}
        for mode in ("nearest", "project"):
            wrapped, s = peers.shrinkwrap(core, rough, mode)
            peer_meshes["shrinkwrap_" + mode] = (wrapped, rough["seconds"] + s)
        if with_nricp and trimesh is not None:
            fitted_nricp, s = peers.nricp(core, trimesh, template, rough, levels,
                                          cloud=case.scan_V if case.is_point_cloud else None)
            peer_meshes["nricp_amberg"] = (fitted_nricp, rough["seconds"] + s)
        for name, (pm, s) in peer_meshes.items():
            pmeasure = metrics.measure(core, case, pm, ref, template, context)
            pmeasure.pop("vertex_truth_distance")
            pmeasure["seconds"] = s
            results[name] = pmeasure
            vertices[name] = _in_head_frame(case, pm)
            core.save_mesh(os.path.join(case_dir, name + ".obj"), pm)
    return results, vertices, extra


def add_drift(core, cases, per_case, labels):
    """Correspondence drift of every non-reference case of a drift group, per method, over
    the facial vertices (and, for ours, those the fine fit moved in both cases)."""
    by_name = {c.name: c for c in cases}
    for group in sorted({c.drift_group for c in cases if c.drift_group}):
        refs = [c for c in cases if c.drift_group == group and c.drift_reference]
        if not refs:
            continue
        ref = refs[0]
        for case in cases:
            if case.drift_group != group or case is ref:
                continue
            truth = by_name[case.name].truth_V
            surfaces = (metrics.truth_surface(core, ref.truth_V, ref.truth_F),
                        metrics.truth_surface(core, truth, ref.truth_F))
            for method, V in per_case[case.name]["vertices"].items():
                V_ref = per_case[ref.name]["vertices"].get(method)
                if V_ref is None:
                    continue
                use = labels == 1
                if method == "ours":
                    use &= (per_case[case.name]["extra"]["fitted"] == 1) & (per_case[ref.name]["extra"]["fitted"] == 1)
                d = metrics.correspondence_drift(core, V_ref, ref.truth_V, ref.truth_F, V, truth, np.flatnonzero(use),
                                                 *surfaces)
                per_case[case.name]["methods"][method]["drift"] = dict(metrics.stats(d), reference=ref.name)


def run(bench, out_dir, names=None, fast=False, with_peers=True, with_nricp=True, with_render=True, levels=None,
        landmark_noise=0.5, log=print):
    """The whole validation; returns the results dict (also written to out_dir). levels: subdivision levels,
    default the fit's (FitOptions)."""
    from head_recon.core import native
    core = native.module()
    fit_options = core.FitOptions()
    if levels is None:
        levels = fit_options.subdivide.levels
    template = core.load_template(os.path.join(REPO, "blend_templates"))
    ref = metrics.reference(core, template, levels)
    labels = np.asarray(ref.labels)
    os.makedirs(out_dir, exist_ok=True)
    requested = names
    if fast and not names:
        names = FAST_CASES
    trimesh = load_trimesh() if with_peers and with_nricp and not fast else None
    if with_peers and with_nricp and not fast and trimesh is None:
        log("validate: trimesh not importable (pip install --target %s trimesh); nricp_amberg skipped" % PYDEPS)
    cases = make_cases(core, template, bench, out_dir, names, landmark_noise, log)
    per_case = {}
    for case in cases:
        log("validate: %s (%s)" % (case.name, case.description))
        case_dir = os.path.join(out_dir, "cases", case.name)
        methods, vertices, extra = run_case(core, template, ref, case, case_dir, levels, with_peers,
                                            with_nricp and not fast, trimesh)
        per_case[case.name] = {"methods": methods, "vertices": vertices, "extra": extra}
    add_drift(core, cases, per_case, labels)

    results = {"preamble": "Benchmark data: %s. Subdivision %d; landmark placement noise %.2f mm per axis; scan noise "
                           "0.1 mm along the normals; native core %s." % (bench if bench else "none", levels,
                                                                         landmark_noise, core.version()),
               "cases": []}
    for case in cases:
        entry = {"name": case.name, "description": case.description, "methods": per_case[case.name]["methods"],
                 "scan_vertices": int(len(case.scan_V)), "scan_faces": int(len(case.scan_F)), "holes": case.holes,
                 "scale": case.to_scan.scale}
        if with_render:
            from validation import render
            case_dir = os.path.join(out_dir, "cases", case.name)
            if case.is_point_cloud:
                surface = per_case[case.name]["extra"].get("surface_head")
                if surface is None:
                    rec = core.reconstruct_surface(case.scan_V, case.scan_N, fit_options.reconstruct).mesh
                    surface = (case.to_scan.inverse_apply(np.asarray(rec.V)), np.asarray(rec.F))
            else:
                surface = (case.to_scan.inverse_apply(case.scan_V), case.scan_F)
            paths = render.render_case(case_dir, case.name, surface[0], surface[1],
                                       per_case[case.name]["vertices"]["ours"], np.asarray(ref.mesh.F),
                                       per_case[case.name]["extra"]["heat"], labels,
                                       case.truth_landmarks.mean(axis=0), 400 if fast else 600,
                                       case.truth_landmarks)
            entry["images"] = [os.path.relpath(p, out_dir) for p in paths]
        results["cases"].append(entry)
    results["raw_scans"] = raw_scans.run(core, template, bench, out_dir, requested, levels, with_render,
                                         400 if fast else 600, log, ref)
    with open(os.path.join(out_dir, "results.json"), "w") as fh:
        json.dump(results, fh, indent=1, default=float)
    with open(os.path.join(out_dir, "summary.md"), "w") as fh:
        fh.write(report.markdown(results))
        fh.write(raw_scans.markdown(results.get("raw_scans", [])))
    log(report.printed(results))
    log("validate: wrote %s and %s" % (os.path.join(out_dir, "summary.md"), os.path.join(out_dir, "results.json")))
    return results


def main(argv):
    parser = argparse.ArgumentParser(prog="validate.py", description=__doc__.split("\n")[0])
    parser.add_argument("--bench", default=os.path.join(os.path.dirname(REPO), "shared", "bench"))
    parser.add_argument("--out", default=os.path.join(REPO, "out", "validation"))
    parser.add_argument("--fast", action="store_true")
    parser.add_argument("--cases", nargs="+")
    parser.add_argument("--no-peers", action="store_true")
    parser.add_argument("--no-nricp", action="store_true")
    parser.add_argument("--no-render", action="store_true")
    parser.add_argument("--subdiv", type=int, default=None, help="subdivision levels (default: the fit's)")
    parser.add_argument("--landmark-noise", type=float, default=0.5)
    args = parser.parse_args(argv)
    run(args.bench, args.out, args.cases, args.fast, not args.no_peers, not args.no_nricp, not args.no_render,
        args.subdiv, args.landmark_noise)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []))
