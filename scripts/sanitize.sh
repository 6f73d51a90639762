#!/usr/bin/env bash
# Builds with AddressSanitizer + UndefinedBehaviorSanitizer in build-asan/ (-O1 -g1: line
# numbers in the reports, about 40 % less compile time than -O2 -g; no Python module, no
# benchmarks) and runs the whole pipeline under them. Any sanitizer report fails the run
# (UBSan does not recover; ASan aborts).
#   bash scripts/sanitize.sh          # CI's subset: the core and the CLI; the bad-input corpus
#                                     # through the CLI and whole fits of a generated scan
#   bash scripts/sanitize.sh --all    # also the C++ tests (ctest), built sanitized
#   bash scripts/sanitize.sh --all -R PATTERN   # only the ctest tests matching PATTERN
# The C++ tests are not in CI's subset: their 35 files would double a build that takes some 20
# minutes on two cores (docs/design.md, "Hostile input"). ccache is used when installed.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${HEAD_RECON_ASAN_BUILD_DIR:-$here/build-asan}"
all=0
ctest_args=()
while [ $# -gt 0 ]; do
  case "$1" in
    --all) all=1 ;;
    -R) ctest_args=(-R "$2"); shift ;;
    *) echo "usage: $0 [--all [-R PATTERN]]" >&2; exit 2 ;;
  esac
  shift
done
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
start=$(date +%s)
cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE="-O1 -g1 -DNDEBUG" \
  -DHEAD_RECON_SANITIZE=ON -DHEAD_RECON_BUILD_PYTHON=OFF -DHEAD_RECON_BUILD_BENCHMARKS=OFF \
  -DHEAD_RECON_BUILD_TESTS=$([ $all = 1 ] && echo ON || echo OFF) "${launcher[@]}" >/dev/null
targets=(head-recon)
[ $all = 1 ] && targets+=(head_recon_tests)
cmake --build "$build" -j 2 --target "${targets[@]}"
echo "sanitize: built ${targets[*]} in $(( $(date +%s) - start )) s"
# Leaks in the libraries' one-time allocations (TBB, Embree, Open3D) are not the project's.
export ASAN_OPTIONS="detect_leaks=0:abort_on_error=1:${ASAN_OPTIONS:-}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:${UBSAN_OPTIONS:-}"
cli="$build/head-recon"
work="$(mktemp -d "${TMPDIR:-/tmp}/head_recon_sanitize.XXXXXX")"
trap 'rm -rf "$work"' EXIT
run_start=$(date +%s)
# The corpus: a crash is a sanitizer report here (the runner counts exit codes other than 0 and 2).
/usr/bin/python3 "$here/tests/corpus/run_corpus.py" --cli "$cli" --timeout 600
# Whole fits: a mesh scan (every stage, with hole filling and repair), the same decimated
# (a low decimate threshold is not a CLI option: a scan over 1.5M triangles would take
# minutes here, so the decimation runs through `decimate` and the fit of its output), and
# its vertices as a point cloud (reconstruction).
/usr/bin/python3 "$here/scripts/big_scan.py" "$work" --grid 2 --cloud 20000 >/dev/null
"$cli" fit --scan "$work/big_scan.ply" --landmarks "$work/big_scan_landmarks.json" --out "$work/fit.obj" \
  --report "$work/fit.json" >/dev/null
"$cli" decimate "$work/big_scan.ply" "$work/decimated.ply" --triangles 20000 >/dev/null
"$cli" fit --scan "$work/decimated.ply" --landmarks "$work/big_scan_landmarks.json" --out "$work/fit_d.obj" >/dev/null
"$cli" fit --scan "$work/big_scan_cloud.xyz" --landmarks "$work/big_scan_landmarks.json" --out "$work/fit_c.obj" >/dev/null
"$cli" info "$work/fit.obj" >/dev/null
"$cli" distance "$work/fit.obj" "$work/big_scan.ply" >/dev/null
echo "sanitize: corpus and fits through the sanitized CLI in $(( $(date +%s) - run_start )) s, no reports"
if [ $all = 1 ]; then
  ctest --test-dir "$build" --output-on-failure -j 2 "${ctest_args[@]}"
fi
