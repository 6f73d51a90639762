"""Validation of head_recon's fit against ground truth, peers and the thesis: one command.

    blender -b --factory-startup --python-exit-code 1 -P validation/validate.py -- \\
        [--bench ../shared/bench] [--out out/validation] [--fast] [--half tune|held|both] \\
        [--cases NAME ...] [--seed N] [--no-peers] [--nricp] [--no-render] [--subdiv N] \\
        [--landmark-noise MM] [--set PATH=VALUE ...]

Makes the cases (validation/ground_truth.py: with the benchmark folder the ICT set drawn
from --seed, split by identity into a tune and a held half; --fast or without it the
synthetic subject), fits the benchmark's scans without ground truth
(validation/raw_scans.py: menpo3d's James, MeshMonk's demo face) unless --cases names
others, fits each with head_recon._native.fit_head, runs the peers on the same inputs
(Shrinkwrap in both modes on the RBF rough fit; trimesh's nricp_amberg with --nricp),
measures all of them (validation/metrics.py), renders the worst five cases of each half
(and every case outside the halves) and writes OUT/summary.md, OUT/results.json,
OUT/cases/NAME/* (scan, landmarks, results, renders). The cases are made and fitted one at
a time. trimesh is looked for on sys.path and in $HEAD_RECON_PYDEPS (default
/opt/head_recon/pydeps).
"""
import argparse
import ast
import json
import os
import resource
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

FAST_CASES = tuple(ground_truth.SYNTHETIC_CASES)
HALVES = {"tune": ("tune",), "held": ("held",), "both": ("tune", "held")}
WORST_RENDERED = 5


def load_trimesh():
    try:
        import trimesh
        import trimesh.registration  # noqa: F401
        return trimesh
    except ImportError:
        return None


def has_ict(bench):
    return bool(bench) and os.path.isfile(os.path.join(bench, "ict-facekit", "generic_neutral_mesh.obj"))


def make_cases(core, template, bench, out_dir, names=None, halves=("tune", "held"), seed=ground_truth.SET_SEED,
               landmark_noise=None, fast=False, log=print):
    """The cases, one at a time: the synthetic ones when named, or with no names given when
    fast or without the ICT data; the ICT set's halves (the named cases of them) when the
    benchmark has it and not fast; Lee Perry-Smith when named."""
    ict = has_ict(bench)
    if bench and not ict:
        log("validate: benchmark data not found in %s; only the synthetic subject runs" % bench)
    for name in ground_truth.SYNTHETIC_CASES:
        if (name in names) if names else (fast or not ict):
            yield ground_truth.synthetic_case(core, template, name, landmark_noise=landmark_noise)
    if ict and not fast:
        yield from ground_truth.ict_cases(core, template, bench, names, halves, seed, landmark_noise)
        if names and "lee_perry_smith" in names:
            try:
                yield ground_truth.lee_perry_smith_case(core, template, bench, out_dir, load_trimesh(), landmark_noise)
            except (RuntimeError, OSError, ValueError) as error:
                log("validate: Lee Perry-Smith skipped: %s" % error)


def _scan_mesh(core, case):
    mesh = core.Mesh(case.scan_V, case.scan_F)
    if case.is_point_cloud:
        mesh.N = case.scan_N
    return mesh


def _in_head_frame(case, mesh):
    return case.to_scan.inverse_apply(np.asarray(mesh.V))


def apply_settings(options, settings):
    """Sets FitOptions fields by their dotted paths: settings is a list of "path=value" (as
    bench_fit's --set; a value is a Python literal, e.g. pin.spread=3.0 or
    pin.outline=False). Raises ValueError naming a path that is not a field."""
    for setting in settings or ():
        path, _, text = setting.partition("=")
        parts = path.strip().split(".")
        owner = options
        try:
            for part in parts[:-1]:
                owner = getattr(owner, part)
            current = getattr(owner, parts[-1])
        except AttributeError:
            raise ValueError("--set %s: FitOptions has no field %s" % (setting, path)) from None
        value = ast.literal_eval(text.strip())
        setattr(owner, parts[-1], type(current)(value) if isinstance(current, (bool, int, float)) else value)
    return options


def run_case(core, template, ref, case, case_dir, levels, with_peers=True, with_nricp=False, trimesh=None,
             settings=None):
    """Fits and measures one case; returns (figures per method, head-frame vertices per
    method, extra data for drift and renders). settings: FitOptions fields to set
    (apply_settings)."""
    os.makedirs(case_dir, exist_ok=True)
    scan = _scan_mesh(core, case)
    core.save_mesh(os.path.join(case_dir, "scan.ply"), scan)
    lm_path = os.path.join(case_dir, "landmarks_ibug68.json")
    ground_truth.write_landmarks(lm_path, case)
    landmarks = core.load_landmarks(lm_path, template)

    start = time.perf_counter()
    cpu = time.process_time()
    options = apply_settings(core.FitOptions(subdivide=core.SubdivideOptions(levels=levels)), settings)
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
             report_result_to_scan_mm={k: v / case.to_scan.scale for k, v in fit_report["result_to_scan"].items()},
             scan_unfollowed_share=fit_report["scan_unfollowed"]["count"] / max(1, fit_report["scan_unfollowed"]["of"]))
    results["ours"] = m
    vertices = {"ours": _in_head_frame(case, mesh)}
    extra = {"fitted": np.asarray(fitted).ravel(), "heat": heat, "scan_to_truth": context.scan_to_truth,
             "given_outline": context.given_outline}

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


def add_drift(core, kept, labels):
    """Correspondence drift of every non-reference case of a person against the person's
    neutral case, per method, over the facial vertices (and, for ours, those the fine fit
    moved in both cases). kept: name -> {"case": the case's light record, "methods",
    "vertices", "extra"}."""
    for group in sorted({k["case"]["drift_group"] for k in kept.values() if k["case"]["drift_group"]}):
        members = [k for k in kept.values() if k["case"]["drift_group"] == group]
        refs = [k for k in members if k["case"]["drift_reference"]]
        if not refs:
            continue
        ref = refs[0]
        for k in members:
            if k is ref:
                continue
            truth_F = ref["case"]["truth_F"]
            surfaces = (metrics.truth_surface(core, ref["case"]["truth_V"], truth_F),
                        metrics.truth_surface(core, k["case"]["truth_V"], truth_F))
            for method, V in k["vertices"].items():
                V_ref = ref["vertices"].get(method)
                if V_ref is None:
                    continue
                use = labels == 1
                if method == "ours":
                    use &= (k["extra"]["fitted"] == 1) & (ref["extra"]["fitted"] == 1)
                d = metrics.correspondence_drift(core, V_ref, ref["case"]["truth_V"], truth_F, V, k["case"]["truth_V"],
                                                 np.flatnonzero(use), *surfaces)
                k["methods"][method]["drift"] = dict(metrics.stats(d), reference=ref["case"]["name"])


def _light(case):
    """What the run keeps of a case after it is fitted (the scan itself is dropped)."""
    return {"name": case.name, "truth_V": case.truth_V, "truth_F": case.truth_F, "drift_group": case.drift_group,
            "drift_reference": case.drift_reference, "half": case.half, "to_scan": case.to_scan,
            "truth_landmarks": case.truth_landmarks, "is_point_cloud": case.is_point_cloud}


def _render(core, out_dir, entry, kept, ref, labels, fit_options, resolution):
    from validation import render
    light = kept["case"]
    case_dir = os.path.join(out_dir, "cases", light["name"])
    scan = core.load_mesh(os.path.join(case_dir, "scan.ply"))
    if light["is_point_cloud"]:
        surface = kept["extra"].get("surface_head")
        if surface is None:
            rec = core.reconstruct_surface(np.asarray(scan.V), np.asarray(scan.N), fit_options.reconstruct).mesh
            surface = (light["to_scan"].inverse_apply(np.asarray(rec.V)), np.asarray(rec.F))
    else:
        surface = (light["to_scan"].inverse_apply(np.asarray(scan.V)), np.asarray(scan.F))
    paths = render.render_case(case_dir, light["name"], surface[0], surface[1], kept["vertices"]["ours"],
                               np.asarray(ref.mesh.F), kept["extra"]["heat"], labels,
                               light["truth_landmarks"].mean(axis=0), resolution, light["truth_landmarks"])
    entry["images"] = [os.path.relpath(p, out_dir) for p in paths]


def run(bench, out_dir, names=None, fast=False, with_peers=True, with_nricp=False, with_render=True, levels=None,
        landmark_noise=None, log=print, half="both", seed=ground_truth.SET_SEED, settings=None):
    """The whole validation; returns the results dict (also written to out_dir). levels: subdivision levels,
    default the fit's (FitOptions); landmark_noise: mm RMS for every case instead of each case's own; half:
    "tune", "held" or "both"; seed: the ICT set's; settings: FitOptions fields set for every ICT and
    synthetic case's fit (apply_settings)."""
    from head_recon.core import native
    core = native.module()
    fit_options = core.FitOptions()
    apply_settings(core.FitOptions(), settings)  # a bad path fails before any case is made
    if levels is None:
        levels = fit_options.subdivide.levels
    template = core.load_template(os.path.join(REPO, "blend_templates"))
    ref = metrics.reference(core, template, levels)
    labels = np.asarray(ref.labels)
    os.makedirs(out_dir, exist_ok=True)
    trimesh = load_trimesh() if with_peers and with_nricp else None
    if with_peers and with_nricp and trimesh is None:
        log("validate: trimesh not importable (pip install --target %s trimesh); nricp_amberg skipped" % PYDEPS)
    run_start = time.perf_counter()
    kept, entries = {}, []
    for case in make_cases(core, template, bench, out_dir, names, HALVES[half], seed, landmark_noise, fast, log):
        log("validate: %s (%s)" % (case.name, case.description))
        case_dir = os.path.join(out_dir, "cases", case.name)
        methods, vertices, extra = run_case(core, template, ref, case, case_dir, levels, with_peers, with_nricp,
                                            trimesh, settings)
        kept[case.name] = {"case": _light(case), "methods": methods, "vertices": vertices, "extra": extra}
        entries.append({"name": case.name, "description": case.description, "half": case.half,
                        "person": case.drift_group, "methods": methods, "spec": dict(vars(case.spec)),
                        "scan_vertices": int(len(case.scan_V)), "scan_faces": int(len(case.scan_F)),
                        "holes": case.holes, "scale": case.to_scan.scale, "scan_to_truth": extra["scan_to_truth"],
                        "given_outline": extra["given_outline"], "simulation_seconds": case.simulation_seconds, "remesh_seconds": case.remesh_seconds})
        log(report.case_line(entries[-1]))
        del case
    add_drift(core, kept, labels)
    fit_seconds = time.perf_counter() - run_start

    if with_render:
        rendered = {e["name"] for e in entries if not e["half"]}
        for half_name in ("tune", "held"):
            rendered |= set(report.worst(entries, half_name, WORST_RENDERED))
        for entry in entries:
            if entry["name"] in rendered:
                _render(core, out_dir, entry, kept[entry["name"]], ref, labels, fit_options, 400 if fast else 600)
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    results = {"preamble": "Benchmark data: %s. Subdivision %d; ICT set seed %d; native core %s. %d cases made, "
                           "fitted and measured in %.0f s; peak memory of the validation process (Blender "
                           "included) %.0f MB." % (bench if bench else "none", levels, seed, core.version(),
                                                   len(entries), fit_seconds, peak_mb),
               "seconds": fit_seconds, "peak_mb": peak_mb, "cases": entries}
    results["raw_scans"] = raw_scans.run(core, template, bench, out_dir, names, levels, with_render,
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
    parser.add_argument("--fast", action="store_true", help="the synthetic cases only (no benchmark data needed)")
    parser.add_argument("--half", choices=sorted(HALVES), default="both")
    parser.add_argument("--cases", nargs="+")
    parser.add_argument("--seed", type=int, default=ground_truth.SET_SEED, help="seed of the ICT set")
    parser.add_argument("--no-peers", action="store_true")
    parser.add_argument("--nricp", action="store_true", help="run trimesh's nricp_amberg too (minutes a case)")
    parser.add_argument("--no-nricp", action="store_true", help="(the default) no nricp_amberg")
    parser.add_argument("--no-render", action="store_true")
    parser.add_argument("--subdiv", type=int, default=None, help="subdivision levels (default: the fit's)")
    parser.add_argument("--landmark-noise", type=float, default=None,
                        help="landmark placement noise, mm RMS, for every case (default: each case's own, 1-2 mm)")
    parser.add_argument("--set", action="append", default=[], metavar="PATH=VALUE",
                        help="set a FitOptions field for the fits, e.g. --set pin.spread=3.0 (repeatable)")
    args = parser.parse_args(argv)
    run(args.bench, args.out, args.cases, args.fast, not args.no_peers, args.nricp and not args.no_nricp,
        not args.no_render, args.subdiv, args.landmark_noise, half=args.half, seed=args.seed,
        settings=args.set)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []))
