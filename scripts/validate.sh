#!/usr/bin/env bash
# Validation of the fit against ground truth, peers and the thesis (docs/validation.md).
#
#   bash scripts/validate.sh [--bench ../shared/bench] [--out out/validation] [--fast]
#                            [--half tune|held|both] [--cases NAME ...] [--seed N]
#                            [--no-peers] [--nricp] [--no-render] [--landmark-noise MM]
#                            [--set PATH=VALUE ...]
#
# --fast runs the synthetic cases only and needs no benchmark folder; otherwise the ICT
# set (42 cases split by identity into a tune and a held half) runs when the folder has it.
# Runs validation/validate.py inside Blender (BLENDER overrides the executable). Needs the
# native module built into addon/head_recon/ (bash scripts/setup.sh) and, for the
# nricp_amberg peer (--nricp), trimesh in $HEAD_RECON_PYDEPS (default /opt/head_recon/pydeps).
set -euo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BLENDER="${BLENDER:-blender}"
if ! ls "$REPO"/addon/head_recon/_native*.so >/dev/null 2>&1; then
  echo "validate: the native module is not built; run: bash scripts/setup.sh" >&2
  exit 2
fi
exec "$BLENDER" -b --factory-startup --python-exit-code 1 -P "$REPO/validation/validate.py" -- "$@"
