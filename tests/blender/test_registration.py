"""The add-on registers and unregisters cleanly, with or without the native core."""

import os
import subprocess
import tomllib

import addon_utils
import bpy

import head_recon
from conftest import ADDON_DIR, needs_blender_binary

# Classes the add-on must always have; every class in head_recon.ui.classes is checked.
REQUIRED_CLASSES = ("HEADRECON_PT_main", "HEADRECON_OT_mesh_info", "HEADRECON_OT_check_native")


def operator_exists(name):
    try:
        getattr(bpy.ops.head_recon, name).get_rna_type()
        return True
    except KeyError:
        return False


def registered():
    """Which add-on classes Blender knows, by class name: panels by bpy.types, operators
    by bpy.ops under their bl_idname."""
    state = {}
    for cls in head_recon.ui.classes:
        known = cls.is_registered
        if issubclass(cls, bpy.types.Panel):
            known &= hasattr(bpy.types, cls.__name__)
        elif issubclass(cls, bpy.types.Operator):
            category, name = cls.bl_idname.split(".")
            known &= category == "head_recon" and operator_exists(name)
        state[cls.__name__] = known
    return state


def all_classes(value):
    return {cls.__name__: value for cls in head_recon.ui.classes}


def test_register_and_unregister_twice(native):
    names = [cls.__name__ for cls in head_recon.ui.classes]
    assert set(REQUIRED_CLASSES) <= set(names)
    assert len(names) == len(set(names))
    assert registered() == all_classes(False)
    for _ in range(2):
        head_recon.register()
        try:
            assert registered() == all_classes(True)
        finally:
            head_recon.unregister()
        assert registered() == all_classes(False)


def test_panel_lives_in_the_3d_view_sidebar(addon):
    panel = bpy.types.HEADRECON_PT_main
    assert (panel.bl_space_type, panel.bl_region_type, panel.bl_category) == ('VIEW_3D', 'UI', "Head Recon")
    assert panel.is_registered


def test_blender_enables_and_disables_it_as_an_add_on(native):
    module = addon_utils.enable("head_recon", default_set=False, handle_error=None)
    try:
        assert module is head_recon
        assert registered()["HEADRECON_PT_main"]
    finally:
        addon_utils.disable("head_recon", default_set=False)
    assert not registered()["HEADRECON_PT_main"]


def test_registers_without_the_native_core(native):
    native.reset(module_name="_native_not_built")
    head_recon.register()
    try:
        assert registered() == all_classes(True)
        assert not native.available()
    finally:
        head_recon.unregister()


def test_manifest_agrees_with_bl_info():
    with open(os.path.join(ADDON_DIR, "head_recon", "blender_manifest.toml"), "rb") as f:
        manifest = tomllib.load(f)
    info = head_recon.bl_info
    assert manifest["schema_version"] == "1.0.0"
    assert manifest["id"] == "head_recon"
    assert manifest["type"] == "add-on"
    assert manifest["name"] == info["name"] == "Head Recon"
    assert manifest["version"] == ".".join(map(str, info["version"]))
    assert tuple(int(x) for x in manifest["blender_version_min"].split(".")) >= (4, 2, 0)
    assert manifest["license"] == ["SPDX:GPL-3.0-or-later"]
    assert manifest["permissions"]["files"]
    assert info["blender"] == (3, 4, 0) and info["category"] == "Mesh"
    assert info["location"] == "View3D > Sidebar > Head Recon"


def test_version_matches_the_native_core(native):
    assert native.module().version() == ".".join(map(str, head_recon.bl_info["version"]))


@needs_blender_binary
def test_reload_scripts_picks_up_every_layer():
    # In a separate Blender: reloading replaces the project's classes, which would confuse later tests here.
    code = (
        "import importlib, sys, bpy\n"
        f"sys.path.insert(0, {ADDON_DIR!r})\n"
        "import head_recon\n"
        "head_recon.register(); head_recon.unregister()\n"
        "old_panel, old_error = head_recon.ui.HEADRECON_PT_main, head_recon.core.errors.InputError\n"
        "importlib.reload(head_recon)\n"
        "head_recon.register()\n"
        "assert head_recon.ui.HEADRECON_PT_main is not old_panel\n"
        "assert head_recon.core.errors.InputError is not old_error\n"
        "assert head_recon.blender.mesh.InputError is head_recon.core.errors.InputError\n"
        "assert bpy.types.HEADRECON_PT_main.is_registered\n"
        "head_recon.unregister()\n"
        "print('reloaded')\n"
    )
    result = subprocess.run([bpy.app.binary_path, "-b", "--factory-startup", "--python-exit-code", "1",
                             "--python-expr", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "reloaded" in result.stdout
