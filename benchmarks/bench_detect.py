#!/usr/bin/env python3
"""Landmark detection on ground truth from ../shared/bench (a program that prints figures).

    /opt/head_recon/mediapipe/bin/python benchmarks/bench_detect.py [--bench DIR] [--out DIR] [--fit] [--compare] [--cases N]

Cases: ICT Face Model subjects (skin only, identities and expressions blended, in mm, in
random poses; truth: the 68 landmark vertices), menpo3d's James (.ljson, 68 points),
MeshMonk's demo face (5 points), Lee Perry-Smith (no truth: detection only). Prints the
error per key point (the 17 key points with an iBUG index) and over all 68, mean and P95 in
mm, points on the wrong feature (over 10 mm), detection seconds; a 200k-triangle scan's
time; with --fit the fit with detected against true landmarks (head-recon fit). Writes the
front view with detected (green..red by confidence) and true (blue) points per case to --out.
With --compare, every iBUG point of the ICT cases by its MediaPipe index, by the template
transfer and (0-16) by the outline search, on the even and the odd cases apart, the way each
mirror pair would take when chosen on the even cases, and what that gives on both halves.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import warnings

import numpy as np

here = os.path.dirname(os.path.realpath(__file__))
root = os.path.dirname(here)
sys.path.insert(0, os.path.join(root, "addon"))
warnings.filterwarnings("ignore")
os.environ.setdefault("GLOG_minloglevel", "2")

from head_recon.core import feature_layout  # noqa: E402
from head_recon.core import landmark_detect as ld  # noqa: E402
from head_recon.core import native as native_loader  # noqa: E402

WRONG_FEATURE_MM = 10.0


def rotation(rng):
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def ict_cases(bench, nat, rng, n):
    d = os.path.join(bench, "ict-facekit")
    if not os.path.isdir(d):
        return []
    neutral = nat.load_mesh(os.path.join(d, "generic_neutral_mesh.obj"))
    V0 = np.asarray(neutral.V)
    F = np.asarray(neutral.F)
    skin = 11248
    keep = (F[:, :3] < skin).all(1) & ((F[:, 3] < skin) | (F[:, 3] < 0))
    F = F[keep]
    lm = json.load(open(os.path.join(d, "vertex_indices.json")))["idx_to_landmark_verts"]
    ids = sorted(f[:-4] for f in os.listdir(d) if f.startswith("identity"))
    exprs = ["jawOpen", "mouthSmile_L", "mouthSmile_R", "eyeBlink_L", "eyeBlink_R", "browInnerUp_L", "mouthPucker", "jawLeft"]
    cache = {}

    def shape(name):
        if name not in cache:
            cache[name] = np.asarray(nat.load_mesh(os.path.join(d, name + ".obj")).V) - V0
        return cache[name]
    out = []
    for k in range(n):
        V = V0.copy()
        title = []
        if k > 0:
            for name in rng.choice(ids, 2, replace=False):
                w = rng.uniform(-1.5, 1.5)
                V = V + w * shape(name)
                title.append("%s%+.1f" % (name[-3:], w))
            for name in rng.choice(exprs, 1 + (k % 2), replace=False):
                w = rng.uniform(0.3, 0.9)
                V = V + w * shape(name)
                title.append("%s%.1f" % (name, w))
        V = V[:skin] * 10.0  # cm -> mm
        truth = V[lm]
        R = rotation(rng) if k > 0 else np.eye(3)
        t = rng.normal(size=3) * 100
        out.append(("ict%02d %s" % (k, " ".join(title) or "neutral"), V @ R.T + t, F, truth @ R.T + t, "ibug68", 1.0))
    return out


def james_case(bench, nat):
    d = os.path.join(bench, "menpo3d-james")
    if not os.path.isdir(d):
        return []
    lm = nat.load_landmarks(os.path.join(d, "james.ljson"), feature_layout.layout_for().template)
    return [("james", os.path.join(d, "james.obj"), None, lm, "named", 1.0)]


def meshmonk_case(bench):
    d = os.path.join(bench, "meshmonk-demoface")
    if not os.path.isdir(d):
        return []
    P = np.loadtxt(os.path.join(d, "DemoFaceLandmarks.csv"), delimiter=",")
    return [("meshmonk", os.path.join(d, "DemoFace_10K.obj"), None, P, "five", 1.0)]


def lee_case(bench):
    p = os.path.join(bench, "lee-perry-smith", "LeePerrySmith.obj")
    return [("lee-perry-smith", p, None, None, "none", 1000.0)] if os.path.isfile(p) else []


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bench", default=os.path.join(root, "..", "shared", "bench"))
    ap.add_argument("--out", default=os.path.join(root, "out", "bench_detect"))
    ap.add_argument("--cases", type=int, default=8, help="ICT subjects")
    ap.add_argument("--fit", action="store_true", help="also fit with detected and with true landmarks")
    ap.add_argument("--compare", action="store_true",
                    help="every iBUG point both by its MediaPipe index and by the template transfer, per half of the ICT cases")
    a = ap.parse_args()
    if not os.path.isdir(a.bench):
        print("bench_detect: %s is absent: no benchmark data, nothing measured" % a.bench)
        return 0
    ok, why = ld.detector_available()
    if not ok:
        print("bench_detect: " + why)
        return 2
    os.makedirs(a.out, exist_ok=True)
    nat = native_loader.module()
    with open(feature_layout.default_template_path()) as f:
        tmpl = json.load(f)
    ibug_names = {int(k): v for k, v in tmpl["ibug68"].items()}
    key_ibug = [p["ibug68"] for p in tmpl["feature_points"] if p.get("key") and p.get("ibug68") is not None]
    rng = np.random.default_rng(7)
    cases = ict_cases(a.bench, nat, rng, a.cases) + james_case(a.bench, nat) + meshmonk_case(a.bench) + lee_case(a.bench)
    per_key = {i: [] for i in key_ibug}
    compare = []  # ICT cases: (half, direct errors 68, transfer errors 68)
    all_err, key_err, rows, fits = [], [], [], []
    ld._detectors()
    for name, scan_in, F, truth, kind, to_mm in cases:
        if isinstance(scan_in, str):
            try:
                scan = ld.load_scan(scan_in, nat)
            except ld.InputError as e:
                rows.append((name, "unreadable", " ".join(str(e).split())[:100]))
                continue
            scan_path = scan_in
        else:
            scan = ld.Scan(scan_in, F, native=nat)
            scan_path = None
        t = time.perf_counter()
        try:
            det = ld.detect(scan, options=ld.DetectOptions(transfer=tuple(ibug_names.values()), outline=(
                tuple(ibug_names[i] for i in range(17)))) if a.compare else None)
        except ld.NoFaceFound as e:
            rows.append((name, "no face", str(e)))
            continue
        secs = time.perf_counter() - t
        errs = {}
        if kind == "ibug68":
            for i in range(68):
                errs[i] = float(np.linalg.norm(det.ibug68[i] - truth[i]))
        elif kind == "named":
            inv = {v: k for k, v in ibug_names.items()}
            for n, p in truth.points.items():
                if n in inv:
                    errs[inv[n]] = float(np.linalg.norm(det.points[n] - np.asarray(p)))
        elif kind == "five":
            # MeshMonk's five: two eye points, the nose tip, two mouth corners (x grows to the subject's left)
            e = {}
            for i, (a_, b_) in enumerate([(36, 39), (45, 42)]):
                e[a_] = min(np.linalg.norm(det.ibug68[a_] - truth[i]), np.linalg.norm(det.ibug68[b_] - truth[i]))
            e[30] = np.linalg.norm(det.ibug68[30] - truth[2])
            e[48] = np.linalg.norm(det.ibug68[48] - truth[3])
            e[54] = np.linalg.norm(det.ibug68[54] - truth[4])
            errs = {k: float(v) for k, v in e.items()}
        errs = {k: v * to_mm for k, v in errs.items()}
        if a.compare and kind == "ibug68" and det.transfer68 is not None:
            ol = np.full((68, 3), np.nan) if det.outline17 is None else np.vstack([det.outline17, np.full((51, 3), np.nan)])
            compare.append((len(compare) % 2, to_mm * np.linalg.norm(det.direct68 - truth, axis=1),
                            to_mm * np.linalg.norm(det.transfer68 - truth, axis=1),
                            to_mm * np.linalg.norm(ol - truth, axis=1)))
        for i, v in errs.items():
            all_err.append(v)
            if i in per_key:
                per_key[i].append(v)
                key_err.append(v)
        ke = [errs[i] for i in key_ibug if i in errs]
        wrong = sum(1 for v in errs.values() if v > WRONG_FEATURE_MM)
        rows.append((name, det.method, "%.2f" % det.score, len(scan.V), 0 if scan.F is None else len(scan.F),
                     "%.2f" % secs, "%.2f" % np.mean(ke) if ke else "-", "%.2f" % np.percentile(ke, 95) if ke else "-",
                     "%.2f" % np.mean(list(errs.values())) if errs else "-", wrong, len(det.review())))
        truth_named = None
        if kind == "ibug68":
            truth_named = {ibug_names[i]: truth[i] for i in range(68)}
        elif kind == "named":
            truth_named = {n: np.asarray(p) for n, p in truth.points.items()}
        ld.write_png(os.path.join(a.out, name.split()[0] + ".png"), ld.picture(scan, det, truth=truth_named))
        if a.fit and kind in ("ibug68", "named") and len(fits) < 3:
            fits.append(fit_compare(name, scan, scan_path, det, truth_named, a.out, to_mm))
    print("\nDetection per case (errors in mm; key = the 17 key points with an iBUG index)")
    print("%-44s %-9s %5s %7s %7s %6s %8s %7s %8s %6s %6s" % ("case", "method", "score", "verts", "faces", "sec",
                                                              "key mean", "key P95", "68 mean", ">10mm", "review"))
    for r in rows:
        if len(r) == 3:
            print("%-44s %s: %s" % r)
        else:
            print("%-44s %-9s %5s %7d %7d %6s %8s %7s %8s %6d %6d" % r)
    print("\nPer key point over the cases (mm): mean, P95, max, n")
    for i in key_ibug:
        v = per_key[i]
        if v:
            print("  %-24s %6.2f %6.2f %6.2f %3d" % (ibug_names[i], np.mean(v), np.percentile(v, 95), np.max(v), len(v)))
    if key_err:
        print("\nAll key points: mean %.2f mm, P95 %.2f mm, max %.2f mm (targets: mean <= 2, P95 <= 4); all 68: mean %.2f, "
              "P95 %.2f; over %g mm (wrong feature): %d of %d" % (
                  np.mean(key_err), np.percentile(key_err, 95), np.max(key_err), np.mean(all_err),
                  np.percentile(all_err, 95), WRONG_FEATURE_MM, sum(v > WRONG_FEATURE_MM for v in all_err), len(all_err)))
    if compare:
        print_compare(compare, key_ibug, ibug_names)
    timing(nat, tmpl, a.bench)
    if fits:
        print("\nFit with detected vs true landmarks (head-recon fit; mm)")
        print("%-30s %-9s %10s %10s %12s" % ("case", "landmarks", "scan->res", "P95", "key lm err"))
        for f in fits:
            for r in f:
                print("%-30s %-9s %10.3f %10.3f %12.3f" % r)
    print("\npictures: %s" % a.out)
    return 0


def print_compare(compare, key_ibug, ibug_names):
    """Per iBUG point: mean error by its MediaPipe index and by the template transfer, on the
    even and the odd ICT cases (two halves of different people)."""
    print("\nMediaPipe index vs template transfer vs outline search (ICT cases; mean mm; halves: even / odd cases)")
    print("  %-26s %8s %8s %8s   %8s %8s %8s" % ("point", "index A", "transf A", "outln A", "index B", "transf B", "outln B"))
    for i in range(68):
        row = []
        for half in (0, 1):
            d = [c[1][i] for c in compare if c[0] == half and np.isfinite(c[1][i])]
            t = [c[2][i] for c in compare if c[0] == half and np.isfinite(c[2][i])]
            o = [c[3][i] for c in compare if c[0] == half and np.isfinite(c[3][i])]
            row += [np.mean(d) if d else np.nan, np.mean(t) if t else np.nan, np.mean(o) if o else np.nan]
        mark = "*" if i in key_ibug else " "
        print("%s %-26s %8.2f %8.2f %8.2f   %8.2f %8.2f %8.2f" % (mark, ibug_names[i], *row))
    # the method each mirror pair would take, chosen on half A alone, and what it gives on both
    layout = feature_layout.layout_for()
    index = {n: i for i, n in ibug_names.items()}
    choice = {}
    for i in range(68):
        pair = [i, index.get(layout.mirror.get(ibug_names[i]) or "", i)]
        means = []
        for m in (1, 2, 3):
            v = [c[m][j] for c in compare if c[0] == 0 for j in pair]
            means.append(np.mean(v) if np.isfinite(v).all() else np.inf)
        choice[i] = int(np.argmin(means))
    print("chosen on half A: transfer %s; outline %s" % (
        tuple(ibug_names[i] for i in range(68) if choice[i] == 1), tuple(ibug_names[i] for i in range(68) if choice[i] == 2)))
    for half in (0, 1):
        e = np.array([[c[1 + choice[i]][i] for i in key_ibug] for c in compare if c[0] == half])
        d = np.array([[c[1][i] for i in key_ibug] for c in compare if c[0] == half])
        print("  half %s key points: chosen mean %.2f P95 %.2f max %.2f; MediaPipe index alone mean %.2f P95 %.2f" % (
            "AB"[half], e.mean(), np.percentile(e, 95), e.max(), d.mean(), np.percentile(d, 95)))


def timing(nat, tmpl, bench):
    """Detection time on a ~200k-triangle scan (the ICT neutral skin, Loop-subdivided)."""
    d = os.path.join(bench, "ict-facekit", "generic_neutral_mesh.obj")
    if not os.path.isfile(d):
        return
    m = nat.load_mesh(d)
    V = np.asarray(m.V)
    F = np.asarray(m.F)
    keep = (F[:, :3] < 11248).all(1) & ((F[:, 3] < 11248) | (F[:, 3] < 0))
    tri = []
    for f in F[keep]:
        tri.append(f[:3])
        if f[3] >= 0:
            tri.append([f[0], f[2], f[3]])
    tri = np.array(tri, dtype=np.int32)
    mesh = nat.Mesh()
    mesh.V = V * 10.0
    mesh.F = tri
    for levels in (1, 2):
        o = nat.SubdivideOptions()
        o.levels = levels
        sm = nat.loop_subdivide(mesh, o).mesh
        Vs, Fs = np.asarray(sm.V), np.asarray(sm.F)
        times, stages = [], None
        for _ in range(3):
            t = time.perf_counter()
            scan = ld.Scan(Vs, Fs, native=nat)
            det = ld.detect(scan)
            times.append(time.perf_counter() - t)
            stages = det.seconds
        print("\nTime on a %d-triangle scan: %.2f s median of 3 (BVH build included; the model loads once "
              "per process, %.2f s, not counted); last run: %s" % (
                  len(Fs), float(np.median(times)), stages.get("model_load", 0.0),
                  ", ".join("%s %.2f" % (k, v) for k, v in stages.items() if k not in ("model_load", "total"))))


def fit_compare(name, scan, scan_path, det, truth, out, to_mm):
    cli = os.path.join(root, "build", "head-recon")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        if scan_path is None:
            scan_path = os.path.join(tmp, "scan.ply")
            m = native_loader.module().Mesh()
            m.V = scan.V
            m.F = scan.tri.astype(np.int32)
            native_loader.module().save_mesh(scan_path, m)
        key = [n for n in feature_layout.layout_for().key_names if n in truth]
        for label, pts in (("detected", det.points), ("true", truth)):
            lp = os.path.join(tmp, label + ".json")
            names = set(truth) if label == "true" else set(det.points)
            doc = {"format": "head_recon.landmarks", "version": 1, "units": "mm",
                   "points": {n: [float(x) for x in pts[n]] for n in names}}
            json.dump(doc, open(lp, "w"))
            res = os.path.join(tmp, label + ".obj")
            rep = os.path.join(tmp, label + "_report.json")
            p = subprocess.run([cli, "fit", "--scan", scan_path, "--landmarks", lp, "--out", res, "--report", rep],
                               capture_output=True, text=True)
            if p.returncode != 0:
                rows.append((name[:30], label, float("nan"), float("nan"), float("nan")))
                continue
            r = json.load(open(rep))
            fitted = native_loader.module().load_mesh(res)
            # the fitted head's key vertices against the true points
            tj = json.load(open(feature_layout.default_template_path()))
            vid = {p_["name"]: p_["vertex"] for p_ in tj["feature_points"]}
            Vf = np.asarray(fitted.V)
            errs = [np.linalg.norm(Vf[vid[n]] - truth[n]) for n in key if vid.get(n) is not None and vid[n] < len(Vf)]
            s2r = r.get("scan_to_result", {})
            rows.append((name[:30], label, to_mm * float(r.get("scan_to_result_mean", s2r.get("mean", float("nan")))),
                         to_mm * float(r.get("scan_to_result_p95", s2r.get("p95", float("nan")))),
                         to_mm * float(np.mean(errs)) if errs else float("nan")))
    return rows


if __name__ == "__main__":
    sys.exit(main())
