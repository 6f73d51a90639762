"""Scans for the feature-point tests: front range scans of a face that is not the generic head.

The generic head is deformed smoothly into another face and sampled on a regular grid
of rays from the front (as a structured-light scanner would), so the scan's tessellation
is a grid of its own, not the generic's.
"""

import bpy
import numpy as np
import pytest

import head_recon
from head_recon.core import feature_layout


def other_face(V, nose_tip):
    """The generic's vertices (metres, y up, face +z) deformed into another face."""
    bump = 0.004 * np.exp(-np.sum((V - nose_tip) ** 2, axis=1) / (2 * 0.012 ** 2))
    out = V * np.array([1.04, 0.98, 1.03])
    out[:, 1] -= 0.3 * bump
    out[:, 2] += bump
    return out


def range_scan(step=0.002, half_width=0.09, bottom=-0.14, top=0.12):
    """(V, F, truth_layout_points): a front range scan in the template's frame and units, its grid triangulated.

    truth_layout_points (#points by 3) are the template's feature points carried by the
    same deformation, i.e. where they really are on this face.
    """
    native = head_recon.core.native.module()
    layout = feature_layout.layout_for()
    head = layout.template.mesh
    nose = layout.positions[layout.index["nose_tip"]]
    truth = other_face(np.asarray(head.V), nose)
    xs = np.arange(-half_width, half_width, step)
    ys = np.arange(bottom, top, step)
    gx, gy = np.meshgrid(xs, ys)
    origins = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, 1.0)])
    hits = native.ScanSurface(truth, head.F).cast_rays(origins, np.tile([0.0, 0.0, -1.0], (gx.size, 1)))
    hit = hits.hit.reshape(gx.shape)
    z = hits.points[:, 2].reshape(gx.shape)
    ids = -np.ones(gx.shape, dtype=np.int64)
    ids[hit] = np.arange(hit.sum())
    faces = []
    for corners in (((0, 0), (0, 1), (1, 1)), ((0, 0), (1, 1), (1, 0))):
        blocks = [(ids[a:ids.shape[0] - 1 + a, b:ids.shape[1] - 1 + b], z[a:z.shape[0] - 1 + a, b:z.shape[1] - 1 + b])
                  for a, b in corners]
        ok = np.all([i >= 0 for i, _ in blocks], axis=0)
        depth = np.array([d for _, d in blocks])
        ok &= depth.max(axis=0) - depth.min(axis=0) < 0.006
        faces.append(np.column_stack([i[ok] for i, _ in blocks]))
    V = hits.points[hits.hit]
    F = np.vstack(faces).astype(np.int32)
    truth_points = truth[[p.vertex for p in layout.template.points]]
    return V, F, truth_points


def write_mesh(path, V, F=None):
    native = head_recon.core.native.module()
    mesh = native.Mesh(np.asarray(V, dtype=np.float64),
                       np.asarray(F if F is not None else np.empty((0, 3)), dtype=np.int32))
    native.save_mesh(str(path), mesh)
    return str(path)


_SCAN = {}


def cached_range_scan():
    """range_scan() computed once per test session."""
    if not _SCAN:
        _SCAN["scan"] = range_scan()
    return _SCAN["scan"]


def vertex_array(obj):
    V = np.empty(len(obj.data.vertices) * 3)
    obj.data.vertices.foreach_get("co", V)
    return V.reshape(-1, 3)


@pytest.fixture
def points_scene(addon, clean_scene):
    """The registered add-on with default settings; removes the collections, node groups and materials a test adds."""
    scene = bpy.context.scene
    collections = set(bpy.data.collections)
    groups = set(bpy.data.node_groups)
    materials = set(bpy.data.materials)
    settings = scene.head_recon
    for name in ("scan_object", "template_object", "template_json", "landmarks_file", "symmetric_eyes",
                 "back_of_head_proportion", "mode", "subdivision_levels"):
        settings.property_unset(name)
    yield scene
    settings.scan_object = None
    settings.template_object = None
    for collection in set(bpy.data.collections) - collections:
        bpy.data.collections.remove(collection)
    for group in set(bpy.data.node_groups) - groups:
        bpy.data.node_groups.remove(group)
    for material in set(bpy.data.materials) - materials:
        bpy.data.materials.remove(material)


@pytest.fixture
def scan_file(tmp_path):
    """A PLY front range scan of another face (template frame and units) and its true feature points."""
    V, F, truth = cached_range_scan()
    return write_mesh(tmp_path / "face_scan.ply", V, F), V, F, truth


@pytest.fixture
def placed(points_scene, scan_file):
    """A scan imported through the operator, with feature points placed from its bounds."""
    path, V, F, truth = scan_file
    assert bpy.ops.head_recon.import_scan(filepath=path) == {'FINISHED'}
    scan = points_scene.head_recon.scan_object
    assert bpy.ops.head_recon.place_feature_points() == {'FINISHED'}
    return scan
