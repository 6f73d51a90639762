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


def _boundary_loop_count(T):
    """Connected components of the edges that exactly one triangle of T (#T by 3) uses."""
    edges = np.sort(T[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    unique, counts = np.unique(edges, axis=0, return_counts=True)
    boundary = unique[counts == 1]
    if len(boundary) == 0:
        return 0
    _, local = np.unique(boundary, return_inverse=True)
    local = local.reshape(-1, 2)
    # Min-label propagation with pointer jumping: every component converges to its smallest vertex.
    label = np.arange(local.max() + 1)
    while True:
        lowest = np.minimum(label[local[:, 0]], label[local[:, 1]])
        updated = label.copy()
        np.minimum.at(updated, local[:, 0], lowest)
        np.minimum.at(updated, local[:, 1], lowest)
        updated = updated[updated]
        if np.array_equal(updated, label):
            return len(np.unique(label))
        label = updated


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
        T = np.asarray(core.triangulate(F), dtype=np.int64)
    return MeshInfo(
        vertex_count=len(V),
        face_count=len(F),
        triangle_count=len(T),
        bounds_min=tuple(float(x) for x in V.min(axis=0)),
        bounds_max=tuple(float(x) for x in V.max(axis=0)),
        boundary_loops=_boundary_loop_count(T),
    )
