"""head_recon's pipeline layer: plain Python and NumPy over the native core, no bpy.

Usable from Blender, from `blender -b -P script.py`, and from plain Python.
"""

from . import errors, mesh_info, native
from .errors import HeadReconError, InputError, NativeModuleMissing, SolverFailed
from .mesh_info import describe_mesh

__all__ = [
    "errors", "mesh_info", "native",
    "HeadReconError", "InputError", "NativeModuleMissing", "SolverFailed",
    "describe_mesh",
]
