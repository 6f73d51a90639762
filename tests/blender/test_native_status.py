"""What the panel shows: the native core's versions, or why it is missing and how to build it."""

import bpy
import pytest

from head_recon.core.errors import HeadReconError, NativeModuleMissing


def test_status_lists_core_and_library_versions(native):
    ok, lines = native.status()
    assert ok, "the native core must be built for this test run: " + " | ".join(lines)
    assert lines[0] == f"Native core {native.module().version()}"
    libraries = " ".join(lines[1:])
    for name in ("Eigen", "OpenMesh", "Embree", "Open3D"):
        assert name in libraries


def _assert_explains_missing_core(native, lines, module_name):
    text = "\n".join(lines)
    assert lines[0] == "Native core not built"
    assert f"No module named '{native._PACKAGE}.{module_name}'" in text
    assert native.package_dir() in text
    assert native.expected_filename() in text
    assert "bash scripts/setup.sh" in text


def test_missing_core_says_why_and_how_to_build(native):
    native.reset(module_name="_native_not_built")
    ok, lines = native.status()
    assert not ok
    _assert_explains_missing_core(native, lines, "_native_not_built")
    with pytest.raises(NativeModuleMissing) as raised:
        native.module()
    assert isinstance(raised.value, HeadReconError) and isinstance(raised.value, ImportError)
    assert "bash scripts/setup.sh" in str(raised.value)
    assert not native.has("version")


def test_environment_variable_disables_the_core(native, monkeypatch):
    monkeypatch.setenv(native.DISABLE_VARIABLE, "1")
    native.reset()
    ok, lines = native.status()
    assert not ok
    _assert_explains_missing_core(native, lines, native.DISABLED_MODULE_NAME)
    assert native.DISABLE_VARIABLE in lines[1]
    monkeypatch.delenv(native.DISABLE_VARIABLE)
    native.reset()
    assert native.available()


def test_check_again_finds_the_core_after_it_was_missing(addon, native):
    native.reset(module_name="_native_not_built")
    assert not native.available()
    assert bpy.ops.head_recon.check_native() == {'FINISHED'}
    assert native.available()


def test_calling_a_function_this_build_lacks_names_it(native):
    with pytest.raises(NativeModuleMissing, match="no 'no_such_stage'"):
        native.call("no_such_stage")


def test_native_errors_become_project_errors(native):
    import numpy as np
    from head_recon.core.errors import InputError
    with pytest.raises(InputError, match="outside") as raised:
        with native.translated_errors() as core:
            core.Mesh(np.zeros((3, 3)), np.array([[0, 1, 5]], dtype=np.int32)).validate()
    assert isinstance(raised.value.__cause__, native.module().InvalidInput)
    assert isinstance(raised.value, ValueError)
