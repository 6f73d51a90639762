"""Runs the same Blender tests with PyPI's bpy module (current Blender) instead of the blender binary.

    /opt/head_recon/bpy45/bin/python tests/blender/run_tests_bpy.py [pytest args]

bpy is imported first, so the tests see the module's Blender (4.5 LTS in that venv);
everything else is run_tests.py's: addon/ on sys.path, pytest over tests/python and
tests/blender, its exit code (no tests collected counts as a failure). Tests that need a
window (Xvfb) or the blender binary skip themselves.
"""

import os
import sys

import bpy  # noqa: F401  (fails loudly when the venv has no bpy)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import run_tests  # noqa: E402

if __name__ == "__main__":
    if "--" not in sys.argv:
        sys.argv.insert(1, "--")
    sys.exit(run_tests.main())
