#!/usr/bin/env bash
# The main job on the embedded sample: builds everything (via setup.sh), writes the sample
# scans, fits the generic head to the face scan (head-recon fit) and renders the result;
# also shows the single stages (info, register, subdivide, distance) on a second sample.
# Results go to out/sample/.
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
echo "== the fit: face scan -> complete head with the template's topology =="
"$cli" fit --scan "$out/face_scan.ply" --landmarks "$out/face_landmarks.json" \
  --out "$out/head.obj" --report "$out/fit_report.json"
echo "== renders =="
if blender -b --factory-startup --python-exit-code 1 -P "$here/scripts/render_fit.py" -- "$out/head.obj" \
    --scan "$out/face_scan.ply" --out-dir "$out" --prefix head > "$out/render.log" 2>&1; then
  echo "wrote $out/head_{front,side,back}.png and head_scan_{front,side}.png"
else
  echo "rendering failed (see $out/render.log); the fit itself succeeded" >&2
fi
echo "wrote $out/{head.obj, fit_report.json, scan_registered.ply, generic_subdivided.obj, registration.json, distances.json}"
