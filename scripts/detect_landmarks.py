#!/usr/bin/env python3
"""head-recon-detect: finds the face landmarks on a raw scan (no landmark file needed).

Runs under the Python that has PyPI's mediapipe 0.10.14 (scripts/setup.sh installs it into
/opt/head_recon/mediapipe; scripts/head-recon-detect picks that Python); the command line
is addon/head_recon/core/detect_cli.py (see its --help).
"""
import os
import sys

here = os.path.dirname(os.path.realpath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(here), "addon"))

if __name__ == "__main__":
    try:
        from head_recon.core import detect_cli
        sys.exit(detect_cli.main(sys.argv[1:]))
    except SystemExit:
        raise
    except Exception as e:  # an internal error: one line, status 1
        print("head-recon-detect: internal error: %s: %s" % (type(e).__name__, " ".join(str(e).split())), file=sys.stderr)
        sys.exit(1)
