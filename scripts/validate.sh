#!/usr/bin/env bash
# Validation of the fit against ground truth, peers and the thesis (docs/validation.md).
#
#   bash scripts/validate.sh [--bench ../shared/bench] [--out out/validation] [--fast]
#                            [--cases NAME ...] [--no-peers] [--no-nricp] [--no-render]
#
# Runs validation/validate.py inside Blender (BLENDER overrides the executable). Needs the
# native module built into addon/head_recon/ (bash scripts/setup.sh) and, for the
# nricp_amberg peer, trimesh in $HEAD_RECON_PYDEPS (default /opt/head_recon/pydeps).
set -euo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BLENDER="${BLENDER:-blender}"
if ! ls "$REPO"/addon/head_recon/_native*.so >/dev/null 2>&1; then
  echo "validate: the native module is not built; run: bash scripts/setup.sh" >&2
  exit 2
fi
exec "$BLENDER" -b --factory-startup --python-exit-code 1 -P "$REPO/validation/validate.py" -- "$@"
