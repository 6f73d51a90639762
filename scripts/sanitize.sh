#!/usr/bin/env bash
# Builds with AddressSanitizer + UndefinedBehaviorSanitizer in build-asan/ (-O1 -g1: line
# numbers in the reports, about 40 % less compile time than -O2 -g; no Python module, no
# benchmarks) and runs the whole pipeline under them. Any sanitizer report fails the run
# (UBSan does not recover; ASan aborts).
#   bash scripts/sanitize.sh          # CI's run: the bad-input corpus and whole fits through
#                                     # the sanitized CLI, then the C++ tests but five (below)
#   bash scripts/sanitize.sh --all    # the same with every C++ test
#   bash scripts/sanitize.sh --cli    # only the core and the CLI: the corpus and the fits
#   bash scripts/sanitize.sh --all -R PATTERN   # only the ctest tests matching PATTERN (one
#                                     # process per test, as CTest runs them)
# The C++ tests run in two processes side by side, each running its share in one process
# (GoogleTest's own runner), so a suite's shared setup (FitSteps fits the whole pipeline once
# for its 16 tests) runs once, not once per test as under CTest (the whole suite: 38 min under
# CTest, 16 in two processes; docs/design.md, "Hostile input"). CI leaves out five tests of
# 1.5 to 3.5 minutes each here, whole fits that the fits below already run through the same
# sanitized code:
#   FitCli.FiveMillionTriangleScan        the decimation: `decimate` and the fit of its
#                                         output below, FitSteps.PrepareDecimatesOnlyADenseScan
#   FitCli.KeepGenericLeavesThoseGroupsAsTheGeneric   the decimated fit below keeps the same groups
#   FitCli.SampleFitsWithTheSubdividedTemplatesTopology   the default fit with its report below
#   Pipeline.GivenFacialKeyPointsEndAtTheirClosestScanPoint   two fits, pinning on and off
#   FitSteps.TheStepsInOrderAreFitHead    a fit against the steps the other FitSteps tests run
# The run prints them; `--all` runs them too. FitCli.DetectedLandmarksOnASphereFindNoFace runs
# the detector, which needs the Python module of the normal build (setup.sh). ccache is used
# when installed.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${HEAD_RECON_ASAN_BUILD_DIR:-$here/build-asan}"
mode=ci
ctest_args=()
while [ $# -gt 0 ]; do
  case "$1" in
    --all) mode=all ;;
    --cli) mode=cli ;;
    -R) ctest_args=(-R "$2"); shift ;;
    *) echo "usage: $0 [--all [-R PATTERN] | --cli]" >&2; exit 2 ;;
  esac
  shift
done
excluded=(FitCli.FiveMillionTriangleScan FitCli.KeepGenericLeavesThoseGroupsAsTheGeneric
  FitCli.SampleFitsWithTheSubdividedTemplatesTopology
  Pipeline.GivenFacialKeyPointsEndAtTheirClosestScanPoint FitSteps.TheStepsInOrderAreFitHead)
[ $mode = ci ] || excluded=()
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
start=$(date +%s)
cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE="-O1 -g1 -DNDEBUG" \
  -DHEAD_RECON_SANITIZE=ON -DHEAD_RECON_BUILD_PYTHON=OFF -DHEAD_RECON_BUILD_BENCHMARKS=OFF \
  -DHEAD_RECON_BUILD_TESTS=$([ $mode = cli ] && echo OFF || echo ON) "${launcher[@]}" >/dev/null
targets=(head-recon)
[ $mode = cli ] || targets+=(head_recon_tests addon_data)
cmake --build "$build" -j 2 --target "${targets[@]}"
echo "sanitize: built ${targets[*]} in $(( $(date +%s) - start )) s"
# Leaks in the libraries' one-time allocations (TBB, Embree, Open3D) are not the project's.
export ASAN_OPTIONS="detect_leaks=0:abort_on_error=1:${ASAN_OPTIONS:-}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:${UBSAN_OPTIONS:-}"
cli="$build/head-recon"
work="$(mktemp -d "${TMPDIR:-/tmp}/head_recon_sanitize.XXXXXX")"
trap 'rm -rf "$work"' EXIT
if [ ${#ctest_args[@]} -gt 0 ]; then
  ctest --test-dir "$build" --output-on-failure -j 2 "${ctest_args[@]}"
  exit 0
fi
run_start=$(date +%s)
# The corpus: a crash is a sanitizer report here (the runner counts exit codes other than 0 and 2).
/usr/bin/python3 "$here/tests/corpus/run_corpus.py" --cli "$cli" --timeout 600
# Whole fits: a mesh scan (every stage, with hole filling and repair), the same decimated
# (a low decimate threshold is not a CLI option: a scan over 1.5M triangles would take
# minutes here, so the decimation runs through `decimate` and the fit of its output, with the
# scalp and the neck kept as the generic), and its vertices as a point cloud (reconstruction).
/usr/bin/python3 "$here/scripts/big_scan.py" "$work" --grid 2 --cloud 20000 >/dev/null
"$cli" fit --scan "$work/big_scan.ply" --landmarks "$work/big_scan_landmarks.json" --out "$work/fit.obj" \
  --report "$work/fit.json" >/dev/null
"$cli" decimate "$work/big_scan.ply" "$work/decimated.ply" --triangles 20000 >/dev/null
"$cli" fit --scan "$work/decimated.ply" --landmarks "$work/big_scan_landmarks.json" --out "$work/fit_d.obj" \
  --generic-frame --keep-generic scalp,neck >/dev/null
"$cli" fit --scan "$work/big_scan_cloud.xyz" --landmarks "$work/big_scan_landmarks.json" --out "$work/fit_c.obj" >/dev/null
"$cli" info "$work/fit.obj" >/dev/null
"$cli" distance "$work/fit.obj" "$work/big_scan.ply" >/dev/null
echo "sanitize: corpus and fits through the sanitized CLI in $(( $(date +%s) - run_start )) s, no reports"
[ $mode = cli ] && exit 0

# The C++ tests in two processes of about equal length: the whole-pipeline suites (Pipeline,
# FitCli) and the rest.
tests_start=$(date +%s)
skip=""
if [ ${#excluded[@]} -gt 0 ]; then
  echo "sanitize: left out (whole fits the CLI fits above cover; --all runs them): ${excluded[*]}"
  skip=$(IFS=:; echo ":${excluded[*]}")
fi
filters=("Pipeline.*:FitCli.*${skip:+-${skip#:}}" "*-Pipeline.*:FitCli.*$skip")
names=("Pipeline and FitCli" "the other suites")
pids=()
for i in 0 1; do
  "$build/head_recon_tests" --gtest_filter="${filters[$i]}" > "$work/tests_$i.log" 2>&1 &
  pids+=($!)
done
status=0
for i in 0 1; do
  if wait "${pids[$i]}"; then
    echo "sanitize: C++ tests, ${names[$i]}: $(grep -h 'test suites\? ran' "$work/tests_$i.log" | sed 's/^\[=*\] *//'), passed"
  else
    echo "sanitize: C++ tests, ${names[$i]}, FAILED (--gtest_filter='${filters[$i]}'):" >&2
    grep -h "^\[  FAILED\|ERROR: AddressSanitizer\|runtime error" "$work/tests_$i.log" >&2 || true
    tail -60 "$work/tests_$i.log" >&2
    status=1
  fi
done
echo "sanitize: C++ tests in $(( $(date +%s) - tests_start )) s"
exit $status
