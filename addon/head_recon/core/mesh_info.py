"""What a mesh is made of: counts, bounds and open boundaries, measured by the native core.

describe_mesh returns the native MeshInfo, whose fields are the keys of
`head-recon info --json`; summary() turns it into one line for an artist.
"""

import numpy as np

from . import native
from .errors import InputError


def describe_mesh(V, F):
    """The native MeshInfo of V (#V by 3 float64) and F (#F by 3, or #F by 4 with -1 padding, int32).

    The native core validates the mesh first. Raises InputError for an empty mesh, a
    mesh without faces, NaN/Inf coordinates or out-of-range indices, NativeModuleMissing
    without the core.
    """
    V = np.ascontiguousarray(V, dtype=np.float64)
    F = np.ascontiguousarray(F, dtype=np.int32)
    with native.translated_errors() as core:
        mesh = core.Mesh(V, F)
        mesh.validate("mesh")
        if len(F) == 0:
            raise InputError("The mesh has vertices but no faces; Head Recon needs a surface.")
        return core.mesh_info(mesh)


def summary(info, name="Mesh"):
    """One line for an artist, e.g. "Cube: 8 vertices, 6 faces (12 triangles), closed, size 2 x 2 x 2"."""
    if info.boundary_loops == 0:
        openings = "closed"
    elif info.boundary_loops == 1:
        openings = "1 boundary loop"
    else:
        openings = f"{info.boundary_loops} boundary loops"
    size = " x ".join(f"{extent:.4g}" for extent in np.asarray(info.bbox_max) - np.asarray(info.bbox_min))
    triangles = info.n_triangles + 2 * info.n_quads
    return (f"{name}: {info.n_vertices} vertices, {info.n_faces} faces "
            f"({triangles} triangles), {openings}, size {size}")
