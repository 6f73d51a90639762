"""Fits as shape keys of an earlier result: topology check, rigid alignment, Basis."""

import numpy as np

from ..core import native
from ..core.errors import InputError

BASIS = "Basis"


def face_vertex_lists(mesh):
    """(loop_total #F, loop_vertex #corners) of a bpy mesh, in polygon order."""
    total = np.empty(len(mesh.polygons), dtype=np.int32)
    mesh.polygons.foreach_get("loop_total", total)
    start = np.empty(len(mesh.polygons), dtype=np.int32)
    mesh.polygons.foreach_get("loop_start", start)
    loop_vertex = np.empty(len(mesh.loops), dtype=np.int32)
    mesh.loops.foreach_get("vertex_index", loop_vertex)
    offsets = np.cumsum(total) - total
    order = np.arange(int(total.sum())) - np.repeat(offsets, total) + np.repeat(start, total)
    return total, loop_vertex[order]


def check_same_topology(obj, V, F):
    """Raises InputError unless `obj`'s mesh has len(V) vertices and exactly F's face vertex lists, in order.

    F is #F by 3 or #F by 4 with -1 padding triangles.
    """
    if obj is None or obj.type != 'MESH':
        raise InputError("The shape-key target must be a mesh object (an earlier Head Recon result).")
    mesh = obj.data
    F = np.asarray(F)
    corners = F >= 0
    if len(mesh.vertices) != len(V) or len(mesh.polygons) != len(F):
        raise InputError(f"'{obj.name}' has {len(mesh.vertices)} vertices and {len(mesh.polygons)} faces, the fit "
                         f"{len(V)} and {len(F)}: the topology differs (another base mesh or subdivision level?).")
    total, loop_vertex = face_vertex_lists(mesh)
    if not np.array_equal(total, corners.sum(axis=1)) or not np.array_equal(loop_vertex, F[corners]):
        raise InputError(f"'{obj.name}' has the fit's vertex and face counts but other faces: "
                         f"the topology differs, so the fit cannot be one of its shape keys.")


def basis_positions(obj):
    """#V by 3 positions of the Basis key, or of the mesh when it has no shape keys."""
    mesh = obj.data
    V = np.empty(len(mesh.vertices) * 3, dtype=np.float64)
    keys = mesh.shape_keys
    source = keys.reference_key.data if keys is not None else mesh.vertices
    source.foreach_get("co", V)
    return V.reshape(-1, 3)


def rigidly_aligned(V, reference):
    """V (#V by 3) moved by the rotation and translation that best fit it onto reference (no scaling)."""
    result = native.call("register_similarity", np.asarray(V, dtype=np.float64),
                         np.asarray(reference, dtype=np.float64),
                         native.module().RegisterOptions(allow_scale=False))
    t = result.transform
    return V @ np.asarray(t.rotation).T + np.asarray(t.translation).reshape(1, 3)


def unique_key_name(obj, name):
    keys = obj.data.shape_keys
    if keys is None or name not in keys.key_blocks:
        return name
    index = 1
    while f"{name}.{index:03d}" in keys.key_blocks:
        index += 1
    return f"{name}.{index:03d}"


def add_shape_key(obj, name, V):
    """Adds V (#V by 3, obj's local frame) as a shape key named `name` (made unique), creating the Basis if missing.

    The key's value is 0, so the object looks as before until the key is dialled in.
    Returns the new key. Raises InputError if V does not have one row per vertex.
    """
    V = np.asarray(V, dtype=np.float64)
    if V.shape != (len(obj.data.vertices), 3) or not np.isfinite(V).all():
        raise InputError(f"A shape key of '{obj.name}' needs {len(obj.data.vertices)} finite positions, got {V.shape}.")
    if obj.data.shape_keys is None:
        obj.shape_key_add(name=BASIS, from_mix=False)
    key = obj.shape_key_add(name=unique_key_name(obj, name), from_mix=False)
    key.data.foreach_set("co", V.astype(np.float32).ravel())
    key.value = 0.0
    obj.data.update()
    return key
