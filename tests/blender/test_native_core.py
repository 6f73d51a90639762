"""The native core as Blender's Python sees it: stages, NumPy arrays, translated errors."""

import numpy as np
import pytest

from head_recon.core import native as native_loader


@pytest.fixture(scope="module")
def core():
    native_loader.reset()
    return native_loader.module()


def icosphere_like(core, levels=3):
    """A closed triangle sphere: an octahedron Loop-subdivided and pushed to radius 1."""
    V = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    F = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4],
                  [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]], np.int32)
    mesh = core.loop_subdivide(core.Mesh(V, F), levels=levels).mesh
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
    result = core.loop_subdivide(mesh, levels=2)
    assert result.mesh.V.shape == (18 + 48 + (48 * 2 + 32 * 3), 3)
    assert result.mesh.F.shape == (32 * 16, 3)


def test_distance_to_self_is_zero_and_to_offset_copy_is_the_offset(core):
    sphere = icosphere_like(core, 4)
    stats = core.two_way_distance(sphere, sphere)
    assert stats["a_to_b"]["max"] < 1e-12 if isinstance(stats, dict) else stats.a_to_b.max < 1e-12
    bigger = core.Mesh(sphere.V * 2.0, sphere.F)
    surface = core.ScanSurface(sphere.V, sphere.F)
    d = core.point_distances(bigger.V, surface)
    assert np.allclose(d, 1.0, atol=1e-3)


def test_scan_surface_rejects_a_point_cloud(core):
    with pytest.raises(ValueError):
        core.ScanSurface(np.zeros((10, 3)), np.zeros((0, 3), np.int32))


def test_generic_head_subdivides_by_catmull_clark_keeping_its_vertices(core):
    import os
    path = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                        "blend_templates", "generic_head.obj")
    head = core.load_mesh(path)
    result = core.subdivide(head, levels=1)
    info = core.mesh_info(head)
    assert result.mesh.V.shape[0] == info["n_vertices"] + info["n_edges"] + info["n_faces"]
    assert result.mesh.F.shape[1] == 4
    sub_info = core.mesh_info(result.mesh)
    assert sub_info["boundary_loops"] == info["boundary_loops"] == 1
    assert sub_info["euler_characteristic"] == info["euler_characteristic"]


def test_fit_head_from_python_keeps_the_template_topology(core, tmp_path):
    import os
    import subprocess
    repo = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    subprocess.run(["/usr/bin/python3", os.path.join(repo, "samples", "make_sample.py"), str(tmp_path)],
                   check=True, capture_output=True)
    template = core.load_template(os.path.join(repo, "blend_templates"))
    scan = core.load_mesh(str(tmp_path / "face_scan.ply"))
    landmarks = core.load_landmarks(str(tmp_path / "face_landmarks.json"), template)
    mesh, fitted, report = core.fit_head(scan, landmarks, template)
    reference = core.subdivide(template.mesh, levels=1).mesh
    assert report["topology_identical"]
    assert np.array_equal(mesh.F, reference.F)
    assert fitted.sum() > 1000
    assert report["scan_to_result"]["mean"] < 2.0  # millimetres, the scan's units
    assert np.array_equal(scan.V, core.load_mesh(str(tmp_path / "face_scan.ply")).V)  # input untouched
    assert report["flipped_triangles"]["after"] == 0
    assert report["vertices"] == mesh.V.shape[0]
    with pytest.raises(ValueError, match="mode"):
        core.fit_head(scan, landmarks, template, mode="sideways")
    with pytest.raises(ValueError, match="at least one pass"):
        core.fit_head(scan, landmarks, template, fine_fit_passes=0)
    one_pass = core.fit_head(scan, landmarks, template, fine_fit_passes=1)[2]
    assert one_pass["fine_fit"]["moved"] <= report["fine_fit"]["moved"]
    assert core.FIT_DEFAULTS["fine_fit_passes"] == 4
    assert report["key_points_pinned"] > 0
    assert core.fit_head(scan, landmarks, template, pin_key_points=False)[2]["key_points_pinned"] == 0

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
