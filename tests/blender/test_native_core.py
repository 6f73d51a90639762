"""The native core as Blender's Python sees it: stages, NumPy arrays, translated errors."""

import copy
import glob
import json
import os
import re
import subprocess

import numpy as np
import pytest

from head_recon.core import native as native_loader

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


@pytest.fixture(scope="module")
def core():
    native_loader.reset()
    return native_loader.module()


def icosphere_like(core, levels=3):
    """A closed triangle sphere: an octahedron Loop-subdivided and pushed to radius 1."""
    V = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    F = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4],
                  [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]], np.int32)
    mesh = core.loop_subdivide(core.Mesh(V, F), core.SubdivideOptions(levels=levels)).mesh
    mesh.V = mesh.V / np.linalg.norm(mesh.V, axis=1, keepdims=True)
    return mesh


def test_bad_file_raises_value_error_naming_the_file(core, tmp_path):
    path = tmp_path / "broken_scan.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
    with pytest.raises(ValueError, match="broken_scan.obj"):
        core.load_mesh(str(path))
    with pytest.raises(core.InvalidInput):
        core.load_mesh(str(tmp_path / "missing.ply"))


def test_save_and_load_round_trip_exactly(core, tmp_path):
    mesh = icosphere_like(core, 2)
    for name in ("a.obj", "a.ply", "a.off"):
        core.save_mesh(str(tmp_path / name), mesh)
        back = core.load_mesh(str(tmp_path / name))
        assert np.array_equal(back.V, mesh.V)
        assert np.array_equal(back.F, mesh.F)


def test_registration_recovers_a_similarity(core):
    rng = np.random.default_rng(7)
    source = rng.normal(size=(9, 3))
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    target = 3.7 * source @ R.T + np.array([0.1, -2.0, 5.0])
    result = core.register_similarity(source, target)
    assert result.transform.scale == pytest.approx(3.7, abs=1e-9)
    assert np.allclose(result.transform.rotation, R, atol=1e-9)
    assert result.rms_residual < 1e-9
    with pytest.raises(ValueError):
        core.register_similarity(source[:2], target[:2])


def test_subdivision_counts_are_exact(core):
    mesh = icosphere_like(core, 1)  # 18 vertices, 32 faces, 48 edges
    result = core.loop_subdivide(mesh, core.SubdivideOptions(levels=2))
    assert result.mesh.V.shape == (18 + 48 + (48 * 2 + 32 * 3), 3)
    assert result.mesh.F.shape == (32 * 16, 3)


def test_distance_to_self_is_zero_and_to_offset_copy_is_the_offset(core):
    sphere = icosphere_like(core, 4)
    stats = core.two_way_distance(sphere, sphere)
    assert stats.a_to_b.max < 1e-12 and stats.b_to_a.count == len(sphere.V)
    bigger = core.Mesh(sphere.V * 2.0, sphere.F)
    surface = core.ScanSurface(sphere.V, sphere.F)
    d = core.point_distances(bigger.V, surface)
    assert np.allclose(d, 1.0, atol=1e-3)


def test_scan_surface_rejects_a_point_cloud(core):
    with pytest.raises(ValueError):
        core.ScanSurface(np.zeros((10, 3)), np.zeros((0, 3), np.int32))


def test_generic_head_subdivides_by_catmull_clark_keeping_its_vertices(core):
    head = core.load_mesh(os.path.join(REPO, "blend_templates", "generic_head.obj"))
    result = core.subdivide(head)
    info = core.mesh_info(head)
    assert result.mesh.V.shape[0] == info.n_vertices + info.n_edges + info.n_faces
    assert result.mesh.F.shape[1] == 4
    sub_info = core.mesh_info(result.mesh)
    assert sub_info.boundary_loops == info.boundary_loops == 1
    assert sub_info.euler_characteristic == info.euler_characteristic
    with pytest.raises(core.InvalidInput, match="quad"):
        core.subdivide(head, core.SubdivideOptions(scheme=core.SubdivisionScheme.loop))


def _header_structs():
    """Names of the structs the native headers declare."""
    names = set()
    for path in glob.glob(os.path.join(REPO, "native", "include", "head_recon", "*.h")):
        with open(path) as header:
            names |= set(re.findall(r"^struct (\w+)\b", header.read(), re.MULTILINE))
    return names


# Bound by hand: the mesh and the template's read-only records.
DATA_CLASSES = {"Mesh", "HeadTemplate", "FeaturePoint", "BackPoint", "LipData", "LidData", "EyeLids"}
# fit_head returns (mesh, fitted, report dict): the report is report_json's JSON, as the CLI writes it.
# FitState is what the fit's steps hand on, in C++.
FIT_REPORT = {"FitResult", "FitReport", "StageTime", "FitState"}
# Connectivity tables the stages build and read in C++ (topology.h, self_intersections.h): no
# options or results, and no Python caller needs them.
TABLES = {"EdgeTopology", "BoundaryLoop", "CompressedLists", "FaceTriangulation", "FaceOrientation"}


def test_every_options_and_result_struct_is_a_class_with_its_defaults(core):
    names = _header_structs() - DATA_CLASSES - FIT_REPORT - TABLES
    assert {"FitOptions", "RepairOptions", "RepairResult", "ReconstructOptions", "MeshInfo"} <= names
    assert all(hasattr(core, name) for name in DATA_CLASSES)
    for name in sorted(names):
        cls = getattr(core, name, None)
        assert cls is not None, f"{name} is not bound"
        value = cls()
        assert cls._fields, name
        shown = repr(value)
        assert shown.startswith(name + "(") and all(f"{field}=" in shown for field in cls._fields), shown
        copied = copy.deepcopy(value)
        assert repr(copied) == shown
    with pytest.raises(TypeError, match="unexpected field 'max_iteration'"):
        core.RepairOptions(max_iteration=3)


def test_options_are_set_by_keyword_and_nested_options_by_attribute(core):
    options = core.FineFitOptions(max_distance=0.005, mode=core.ProjectionMode.cylindrical,
                                  rejected_triangles=np.array([0, 1, 0]))
    assert options.max_distance == 0.005 and options.mode == core.ProjectionMode.cylindrical
    assert options.rejected_triangles.dtype == np.int32 and list(options.rejected_triangles) == [0, 1, 0]
    assert core.FineFitOptions().max_normal_angle_deg == options.max_normal_angle_deg
    seam = core.SeamSmoothingOptions()
    seam.rbf.k2 = 2.5
    assert seam.rbf.k2 == 2.5 and core.SeamSmoothingOptions().rbf.k2 != 2.5
    fit = core.FitOptions(nonrigid_fit=core.NonrigidFitOptions(stiffness=[10.0]))
    assert fit.nonrigid_fit.stiffness == [10.0]
    fit.fine_fit.max_distance = 0.003
    assert fit.fine_fit.max_distance == 0.003 and core.FitOptions().fine_fit.max_distance != 0.003
    with pytest.raises(TypeError, match="field 'mode' cannot be set from a str"):
        core.FineFitOptions(mode="normal")  # an enum, not a string
    with pytest.raises(core.InvalidInput, match="fine-fit distance"):
        core.check_fit_options(core.FitOptions(fine_fit=core.FineFitOptions(max_distance=0.0)))


def test_mesh_info_fields_are_the_keys_of_the_cli_json(core, tmp_path):
    cli = os.path.join(os.environ.get("HEAD_RECON_BUILD_DIR", os.path.join(REPO, "build")), "head-recon")
    if not os.path.isfile(cli):
        pytest.skip(f"the CLI is not built ({cli})")
    mesh = icosphere_like(core, 1)
    path = str(tmp_path / "sphere.obj")
    core.save_mesh(path, mesh)
    printed = json.loads(subprocess.run([cli, "info", path, "--json"], check=True, capture_output=True,
                                        text=True).stdout)
    info = core.mesh_info(mesh)
    for field in core.MeshInfo._fields:
        value = getattr(info, field)
        assert printed[field] == (list(value) if isinstance(value, np.ndarray) else value), field
    assert (info.n_vertices, info.n_edges, info.components, info.boundary_loops) == (18, 48, 1, 0)


def test_fit_head_from_python_keeps_the_template_topology(core, tmp_path):
    repo = REPO
    subprocess.run(["/usr/bin/python3", os.path.join(repo, "samples", "make_sample.py"), str(tmp_path)],
                   check=True, capture_output=True)
    template = core.load_template(os.path.join(repo, "blend_templates"))
    scan = core.load_mesh(str(tmp_path / "face_scan.ply"))
    landmarks = core.load_landmarks(str(tmp_path / "face_landmarks.json"), template)
    mesh, fitted, report = core.fit_head(scan, landmarks, template)
    reference = core.subdivide(template.mesh, core.SubdivideOptions(levels=1)).mesh
    assert report["topology_identical"]
    assert np.array_equal(mesh.F, reference.F)
    assert fitted.sum() > 1000
    assert report["scan_to_result"]["mean"] < 2.0  # millimetres, the scan's units
    assert np.array_equal(scan.V, core.load_mesh(str(tmp_path / "face_scan.ply")).V)  # input untouched
    assert report["flipped_triangles"]["after"] == 0
    assert report["vertices"] == mesh.V.shape[0]
    with pytest.raises(ValueError, match="at least one pass"):
        core.fit_head(scan, landmarks, template, core.FitOptions(fine_fit_passes=0))
    one_pass = core.fit_head(scan, landmarks, template, core.FitOptions(fine_fit_passes=1))[2]
    assert one_pass["fine_fit"]["moved"] <= report["fine_fit"]["moved"]
    assert core.FitOptions().fine_fit_passes > 1
    assert report["key_points_pinned"] > 0
    unpinned = core.fit_head(scan, landmarks, template, options=core.FitOptions(pin_key_points=False))
    assert unpinned[2]["key_points_pinned"] == 0

    stages = []

    def progress(stage, fraction):
        stages.append((stage, fraction))
        return True

    core.fit_head(scan, landmarks, template, progress=progress)
    assert [s for s, _ in stages] == list(report["seconds"])
    assert stages[-1][1] == 1.0

    with pytest.raises(core.Cancelled, match="after the register stage"):
        core.fit_head(scan, landmarks, template, progress=lambda stage, fraction: stage != "register")

    def failing(stage, fraction):
        raise KeyError("no such stage")

    with pytest.raises(core.Cancelled, match="no such stage"):
        core.fit_head(scan, landmarks, template, progress=failing)
