#!/usr/bin/env bash
# Builds everything (via setup.sh) and runs every test: the C++ tests through CTest (with the
# bad-input corpus, tests/corpus), a short fuzzing run of the readers (scripts/fuzz.sh), the
# core, the CLI and the C++ tests under ASan + UBSan: the corpus and whole fits through the
# CLI, then the C++ tests but five whole fits those cover (scripts/sanitize.sh; its longest
# stage: 6 minutes with a warm ccache and 12 with a cold one on two quiet cores, some 13 and
# 30-40 at load 4-7; docs/design.md, "Hostile input"; HEAD_RECON_SKIP_SANITIZE=1 leaves it
# out), then the Python tests inside Debian's Blender 3.4 (pytest, run by tests/blender/run_tests.py),
# then the same tests with PyPI's bpy 4.5 LTS (current Blender; installed by setup.sh); the
# landmark detector's tests run in the Python that has mediapipe (tests/detect).
# Exits non-zero if any test fails.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${HEAD_RECON_BUILD_DIR:-$here/build}"

bash "$here/scripts/setup.sh"

echo "== C++ tests (CTest) =="
ctest --test-dir "$build_dir" --output-on-failure -j "$(nproc)"

echo "== Fuzzing the readers (libFuzzer, 15 s each) =="
bash "$here/scripts/fuzz.sh"

echo "== Landmark detection tests (in the Python that has mediapipe) =="
HEAD_RECON_BUILD_DIR="$build_dir" "${HEAD_RECON_OPT:-/opt/head_recon}/mediapipe/bin/python" -m pytest -q -p no:cacheprovider \
  -W ignore::DeprecationWarning -W ignore::UserWarning "$here/tests/detect"

if [ "${HEAD_RECON_SKIP_SANITIZE:-0}" != 1 ]; then
  echo "== ASan + UBSan: the corpus and whole fits through the sanitized CLI, the C++ tests =="
  bash "$here/scripts/sanitize.sh"
fi

echo "== Python tests inside Blender =="
HEAD_RECON_BUILD_DIR="$build_dir" blender -b --factory-startup --python-exit-code 1 \
  -P "$here/tests/blender/run_tests.py" -- "$@"

echo "== Python tests with PyPI's bpy (Blender 4.5 LTS) =="
HEAD_RECON_BUILD_DIR="$build_dir" "${HEAD_RECON_OPT:-/opt/head_recon}/bpy45/bin/python" \
  "$here/tests/blender/run_tests_bpy.py" "$@"
