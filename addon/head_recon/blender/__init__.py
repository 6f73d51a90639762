"""bpy <-> NumPy conversion and object helpers. Depends on core/, never on ui/."""

from . import mesh
from .mesh import arrays_to_mesh, mesh_to_arrays, new_object

__all__ = ["mesh", "arrays_to_mesh", "mesh_to_arrays", "new_object"]
