"""The Fit's defaults are the native core's (FitOptions(), the C++ header's), in the panel too."""

import os
import subprocess
import sys

import bpy
import numpy as np

from conftest import ADDON_DIR, blender_binary
from head_recon.core import fit_job

# Which PropertyGroup holds the property mirroring each FitSettings field.
PROPERTY_GROUPS = {
    "subdivision_levels": "HeadReconSettings",
    "mode": "HeadReconSettings",
    "back_of_head_proportion": "HeadReconSettings",
    "max_fit_distance": "HeadReconFitSettings",
    "pin_key_points": "HeadReconFitSettings",
    "keep_generic": "HeadReconFitSettings",
}


def property_default(group, name):
    from head_recon.blender import fit_properties, properties
    cls = getattr(properties, group, None) or getattr(fit_properties, group)
    prop = cls.bl_rna.properties[name]
    return sorted(prop.default_flag) if getattr(prop, "is_enum_flag", False) else prop.default


def test_every_fit_setting_has_a_property():
    assert set(PROPERTY_GROUPS) == set(fit_job.FIT_OPTION_PATHS)


def test_panel_defaults_are_the_native_defaults(addon, native):
    core = native.module()
    options = core.FitOptions()
    for field, path in fit_job.FIT_OPTION_PATHS.items():
        owner, name = fit_job._option_owner(options, path)
        native_value = getattr(owner, name)
        shown = property_default(PROPERTY_GROUPS[field], field)
        if field == "mode":
            assert shown == native_value.name
        elif field == "keep_generic":
            assert shown == list(native_value) == [], field
        elif isinstance(native_value, float):
            assert np.float32(shown) == np.float32(native_value), field  # Blender stores floats as float32
        else:
            assert shown == native_value, field


def test_an_unchanged_panel_fits_with_the_native_defaults(addon, clean_scene):
    from head_recon.blender import fit_properties
    scene = clean_scene
    for field, group in PROPERTY_GROUPS.items():
        owner = scene.head_recon if group == "HeadReconSettings" else scene.head_recon_fit
        owner.property_unset(field)
    settings = fit_properties.fit_settings(scene)
    options, native_options = settings.options(), fit_job.FitSettings().options()
    # Blender holds the distance as float32; the rest is the native default as it is.
    assert options.fine_fit.max_distance == np.float32(native_options.fine_fit.max_distance)
    native_options.fine_fit.max_distance = options.fine_fit.max_distance
    assert repr(options) == repr(native_options)


REGISTER_WITHOUT_CORE = f"""
import sys
import bpy
sys.path.insert(0, {ADDON_DIR!r})
import head_recon
assert not head_recon.core.native.available()
head_recon.register()
fit = head_recon.blender.fit_properties.HeadReconFitSettings.bl_rna.properties
scene = head_recon.blender.properties.HeadReconSettings.bl_rna.properties
print("defaults", fit["max_fit_distance"].default, fit["pin_key_points"].default,
      scene["subdivision_levels"].default, scene["mode"].default)
head_recon.unregister()
"""


def test_registers_without_the_core_with_blenders_own_defaults():
    binary = blender_binary()
    command = ([binary, "-b", "--factory-startup", "--python-exit-code", "1", "--python-expr", REGISTER_WITHOUT_CORE]
               if binary else [sys.executable, "-c", REGISTER_WITHOUT_CORE])
    env = dict(os.environ, HEAD_RECON_NATIVE_DISABLE="1")
    result = subprocess.run(command, capture_output=True, text=True, timeout=120, env=env)
    assert result.returncode == 0, result.stdout + result.stderr
    line = next(line for line in result.stdout.splitlines() if line.startswith("defaults"))
    assert line.split() == ["defaults", "0.0", "False", "0", "normal"]


def test_check_again_asks_for_a_restart_when_the_panel_lacks_the_defaults(addon, native, monkeypatch, capfd):
    from head_recon.blender import properties
    capfd.readouterr()
    assert bpy.ops.head_recon.check_native() == {'FINISHED'}
    assert "Restart Blender" not in "".join(capfd.readouterr())
    monkeypatch.setattr(properties, "_FIT_DEFAULTS", None)  # as when registered without the core
    assert bpy.ops.head_recon.check_native() == {'FINISHED'}
    assert "Restart Blender to give the Fit's settings the native core's defaults" in "".join(capfd.readouterr())
