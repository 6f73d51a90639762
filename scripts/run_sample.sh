#!/usr/bin/env bash
# The main job on the embedded sample: builds everything (via setup.sh), writes the sample
# scan and reference head, then registers the scan onto the head from its 9 landmarks,
# subdivides the head and measures the distances. Results go to out/sample/.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${HEAD_RECON_BUILD_DIR:-$here/build}"
out="${1:-$here/out/sample}"
cli="$build_dir/head-recon"

bash "$here/scripts/setup.sh"
mkdir -p "$out"
/usr/bin/python3 "$here/samples/make_sample.py" "$out"

echo "== the scan =="
"$cli" info "$out/scan.ply"
echo "== registration (Procrustes on 9 landmarks) =="
"$cli" register --source "$out/scan.ply" --target "$out/generic.obj" --pairs "$out/pairs.json" \
  --out "$out/scan_registered.ply" --report "$out/registration.json"
echo "== Loop subdivision of the reference head =="
"$cli" subdivide "$out/generic.obj" "$out/generic_subdivided.obj" --levels 1
echo "== distances: registered scan <-> subdivided head (metres) =="
"$cli" distance "$out/scan_registered.ply" "$out/generic_subdivided.obj" --report "$out/distances.json"
echo "wrote $out/{scan_registered.ply, generic_subdivided.obj, registration.json, distances.json}"
