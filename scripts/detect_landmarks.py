#!/usr/bin/env python3
"""head-recon-detect: finds the face landmarks on a raw scan (no landmark file needed).

Runs under the Python that has PyPI's mediapipe 0.10.14 (scripts/setup.sh installs it into
/opt/head_recon/mediapipe; scripts/head-recon-detect picks that Python):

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
import sys

here = os.path.dirname(os.path.realpath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(here), "addon"))
os.environ.setdefault("GLOG_minloglevel", "2")
os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        print("head-recon-detect: error: " + message + " (see --help)", file=sys.stderr)
        sys.exit(2)


def main(argv):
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
    from head_recon.core import landmark_detect as ld
    from head_recon.core.errors import HeadReconError
    try:
        for out in (a.out, a.ibug68, a.picture):
            if out and not os.path.isdir(os.path.dirname(os.path.abspath(out))):
                raise ld.InputError("%s: its folder does not exist" % out)
        ok, why = ld.detector_available()
        if not ok:
            raise ld.DetectorMissing(why)
        scan = ld.load_scan(a.scan)
        opts = ld.DetectOptions(fallback=not a.no_fallback, use_colours=not a.no_colours)
        with _quiet_stderr():
            det = ld.detect(scan, ld.load_template_json(), opts)
        ld.save_detection(det, a.out, a.ibug68, scan_path=a.scan)
        if a.picture:
            ld.write_png(a.picture, ld.picture(scan, det))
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
            ("review: " + ", ".join(r for r in review if r in ld._key_names())) if review else "all confident",
            a.out))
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


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv[1:]))
    except Exception as e:  # an internal error: one line, status 1
        print("head-recon-detect: internal error: %s: %s" % (type(e).__name__, " ".join(str(e).split())), file=sys.stderr)
        sys.exit(1)
