"""Parts of a scan left out of the fit (hair, a cap, a collar, props the user marks): no bpy.

The user's scan object is never changed: the fit gets a copy of its arrays without the
marked part.
"""

import numpy as np

from .errors import InputError


def without(V, F, left_out, what="the scan"):
    """(V', F', kept) of a scan (V #V by 3; F #F by 3 or 4 with -1 padding, or empty for a
    point cloud) without the vertices where left_out (#V booleans) is true: every face with
    such a corner goes, and the vertices no face uses then, so a mesh keeps only surface. A
    point cloud keeps the points not left out. kept (#V booleans) says which of V remain, in
    order (V' = V[kept]). Raises InputError when left_out is not #V long, or when nothing
    (or, for a mesh, no face) would be left to fit."""
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F)
    left_out = np.asarray(left_out, dtype=bool).ravel()
    if left_out.shape[0] != V.shape[0]:
        raise InputError(f"The left-out part of {what} has {left_out.shape[0]} entries for {V.shape[0]} vertices.")
    if F.size == 0:
        kept = ~left_out
        if not kept.any():
            raise InputError(f"Every point of {what} is left out: nothing is left to fit.")
        return V[kept], np.empty((0, 3), dtype=np.int32), kept
    corners = F >= 0
    touches = (left_out[np.where(corners, F, 0)] & corners).any(axis=1)
    faces = F[~touches]
    if len(faces) == 0:
        raise InputError(f"Every face of {what} touches the left-out part: nothing is left to fit.")
    kept = np.zeros(V.shape[0], dtype=bool)
    kept[faces[faces >= 0]] = True
    new_index = np.cumsum(kept) - 1
    remapped = np.where(faces >= 0, new_index[np.where(faces >= 0, faces, 0)], -1).astype(np.int32)
    return V[kept], remapped, kept
