#!/usr/bin/env bash
# Figures of a fit to a big scan: writes a 5.15M-triangle scan of the generic head
# (scripts/big_scan.py; about 100 MB, in a temporary folder removed afterwards) and fits it
# with build/head-recon under /usr/bin/time -v; prints the fit's stages, what the scan was
# decimated to, the wall time and the peak resident memory. Not a test: nothing is asserted.
#   bash scripts/bench_big_scan.sh [--grid N] [BUILD_DIR]   # N = 20: 5.15M triangles (2 N^2 per quad)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
grid=20
if [ "${1:-}" = "--grid" ]; then grid="$2"; shift 2; fi
build="${1:-${HEAD_RECON_BUILD_DIR:-$here/build}}"
work="$(mktemp -d "${TMPDIR:-/tmp}/head_recon_big_scan.XXXXXX")"
trap 'rm -rf "$work"' EXIT
/usr/bin/python3 "$here/scripts/big_scan.py" "$work" --grid "$grid"
/usr/bin/time -v -o "$work/time.txt" "$build/head-recon" fit --scan "$work/big_scan.ply" \
  --landmarks "$work/big_scan_landmarks.json" --out "$work/result.obj"
grep -E "Elapsed \(wall clock\)|Maximum resident set size" "$work/time.txt" | sed 's/^\s*/bench_big_scan: /'
