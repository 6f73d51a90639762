"""Fixtures for tests that run inside Blender (see run_tests.py)."""

import os
import sys

import bpy
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ADDON_DIR = os.path.join(REPO, "addon")
if ADDON_DIR not in sys.path:
    sys.path.insert(0, ADDON_DIR)

import head_recon  # noqa: E402


def blender_binary():
    """The blender program running these tests, or "" when bpy is PyPI's module (which has none)."""
    binary = bpy.app.binary_path
    return binary if binary and os.path.basename(binary).startswith("blender") else ""


# For tests that start the blender program (a window under Xvfb, a second Blender).
needs_blender_binary = pytest.mark.skipif(not blender_binary(), reason="needs the blender program, not the bpy module")


@pytest.fixture
def native():
    """head_recon.core.native, loaded afresh and restored to the real module afterwards."""
    head_recon.core.native.reset()
    yield head_recon.core.native
    head_recon.core.native.reset()


@pytest.fixture
def addon(native):
    """The registered add-on; unregistered afterwards."""
    head_recon.register()
    yield head_recon
    head_recon.unregister()


@pytest.fixture
def clean_scene():
    """Removes the objects and meshes a test creates and restores the active object."""
    objects = set(bpy.data.objects)
    meshes = set(bpy.data.meshes)
    active = bpy.context.view_layer.objects.active
    yield bpy.context.scene
    for obj in set(bpy.data.objects) - objects:
        bpy.data.objects.remove(obj)
    for mesh in set(bpy.data.meshes) - meshes:
        bpy.data.meshes.remove(mesh)
    bpy.context.view_layer.objects.active = active


@pytest.fixture(scope="session")
def fit_sample(tmp_path_factory):
    """(scan .ply, landmarks .json) of the embedded sample (fit_scans.make_sample), made once per run."""
    from fit_scans import make_sample
    return make_sample(tmp_path_factory.mktemp("fit_sample"))
