"""bpy meshes <-> NumPy arrays, through foreach_get/foreach_set (no per-vertex Python loops)."""

import bpy
import numpy as np

from ..core.errors import InputError


def _mesh_arrays(mesh):
    V = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", V)
    loop_vertex = np.empty(len(mesh.loops), dtype=np.int32)
    mesh.loops.foreach_get("vertex_index", loop_vertex)
    start = np.empty(len(mesh.polygons), dtype=np.int32)
    total = np.empty(len(mesh.polygons), dtype=np.int32)
    mesh.polygons.foreach_get("loop_start", start)
    mesh.polygons.foreach_get("loop_total", total)
    return V.reshape(-1, 3).astype(np.float64), loop_vertex, start, total


def _face_matrix(mesh, loop_vertex, start, total):
    """F in polygon order: triangles and quads as they are, n-gons as Blender's own triangulation."""
    if len(total) == 0:
        return np.empty((0, 3), dtype=np.int32)
    is_ngon = total > 4
    width = 3 if total.max() == 3 else 4
    rows = np.where(is_ngon, total - 2, 1)
    first_row = np.concatenate(([0], np.cumsum(rows)[:-1]))
    F = np.full((int(rows.sum()), width), -1, dtype=np.int32)

    small = np.flatnonzero(~is_ngon)
    for corner in range(width):
        has_corner = total[small] > corner
        polys = small[has_corner]
        F[first_row[polys], corner] = loop_vertex[start[polys] + corner]

    if is_ngon.any():
        mesh.calc_loop_triangles()
        tri_vertices = np.empty(len(mesh.loop_triangles) * 3, dtype=np.int32)
        tri_polygon = np.empty(len(mesh.loop_triangles), dtype=np.int32)
        mesh.loop_triangles.foreach_get("vertices", tri_vertices)
        mesh.loop_triangles.foreach_get("polygon_index", tri_polygon)
        tri_vertices = tri_vertices.reshape(-1, 3)
        # Loop triangles come grouped by polygon; order them by polygon to place them in F.
        keep = np.flatnonzero(is_ngon[tri_polygon])
        keep = keep[np.argsort(tri_polygon[keep], kind="stable")]
        polygon = tri_polygon[keep]
        group_start = np.searchsorted(polygon, polygon, side="left")
        target = first_row[polygon] + (np.arange(len(keep)) - group_start)
        F[target, :3] = tri_vertices[keep]
    return F


def mesh_to_arrays(obj, world_space=False):
    """(V, F) of a mesh object's own mesh data (modifiers not applied).

    V is #V by 3 float64, in the object's local space or, with world_space, in world
    space. F is #F by 3 int32 for an all-triangle mesh, else #F by 4 with -1 in the
    last column of triangles; n-gons (more than 4 corners) become triangles.
    Raises InputError if `obj` is not a mesh object.
    """
    if obj is None or obj.type != 'MESH':
        kind = "nothing" if obj is None else f"'{obj.name}' ({obj.type.lower()})"
        raise InputError(f"Expected a mesh object, got {kind}.")
    if obj.mode == 'EDIT':
        obj.update_from_editmode()
    mesh = obj.data
    V, loop_vertex, start, total = _mesh_arrays(mesh)
    F = _face_matrix(mesh, loop_vertex, start, total)
    if world_space:
        M = np.array(obj.matrix_world, dtype=np.float64)
        V = V @ M[:3, :3].T + M[:3, 3]
    return V, F


def _check_arrays(V, F):
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F)
    if V.ndim != 2 or V.shape[1] != 3:
        raise InputError(f"V must be #V by 3, got shape {V.shape}.")
    if not np.isfinite(V).all():
        raise InputError("V holds NaN or infinite coordinates.")
    if F.size == 0:
        F = np.empty((0, 3), dtype=np.int32)
    if F.ndim != 2 or F.shape[1] not in (3, 4):
        raise InputError(f"F must be #F by 3 or #F by 4, got shape {F.shape}.")
    F = F.astype(np.int32)
    if (F[:, :3] < 0).any() or (F >= len(V)).any() or (F < -1).any():
        raise InputError(f"F has indices outside [0, {len(V)}) (only the 4th column may be -1).")
    return V, F


def arrays_to_mesh(name, V, F, uv=None):
    """A new bpy mesh datablock named `name` from V (#V by 3) and F (#F by 3, or #F by 4 with -1 padding; no rows:
    vertices only).

    `uv`, if given, is (UV, FUV): UV #T by 2 texture coordinates and FUV per-corner
    indices into UV shaped like F. Raises InputError on bad shapes, NaN/Inf or
    out-of-range indices; nothing is created then.
    """
    V, F = _check_arrays(V, F)
    corner_mask = F >= 0
    total = corner_mask.sum(axis=1).astype(np.int32)
    start = (np.cumsum(total) - total).astype(np.int32)
    loop_vertex = F[corner_mask]
    if uv is not None:
        UV, FUV = (np.asarray(a) for a in uv)
        if FUV.shape != F.shape or UV.ndim != 2 or UV.shape[1] != 2:
            raise InputError("uv must be (UV #T by 2, FUV shaped like F).")
        corner_uv = FUV[corner_mask]
        if (corner_uv < 0).any() or (corner_uv >= len(UV)).any():
            raise InputError("FUV has indices outside UV.")

    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(V))
    mesh.vertices.foreach_set("co", V.astype(np.float32).ravel())
    mesh.loops.add(len(loop_vertex))
    mesh.loops.foreach_set("vertex_index", loop_vertex)
    mesh.polygons.add(len(F))
    mesh.polygons.foreach_set("loop_start", start)
    if not bpy.types.MeshPolygon.bl_rna.properties["loop_total"].is_readonly:
        mesh.polygons.foreach_set("loop_total", total)  # Blender < 4.0 stores it; later versions derive it
    if uv is not None:
        layer = mesh.uv_layers.new(name="UVMap")
        layer.data.foreach_set("uv", UV[corner_uv].astype(np.float32).ravel())
    mesh.update(calc_edges=len(F) > 0)  # a vertices-only mesh gets no (empty) edge layers
    return mesh


def smooth_mesh(name, V, F, UV, FUV):
    """arrays_to_mesh(name, V, F) with every face smooth-shaded, and the UVs when UV is not empty and FUV is shaped like F."""
    uv = (UV, FUV) if len(UV) and FUV.shape == F.shape else None
    mesh = arrays_to_mesh(name, V, F, uv=uv)
    mesh.polygons.foreach_set("use_smooth", np.ones(len(mesh.polygons), dtype=bool))
    return mesh


def new_object(name, mesh, collection):
    """A new object named `name` using `mesh`, linked into `collection`."""
    obj = bpy.data.objects.new(name, mesh)
    collection.objects.link(obj)
    return obj
