"""The landmark detector's command line (no bpy): head-recon-detect, and the add-on's and
fit_blend.py's way to run the detector under the Python that has mediapipe.

    head-recon-detect SCAN --out L.json [--ibug68 I.json] [--picture P.png] [--no-fallback] [--json]

Writes the project's landmark JSON (every iBUG-68 name and the 20 key points, with a
`confidence` per point, the names to `review`, and `detection`: method, views, seconds),
which `head-recon fit --landmarks` reads; --ibug68 also writes the 68 points as a JSON list
in iBUG order. Exit status 0 on success; 2 on bad input or no face found, with one line
`head-recon-detect: error: ...`; 1 on an internal error.
"""
import argparse
import json
import os
import subprocess
import sys

from . import feature_layout
from . import landmark_detect as ld
from .errors import HeadReconError, InputError

os.environ.setdefault("GLOG_minloglevel", "2")
os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")

MEDIAPIPE_ENV = "HEAD_RECON_MEDIAPIPE"


def mediapipe_python():
    """The Python that has mediapipe: $HEAD_RECON_MEDIAPIPE/bin/python, default /opt/head_recon/mediapipe."""
    return os.path.join(os.environ.get(MEDIAPIPE_ENV, ld.MEDIAPIPE_PREFIX), "bin", "python")


def run_detector(scan_path, out_path, ibug_path=None, timeout=600):
    """Runs the detector in its own Python (the one with mediapipe) on a scan file; returns the
    landmark JSON it wrote, parsed. Raises ld.DetectorMissing when that Python is missing,
    InputError with the detector's one-line message on bad input or no face."""
    python = mediapipe_python()
    if not os.path.isfile(python):
        raise ld.DetectorMissing("mediapipe is not installed (%s is missing): %s" % (python, ld.INSTALL_HINT))
    package_parent = os.path.dirname(os.path.dirname(os.path.dirname(os.path.realpath(__file__))))
    code = ("import sys; sys.path.insert(0, %r); from head_recon.core import detect_cli; "
            "sys.exit(detect_cli.main(sys.argv[1:]))" % package_parent)
    args = [python, "-c", code, scan_path, "--out", out_path] + (["--ibug68", ibug_path] if ibug_path else [])
    try:
        p = subprocess.run(args, capture_output=True, text=True, timeout=timeout)
    except (OSError, subprocess.TimeoutExpired) as e:
        raise ld.DetectorMissing("the landmark detector could not run (%s): %s" % (e, ld.INSTALL_HINT)) from e
    if p.returncode != 0:
        lines = [x for x in p.stderr.splitlines() if x.strip()]
        last = lines[-1] if lines else "exit status %d" % p.returncode
        prefix = "head-recon-detect: error: "
        if last.startswith(prefix):
            last = last[len(prefix):]
        if "mediapipe is not installed" in last:
            raise ld.DetectorMissing(last)
        raise InputError(last)
    with open(out_path) as f:
        return json.load(f)


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        print("head-recon-detect: error: " + message + " (see --help)", file=sys.stderr)
        sys.exit(2)


def main(argv):
    """The command line; returns the exit status."""
    p = _Parser(prog="head-recon-detect", description=__doc__.split("\n\n")[0])
    p.add_argument("scan", help="mesh or point cloud (.obj .ply .stl .off .xyz)")
    p.add_argument("--out", required=True, help="landmark JSON to write (the project's format)")
    p.add_argument("--ibug68", help="also write the 68 points as a JSON list in iBUG order")
    p.add_argument("--picture", help="also write a PNG: the front view with the points")
    p.add_argument("--no-fallback", action="store_true", help="fail rather than place points geometrically")
    p.add_argument("--no-colours", action="store_true", help="render plain grey even where the scan has colours")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    a = p.parse_args(argv)
    import warnings
    warnings.filterwarnings("ignore")
    try:
        for out in (a.out, a.ibug68, a.picture):
            if out and not os.path.isdir(os.path.dirname(os.path.abspath(out))):
                raise InputError("%s: its folder does not exist" % out)
        ok, why = ld.detector_available()
        if not ok:
            raise ld.DetectorMissing(why)
        scan = ld.load_scan(a.scan)
        layout = feature_layout.layout_for()
        opts = ld.DetectOptions(fallback=not a.no_fallback, use_colours=not a.no_colours)
        with _quiet_stderr():
            det = ld.detect(scan, layout, opts)
        wrote_ibug = ld.save_detection(det, a.out, a.ibug68, scan_path=a.scan)
        if a.picture:
            ld.write_png(a.picture, ld.picture(scan, det, layout=layout))
    except HeadReconError as e:
        msg = _one_line(e)
        print("head-recon-detect: error: " + (msg if a.scan in msg else a.scan + ": " + msg), file=sys.stderr)
        return 2
    doc = ld.detection_json(det, a.scan)
    if a.json:
        print(json.dumps(doc, indent=1))
    else:
        review = det.review()
        print("head-recon-detect: %s: %d points by %s (score %.2f) in %.2f s; %s; wrote %s" % (
            a.scan, len(det.points), det.method, det.score, det.seconds.get("total", 0.0),
            ("review: " + ", ".join(r for r in review if r in layout.key_names)) if review else "all confident",
            a.out + ((", " + a.ibug68) if a.ibug68 and wrote_ibug else
                     (" (no iBUG-68 file: the geometric fallback places only the key points)" if a.ibug68 else ""))))
    return 0


def _one_line(e):
    return " ".join(str(e).split())


class _quiet_stderr:
    """MediaPipe's C++ logs to file descriptor 2; keep it off the user's terminal."""

    def __enter__(self):
        sys.stderr.flush()
        self.saved = os.dup(2)
        self.null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(self.null, 2)

    def __exit__(self, *exc):
        os.dup2(self.saved, 2)
        os.close(self.saved)
        os.close(self.null)
        return False


