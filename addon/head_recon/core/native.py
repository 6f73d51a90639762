"""Loads the compiled native core (`_native`) from the add-on's folder, once.

The outcome is cached like glTF's `is_draco_available`: either the module, or
the reason it failed to load together with where it was looked for and how to
build it. Nothing here raises at import time, so the add-on registers and its
panel can explain the problem even when the core is missing or broken.

Set HEAD_RECON_NATIVE_DISABLE=1, or call reset(module_name=...), to load a
module name that does not exist and so exercise the missing-core path for real.
"""

import contextlib
import importlib
import importlib.machinery
import os

from .errors import InputError, NativeModuleMissing, SolverFailed

DEFAULT_MODULE_NAME = "_native"
DISABLE_VARIABLE = "HEAD_RECON_NATIVE_DISABLE"
DISABLED_MODULE_NAME = "_native_disabled"
BUILD_COMMAND = "bash scripts/setup.sh"

# The add-on package ("head_recon", or "bl_ext.<repo>.head_recon" as a 4.2+ extension).
_PACKAGE = __package__.rpartition(".")[0]
_PACKAGE_DIR = os.path.dirname(os.path.dirname(os.path.realpath(__file__)))  # links resolved

_module_name = DEFAULT_MODULE_NAME
_loaded = False
_module = None
_failure = None  # (headline, reason) once loading failed


def package_dir():
    """The folder the native module is loaded from (the add-on's own folder)."""
    return _PACKAGE_DIR


def expected_filename():
    """The file name the build must place in package_dir(), e.g. _native.cpython-311-x86_64-linux-gnu.so."""
    return DEFAULT_MODULE_NAME + importlib.machinery.EXTENSION_SUFFIXES[0]


def _requested_name():
    if os.environ.get(DISABLE_VARIABLE, "") not in ("", "0"):
        return DISABLED_MODULE_NAME
    return _module_name


def _repository_root():
    """The source checkout holding the add-on (addon/head_recon -> repo), or None when installed elsewhere."""
    root = os.path.dirname(os.path.dirname(_PACKAGE_DIR))
    return root if os.path.isfile(os.path.join(root, "scripts", "setup.sh")) else None


def _load():
    global _loaded, _module, _failure
    if _loaded:
        return
    _loaded = True
    name = _requested_name()
    try:
        _module = importlib.import_module(f"{_PACKAGE}.{name}")
    except ImportError as exc:
        built = os.path.isfile(os.path.join(_PACKAGE_DIR, expected_filename()))
        headline = "Native core failed to load" if built and name == DEFAULT_MODULE_NAME else "Native core not built"
        reason = str(exc) or type(exc).__name__
        if name == DISABLED_MODULE_NAME:
            reason += f" ({DISABLE_VARIABLE} is set)"
        _failure = (headline, reason)


def reset(module_name=DEFAULT_MODULE_NAME):
    """Forget the cached outcome; the next call loads `module_name` from the add-on folder.

    Used by the "Check Again" button after a build, and by tests to load a name
    that does not exist. A module that did load stays in the process (Python
    cannot unload extension modules), so a rebuilt core needs a Blender restart.
    """
    global _module_name, _loaded, _module, _failure
    _module_name = module_name
    _loaded = False
    _module = None
    _failure = None


def available():
    """True when the native core is importable."""
    _load()
    return _module is not None


def failure_lines():
    """Why the core is missing and how to fix it, as short lines; empty when it loaded."""
    _load()
    if _module is not None:
        return []
    headline, reason = _failure
    root = _repository_root()
    where = f"in {root}" if root else "in the head_recon source repository"
    return [
        headline,
        f"Reason: {reason}",
        f"Looked for {expected_filename()} in {_PACKAGE_DIR}",
        f"Build it: {BUILD_COMMAND} ({where})",
        "Then press Check Again, or restart Blender",
    ]


def module():
    """The native module; raises NativeModuleMissing (with the reason and the build command) if it is missing."""
    _load()
    if _module is None:
        raise NativeModuleMissing(". ".join(failure_lines()))
    return _module


def has(function_name):
    """True when the loaded native core provides `function_name` (stages land one by one)."""
    return available() and hasattr(_module, function_name)


def status():
    """(ok, lines) for the UI: the core's and its libraries' versions, or why it is missing and how to build it."""
    if not available():
        return False, failure_lines()
    lines = [f"Native core {_module.version()}"]
    lines += [part.strip() for part in _module.library_versions().split(",") if part.strip()]
    return True, lines


@contextlib.contextmanager
def translated_errors():
    """Within the block, the native InvalidInput becomes InputError and SolverError becomes SolverFailed."""
    native = module()
    try:
        yield native
    except native.InvalidInput as exc:
        raise InputError(str(exc)) from exc
    except native.SolverError as exc:
        raise SolverFailed(str(exc)) from exc


def call(function_name, *args, **kwargs):
    """Call a native function with translated_errors().

    Raises NativeModuleMissing when the core is missing, or when this build of it
    lacks `function_name`.
    """
    native = module()
    function = getattr(native, function_name, None)
    if function is None:
        raise NativeModuleMissing(
            f"This build of the native core ({native.version()}) has no '{function_name}'. "
            f"Rebuild it: {BUILD_COMMAND}")
    with translated_errors():
        return function(*args, **kwargs)
