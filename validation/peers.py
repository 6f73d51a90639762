"""Peers run on the same inputs as head_recon's fit, and the thesis's own figures.

- rough_fit: the RBF-fitted generic the pipeline starts its fine fit from, rebuilt from
  the native stage bindings in the pipeline's order (surface, registration, feature
  points, region-aware RBF, subdivision); fit_head does not return it.
- shrinkwrap: Blender's Shrinkwrap modifier on that rough fit, limited to the facial
  vertex group, in nearest-surface-point or project (along the normals) mode: what an
  artist does by hand. Imports bpy when called.
- nricp: trimesh's registration.nricp_amberg (Amberg et al. 2007) from the subdivided
  generic, registered by the same landmarks, onto the same surface, with the key
  points as its landmarks. No bpy.
- THESIS: Tables 4.5-4.9 of the thesis, quoted.
Everything here works in the generic's frame (metres) and returns meshes in the scan's.
"""
import time

import numpy as np

from . import metrics

# Thesis Tables 4.5-4.8: reconstruction error between input and output mesh (mm), sampled
# (Hausdorff, both directions); Table 4.9: average seconds per process, four models.
THESIS = {
    "errors": [
        {"table": "4.5", "case": "person A, expression I", "output_to_input": {"max": 0.508250, "mean": 0.006017},
         "input_to_output": {"max": 0.038868, "mean": 0.000460}},
        {"table": "4.6", "case": "person A, expression II", "output_to_input": {"max": 0.935488, "mean": 0.124524},
         "input_to_output": {"max": 0.049997, "mean": 0.006655}},
        {"table": "4.7", "case": "person A, expression III", "output_to_input": {"max": 0.934314, "mean": 0.131328},
         "input_to_output": {"max": 0.049999, "mean": 0.007028}},
        {"table": "4.8", "case": "person B, expression I, eyes closed",
         "output_to_input": {"max": 0.302599, "mean": 0.006649},
         "input_to_output": {"max": 0.022376, "mean": 0.000492}},
    ],
    "seconds": {"table": "4.9", "surface_reconstruction": 5.0, "registration": 11.0, "rbf_deformation": 4.0,
                "subdivision": 3.0, "cylindrical_projection": 7.5, "post_refinement": 6.0, "repairing": 4.0},
}
THESIS_FIT_SECONDS = sum(v for k, v in THESIS["seconds"].items() if k not in ("table", "surface_reconstruction"))
# Stages of fit_head's report that the thesis's registration..repairing sum leaves out.
NOT_IN_THESIS_SUM = ("fill_holes", "reconstruct", "measure")


def thesis_means():
    """Mean over Tables 4.5-4.8 of (input->output mean, input->output max, output->input
    mean, output->input max), mm."""
    e = THESIS["errors"]
    return {key: float(np.mean([row[d][s] for row in e]))
            for key, (d, s) in {"in_out_mean": ("input_to_output", "mean"), "in_out_max": ("input_to_output", "max"),
                                "out_in_mean": ("output_to_input", "mean"),
                                "out_in_max": ("output_to_input", "max")}.items()}


def comparable_seconds(report):
    """fit_head's seconds for the stages the thesis's Table 4.9 sum covers."""
    return float(sum(s for k, s in report["seconds"].items() if k not in NOT_IN_THESIS_SUM))


def mesh_like(core, V, like):
    """A core.Mesh with positions V and the faces, UVs and UV faces of `like`."""
    mesh = core.Mesh(np.asarray(V, dtype=float), np.asarray(like.F))
    mesh.UV = like.UV
    mesh.FUV = like.FUV
    return mesh


def rough_fit(core, template, scan, landmarks, levels):
    """The pipeline's rough fit from the stage bindings. scan: core.Mesh (mesh or cloud);
    landmarks: core.Landmarks in the scan frame. Returns a dict: surface (core.Mesh, the
    filled or reconstructed scan in the generic frame), to_generic (Similarity scan ->
    generic), key (the landmarks with their key points completed, scan frame), mesh (the
    subdivided rough fit, generic frame), labels (#V facial mask), seconds."""
    start = time.perf_counter()
    fit = core.FitOptions()  # the stages' options as fit_head has them
    if scan.is_point_cloud:
        surface = core.reconstruct_surface(np.asarray(scan.V), np.asarray(scan.N), fit.reconstruct).mesh
    else:
        surface = core.fill_holes(scan, fit.fill_holes).mesh
    key = core.complete_key_points(landmarks, template)
    used = [n for n in template.registration_landmarks if n in key.points]
    src = np.array([key.points[n] for n in used])
    dst = np.array([template.points[template.index_of(n)].position for n in used])
    reg = core.register_similarity(src, dst).transform
    surface.V = reg.apply(np.asarray(surface.V))
    surface.N = np.zeros((0, 3))
    scan_surface = core.ScanSurface(surface)
    registered = core.Landmarks(points={n: reg.apply(np.asarray(p)[None, :])[0] for n, p in key.points.items()})
    targets = np.array(core.derive_feature_points(template, registered))
    non_key = np.array([p.index for p in template.points if not p.key and p.name not in registered.points])
    projection = core.backproject(targets[non_key], scan_surface, fit.backproject)
    hit = np.asarray(projection.hit)
    targets[non_key[hit]] = np.asarray(projection.points)[hit]
    vertex_region = np.full(template.mesh.V.shape[0], 2, dtype=np.int32)  # 0 lower lip, 1 upper, 2 else
    vertex_region[list(template.lips.region_lower)] = 0
    vertex_region[list(template.lips.region_upper)] = 1
    centres = np.array(template.positions())
    displacements = targets - centres
    centre_region = np.array([vertex_region[p.vertex] for p in template.points], dtype=np.int32)
    if len(template.back_points):
        back = np.asarray(core.back_of_head_points(template, targets, fit.back_of_head_proportion))
        back_centres = np.array([b.position for b in template.back_points])
        centres = np.vstack([centres, back_centres])
        displacements = np.vstack([displacements, back - back_centres])
        centre_region = np.concatenate([centre_region, np.full(len(back), 2, dtype=np.int32)])
    rough = core.deform_by_regions(np.asarray(template.mesh.V), vertex_region, centres, displacements, centre_region)
    sub = core.subdivide(mesh_like(core, rough, template.mesh), core.SubdivideOptions(levels=levels),
                         labels=metrics.facial_mask(template))
    return {"surface": surface, "to_generic": reg, "key": key, "mesh": sub.mesh, "labels": np.asarray(sub.labels),
            "seconds": time.perf_counter() - start}


def shrinkwrap(core, rough, mode="nearest"):
    """Blender's Shrinkwrap modifier (wrap_method NEAREST_SURFACEPOINT, or PROJECT along
    the vertex normals in both directions) on the rough fit's facial vertex group, target
    the same surface. Returns (core.Mesh in the scan frame, seconds of the modifier)."""
    import bpy
    from head_recon.blender.mesh import arrays_to_mesh

    target = bpy.data.objects.new("HeadRecon_ShrinkwrapTarget", arrays_to_mesh(
        "HeadRecon_ShrinkwrapTarget", np.asarray(rough["surface"].V), np.asarray(rough["surface"].F)))
    mesh = rough["mesh"]
    obj = bpy.data.objects.new("HeadRecon_Shrinkwrap", arrays_to_mesh(
        "HeadRecon_Shrinkwrap", np.asarray(mesh.V), np.asarray(mesh.F)))
    for o in (target, obj):
        bpy.context.scene.collection.objects.link(o)
    group = obj.vertex_groups.new(name="face")
    group.add([int(v) for v in np.flatnonzero(rough["labels"] == 1)], 1.0, "REPLACE")
    try:
        start = time.perf_counter()
        mod = obj.modifiers.new("Shrinkwrap", "SHRINKWRAP")
        mod.target = target
        mod.vertex_group = "face"
        if mode == "project":
            mod.wrap_method = "PROJECT"
            mod.use_negative_direction = True
            mod.use_positive_direction = True
        else:
            mod.wrap_method = "NEAREST_SURFACEPOINT"
        depsgraph = bpy.context.evaluated_depsgraph_get()
        evaluated = obj.evaluated_get(depsgraph)
        out = evaluated.to_mesh()
        V = np.empty(len(out.vertices) * 3)
        out.vertices.foreach_get("co", V)
        evaluated.to_mesh_clear()
        seconds = time.perf_counter() - start
    finally:
        meshes = [obj.data, target.data]
        bpy.data.objects.remove(obj)
        bpy.data.objects.remove(target)
        for m in meshes:
            bpy.data.meshes.remove(m)
    V = V.reshape(-1, 3)
    return mesh_like(core, rough["to_generic"].inverse().apply(V), mesh), seconds


def nricp(core, trimesh, template, rough, levels, distance_threshold=0.01, cloud=None):
    """trimesh.registration.nricp_amberg from the generic (its key feature-point vertices
    as source landmarks, the registered key points as their targets) onto the rough fit's
    surface, or onto the scan's points themselves when cloud (#P by 3, scan frame) is
    given (nricp_amberg takes point clouds; on the reconstructed surface it is ten times
    slower); default steps, matches farther than distance_threshold (metres) ignored. It
    runs on the unsubdivided generic (at subdivision 1 it takes minutes per case) and its
    result is subdivided like ours, so both have the same topology. Returns (core.Mesh in
    the scan frame, seconds)."""
    reg, key = rough["to_generic"], rough["key"]
    names = [p.name for p in template.points if p.key and p.name in key.points]
    vertices = np.array([template.points[template.index_of(n)].vertex for n in names])
    targets = reg.apply(np.array([key.points[n] for n in names]))
    start = time.perf_counter()
    generic = template.mesh
    source = trimesh.Trimesh(np.asarray(generic.V), np.asarray(core.triangulate(generic.F)), process=False)
    if cloud is not None:
        # A Trimesh without faces: trimesh 4.5's nricp_amberg reads .faces of its target.
        target = trimesh.Trimesh(reg.apply(np.asarray(cloud)), np.zeros((0, 3), dtype=np.int64), process=False)
    else:
        target = trimesh.Trimesh(np.asarray(rough["surface"].V), np.asarray(core.triangulate(rough["surface"].F)),
                                 process=False)
    V = np.asarray(trimesh.registration.nricp_amberg(source, target, source_landmarks=vertices,
                                                     target_positions=targets,
                                                     distance_threshold=distance_threshold))
    fitted = core.subdivide(mesh_like(core, V, generic), core.SubdivideOptions(levels=levels)).mesh
    seconds = time.perf_counter() - start
    return mesh_like(core, reg.inverse().apply(np.asarray(fitted.V)), fitted), seconds
