#!/usr/bin/env bash
# Builds the core, the CLI and the C++ tests with AddressSanitizer + UndefinedBehaviorSanitizer
# in build-asan/ (no Python module, no benchmarks) and runs the C++ tests and the bad-input
# corpus through the sanitized CLI: the whole pipeline, not only the readers. Any sanitizer
# report fails the run (UBSan does not recover; ASan aborts).
#   bash scripts/sanitize.sh [ctest -R pattern]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${HEAD_RECON_ASAN_BUILD_DIR:-$here/build-asan}"
cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DHEAD_RECON_SANITIZE=ON \
  -DHEAD_RECON_BUILD_PYTHON=OFF -DHEAD_RECON_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build "$build" -j 2 --target head_recon_tests head-recon
# Leaks in the libraries' one-time allocations (TBB, Embree, Open3D) are not the project's.
export ASAN_OPTIONS="detect_leaks=0:abort_on_error=1:${ASAN_OPTIONS:-}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:${UBSAN_OPTIONS:-}"
ctest --test-dir "$build" --output-on-failure -j 2 ${1:+-R "$1"}
