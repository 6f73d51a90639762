"""Runs head_recon's Python tests inside Blender and exits Blender with pytest's exit code.

    blender -b --factory-startup --python-exit-code 1 -P tests/blender/run_tests.py -- [pytest args]

Puts the repository's addon/ folder on sys.path, then runs pytest over tests/python
(plain-Python tests, when present) and tests/blender (tests that use the real bpy).
"No tests collected" counts as a failure: a run that tests nothing must not pass.
"""

import os
import sys

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ADDON_DIR = os.path.join(REPO, "addon")
TEST_DIRS = ("tests/python", "tests/blender")


def main():
    if ADDON_DIR not in sys.path:
        sys.path.insert(0, ADDON_DIR)
    extra = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    paths = [os.path.join(REPO, d) for d in TEST_DIRS if os.path.isdir(os.path.join(REPO, d))]
    args = paths + ["-q", "--rootdir", REPO, "-p", "no:cacheprovider"] + extra
    code = int(pytest.main(args))
    if code == pytest.ExitCode.NO_TESTS_COLLECTED:
        print("run_tests: no tests were collected; treating the run as failed", file=sys.stderr)
        code = 1
    return code


if __name__ == "__main__":
    sys.exit(main())
