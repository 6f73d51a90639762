"""The part of a scan left out of the fit (addon/head_recon/core/scan_parts.py; no bpy)."""
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "addon"))

from head_recon.core import scan_parts  # noqa: E402
from head_recon.core.errors import InputError  # noqa: E402


def strip(n=5):
    """A strip of n quads (2 n + 2 vertices along x) and one triangle over the first, padded with -1."""
    V = np.array([[x, y, 0.0] for x in range(n + 1) for y in (0, 1)])
    F = np.array([[2 * i, 2 * i + 2, 2 * i + 3, 2 * i + 1] for i in range(n)])
    F = np.vstack([F, [[0, 1, 2, -1]]])  # one triangle, padded
    return V, F


def test_faces_touching_the_part_go_and_the_vertices_nothing_uses():
    V, F = strip()
    left_out = np.zeros(len(V), dtype=bool)
    left_out[[10, 11]] = True  # the far end: the last quad goes, and its two far corners
    V2, F2, kept = scan_parts.without(V, F, left_out)
    assert len(F2) == len(F) - 1 and kept.sum() == len(V) - 2
    assert np.array_equal(V2, V[kept])
    # The faces left name the same points as before, through the new numbering.
    old = F[np.arange(len(F)) != 4]
    corners = (F2 >= 0)[..., None]
    assert np.array_equal(F2 >= 0, old >= 0)
    assert np.array_equal(np.where(corners, V2[np.where(F2 >= 0, F2, 0)], -9),
                          np.where(corners, V[np.where(old >= 0, old, 0)], -9))
    assert (F2[-1] == [0, 1, 2, -1]).all()
    # One vertex in the middle: the two quads around it go, and it with them, and its
    # partner across the strip, which only those quads used.
    left_out[:] = False
    left_out[4] = True
    V3, F3, kept = scan_parts.without(V, F, left_out)
    assert len(F3) == len(F) - 2 and not kept[4] and not kept[5] and kept.sum() == len(V) - 2


def test_a_cloud_keeps_its_other_points():
    V = np.random.default_rng(1).normal(size=(50, 3))
    left_out = np.arange(50) % 3 == 0
    V2, F2, kept = scan_parts.without(V, np.empty((0, 3), dtype=np.int32), left_out)
    assert np.array_equal(V2, V[~left_out]) and F2.shape == (0, 3)


def test_nothing_left_or_a_wrong_length_is_named():
    V, F = strip()
    with pytest.raises(InputError, match="nothing is left"):
        scan_parts.without(V, F, np.ones(len(V), dtype=bool), "scan 'head'")
    with pytest.raises(InputError, match="every point|Every point"):
        scan_parts.without(V, np.empty((0, 3)), np.ones(len(V), dtype=bool))
    with pytest.raises(InputError, match="3 entries for 12 vertices"):
        scan_parts.without(V, F, [True, False, False])
