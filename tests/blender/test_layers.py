"""core/ never needs bpy; layers depend one way: ui -> blender -> core."""

import ast
import os
import re
import subprocess
import sys

from conftest import ADDON_DIR

PACKAGE_DIR = os.path.join(ADDON_DIR, "head_recon")
BLENDER_ONLY = {"bpy", "bmesh", "mathutils", "bpy_extras", "gpu", "blf", "addon_utils"}
SYSTEM_PYTHON = "/usr/bin/python3"


def python_files(layer):
    folder = os.path.join(PACKAGE_DIR, layer)
    return sorted(os.path.join(folder, name) for name in os.listdir(folder) if name.endswith(".py"))


def imported_names(path):
    """Top-level names of absolute imports and first components of relative ones ("..ui" -> "ui")."""
    with open(path) as f:
        tree = ast.parse(f.read(), path)
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0:
                names.add(node.module.split(".")[0])
            elif node.level >= 2 and node.module:
                names.add("." + node.module.split(".")[0])
            elif node.level >= 2:
                names |= {"." + alias.name for alias in node.names}
    return names


def test_core_sources_import_nothing_from_blender():
    files = python_files("core")
    assert len(files) >= 3
    for path in files:
        names = imported_names(path)
        assert not names & BLENDER_ONLY, f"{path} imports {names & BLENDER_ONLY}"
        assert not names & {".blender", ".ui"}, f"{path} depends on a higher layer"
        with open(path) as f:
            source = f.read()
        # Also catches dynamic imports the AST walk cannot see.
        assert not re.search(r"^\s*(import|from)\s+bpy\b|import_module\(\s*[\"']bpy|__import__\(\s*[\"']bpy",
                             source, re.MULTILINE), f"{path} imports bpy"


def test_blender_layer_does_not_depend_on_ui():
    for path in python_files("blender"):
        assert ".ui" not in imported_names(path), path


def run_plain_python(code, **env):
    environment = {k: v for k, v in os.environ.items() if not k.startswith("HEAD_RECON_")}
    environment.update(env)
    return subprocess.run([SYSTEM_PYTHON, "-c", code], cwd=ADDON_DIR, env=environment,
                          capture_output=True, text=True, timeout=60)


def test_core_imports_and_runs_in_plain_python():
    code = (
        "import sys, numpy as np\n"
        "import head_recon.core as core\n"
        "assert 'bpy' not in sys.modules\n"
        "ok, lines = core.native.status()\n"
        "assert ok, lines\n"
        "V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)\n"
        "F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], np.int32)\n"
        "info = core.describe_mesh(V, F[:3])\n"
        "print(info.n_vertices, info.n_faces, info.boundary_loops)\n"
    )
    result = run_plain_python(code)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["4", "3", "1"]


def test_plain_python_sees_the_disable_variable():
    code = (
        "import head_recon.core as core\n"
        "ok, lines = core.native.status()\n"
        "print(ok); print(lines[0])\n"
    )
    result = run_plain_python(code, HEAD_RECON_NATIVE_DISABLE="1")
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines() == ["False", "Native core not built"]


def test_blender_python_is_the_system_python():
    # The native module is built for /usr/bin/python3; Blender must run the same version.
    result = subprocess.run([SYSTEM_PYTHON, "-c", "import sys; print(sys.version_info[:2])"],
                            capture_output=True, text=True, timeout=60)
    assert result.stdout.strip() == str(tuple(sys.version_info[:2]))
