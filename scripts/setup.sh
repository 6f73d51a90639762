#!/usr/bin/env bash
# Installs every Debian 12 package head_recon needs (as root, idempotent), then configures
# and builds the native core, the Python module, the CLI and the tests with CMake.
#   bash scripts/setup.sh            install what is missing, configure, build
#   HEAD_RECON_SKIP_APT=1 ...        build only (no Debian or PyPI package check)
# PyPI packages go into folders of their own under /opt/head_recon (HEAD_RECON_OPT), never
# into Debian's Python: trimesh for the validation's nricp_amberg peer (pydeps/), and PyPI's
# bpy 4.5 LTS in a venv (bpy45/), which runs the add-on's tests in current Blender, and
# mediapipe 0.10.14 in a venv (mediapipe/) for landmark detection (scripts/head-recon-detect):
# that release ships its face landmark model inside the wheel (newer ones fetch it at run
# time). Its wheel declares jax, sounddevice and the GUI OpenCV, which the face solutions do
# not use; it is installed without them, with the headless OpenCV.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_dir="${HEAD_RECON_BUILD_DIR:-$here/build}"

packages=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev libopenmesh-dev libembree-dev libopen3d-dev libtbb-dev libcgal-dev
  pybind11-dev python3-dev python3-numpy python3-pytest clang
  python3-pip python3-venv python3-scipy python3-rtree
  nlohmann-json3-dev libgtest-dev libbenchmark-dev libtinyobjloader-dev ccache
  blender xvfb xauth imagemagick
)

if [ "${HEAD_RECON_SKIP_APT:-0}" != "1" ]; then
  missing=()
  for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    echo "setup: installing Debian packages: ${missing[*]}"
    sudo_cmd=()
    if [ "$(id -u)" != "0" ]; then
      command -v sudo >/dev/null || { echo "setup: run as root (or install sudo) to install: ${missing[*]}" >&2; exit 1; }
      sudo_cmd=(sudo)
    fi
    export DEBIAN_FRONTEND=noninteractive
    "${sudo_cmd[@]}" apt-get update -q
    "${sudo_cmd[@]}" apt-get install -y -q "${missing[@]}"
  else
    echo "setup: all ${#packages[@]} Debian packages are installed"
  fi
fi

opt="${HEAD_RECON_OPT:-/opt/head_recon}"
trimesh_version=4.5.3
bpy_version=4.5.15
mediapipe_version=0.10.14
if [ "${HEAD_RECON_SKIP_APT:-0}" != "1" ]; then
  if ! PYTHONPATH="$opt/pydeps" /usr/bin/python3 -c "import trimesh, sys; sys.exit(trimesh.__version__ != '$trimesh_version')" 2>/dev/null; then
    echo "setup: installing trimesh $trimesh_version from PyPI into $opt/pydeps"
    /usr/bin/python3 -m pip install -q --root-user-action=ignore --target "$opt/pydeps" --no-deps --upgrade "trimesh==$trimesh_version"
  fi
  if ! "$opt/bpy45/bin/python" -c "import bpy, sys; sys.exit(bpy.app.version[:2] != (4, 5))" 2>/dev/null; then
    echo "setup: installing bpy $bpy_version (Blender 4.5 LTS as a module) from PyPI into $opt/bpy45"
    /usr/bin/python3 -m venv "$opt/bpy45"
    "$opt/bpy45/bin/pip" install -q --root-user-action=ignore "bpy==$bpy_version" "numpy==1.26.4" "pytest==9.2.0"
  fi
  if ! "$opt/mediapipe/bin/python" -c "import mediapipe, sys; sys.exit(mediapipe.__version__ != '$mediapipe_version')" 2>/dev/null; then
    echo "setup: installing mediapipe $mediapipe_version (face landmarks) from PyPI into $opt/mediapipe"
    /usr/bin/python3 -m venv "$opt/mediapipe"
    "$opt/mediapipe/bin/pip" install -q --root-user-action=ignore --no-deps "mediapipe==$mediapipe_version"
    "$opt/mediapipe/bin/pip" install -q --root-user-action=ignore "numpy==1.26.4" "protobuf==4.25.3" \
      "absl-py==2.5.1" "attrs==26.1.0" "flatbuffers==26.12.11" "opencv-contrib-python-headless==4.11.0.86" \
      "matplotlib==3.11.2" "pytest==9.2.0"
  fi
fi

echo "setup: configuring and building in $build_dir (Release)"
cmake -S "$here" -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build_dir" -j "$(nproc)"
# The generic head: OBJ + template JSON from the generator (deterministic; it uses the
# native module for the lip contours), then the .blend from that text.
echo "setup: building the generic head (blend_templates/)"
/usr/bin/python3 "$here/blend_templates/build_generic_head.py"
cmake --build "$build_dir" --target addon_data >/dev/null  # the add-on's copy (addon/head_recon/data/)
log="$build_dir/make_blend.log"
if ! blender -b --factory-startup --python-exit-code 1 -P "$here/blend_templates/make_blend.py" > "$log" 2>&1; then
  cat "$log" >&2
  echo "setup: building blend_templates/generic_head.blend failed (log above)" >&2
  exit 1
fi
echo "setup: done — CLI at $build_dir/head-recon (landmark detector: scripts/head-recon-detect), Python module and generic head copied into addon/head_recon/,"
echo "       generic head in blend_templates/ (generic_head.obj, generic_head.json, generic_head.blend)"
