"""What a mesh is made of: counts, bounds and open boundaries, checked by the native core."""

from dataclasses import dataclass

import numpy as np

from . import native
from .errors import InputError


@dataclass(frozen=True)
class MeshInfo:
    vertex_count: int
    face_count: int
    triangle_count: int
    bounds_min: tuple  # (x, y, z)
    bounds_max: tuple
    boundary_loops: int  # connected chains of edges used by one face only; 0 for a closed surface

    @property
    def size(self):
        return tuple(hi - lo for lo, hi in zip(self.bounds_min, self.bounds_max))

    def summary(self, name="Mesh"):
        """One line for an artist, e.g. "Cube: 8 vertices, 6 faces, closed, size 2 x 2 x 2"."""
        if self.boundary_loops == 0:
            openings = "closed"
        elif self.boundary_loops == 1:
            openings = "1 boundary loop"
        else:
            openings = f"{self.boundary_loops} boundary loops"
        size = " x ".join(f"{extent:.4g}" for extent in self.size)
        return (f"{name}: {self.vertex_count} vertices, {self.face_count} faces "
                f"({self.triangle_count} triangles), {openings}, size {size}")


def describe_mesh(V, F):
    """MeshInfo of V (#V by 3 float64) and F (#F by 3, or #F by 4 with -1 padding, int32).

    The native core validates the mesh first. Raises InputError for an empty mesh,
    NaN/Inf coordinates or out-of-range indices, NativeModuleMissing without the core.
    """
    V = np.ascontiguousarray(V, dtype=np.float64)
    F = np.ascontiguousarray(F, dtype=np.int32)
    with native.translated_errors() as core:
        mesh = core.Mesh(V, F)
        mesh.validate("mesh")
        if len(F) == 0:
            raise InputError("The mesh has vertices but no faces; Head Recon needs a surface.")
        info = core.mesh_info(mesh)
    return MeshInfo(
        vertex_count=info["n_vertices"],
        face_count=info["n_faces"],
        triangle_count=info["n_triangles"] + 2 * info["n_quads"],
        bounds_min=tuple(float(x) for x in info["bbox_min"]),
        bounds_max=tuple(float(x) for x in info["bbox_max"]),
        boundary_loops=info["boundary_loops"],
    )
