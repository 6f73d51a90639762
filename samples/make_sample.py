#!/usr/bin/env python3
"""Writes the embedded samples used by scripts/run_sample.sh.

1. face_scan.ply + face_landmarks.json: a front range scan (a regular grid of depth
   samples, triangulated like a structured-light scanner's output, so its tessellation
   is its own) of another person made by deforming the generic head smoothly (wider,
   shorter, fuller nose), with 0.1 mm noise, in millimetres and an unknown pose; the key
   landmarks in the project's landmark JSON. This is what `head-recon fit` runs on.

2. A smooth head-like reference surface ("generic") and a "scan" of a different person
made the way scanners give them: another tessellation, only the front of the head, a hole,
measurement noise, millimetres instead of metres and an unknown pose. The 9 registration
landmarks (eye corners, nose, mouth, chin) are written for both as a pairs file.

    python3 samples/make_sample.py OUT_DIR
"""
import json
import math
import os
import sys

import numpy as np

# Named landmark directions on the unit sphere (x: subject's left, y: up, z: front).
LANDMARKS = {
    "eye_outer_corner_right": (-0.42, 0.18, 0.89),
    "eye_inner_corner_right": (-0.13, 0.17, 0.97),
    "eye_inner_corner_left": (0.13, 0.17, 0.97),
    "eye_outer_corner_left": (0.42, 0.18, 0.89),
    "nose_tip": (0.0, -0.05, 1.0),
    "mouth_corner_right": (-0.22, -0.38, 0.90),
    "mouth_corner_left": (0.22, -0.38, 0.90),
    "upper_lip_center": (0.0, -0.33, 0.94),
    "chin": (0.0, -0.72, 0.69),
}


def head_radius(d, axes, nose):
    """Radius of a head-like star-shaped surface along unit directions d (#P by 3)."""
    x, y, z = d[:, 0], d[:, 1], d[:, 2]
    ellipsoid = 1.0 / np.sqrt((x / axes[0]) ** 2 + (y / axes[1]) ** 2 + (z / axes[2]) ** 2)
    nose_dir = np.array([0.0, -0.05, 1.0]) / np.linalg.norm([0.0, -0.05, 1.0])
    bump = nose * np.exp(-np.sum((d - nose_dir) ** 2, axis=1) / (2 * 0.12 ** 2))
    brow = 0.004 * np.exp(-((y - 0.3) ** 2) / 0.01) * np.clip(z, 0, None)
    return ellipsoid + bump + brow


def lat_long(n_around, n_rings, pole_axis):
    """Unit-sphere latitude-longitude triangle mesh with its poles on pole_axis (0, 1 or 2)."""
    dirs = []
    for j in range(1, n_rings):
        theta = math.pi * j / n_rings
        for i in range(n_around):
            phi = 2 * math.pi * i / n_around
            dirs.append((math.sin(theta) * math.cos(phi), math.cos(theta), math.sin(theta) * math.sin(phi)))
    dirs += [(0, 1, 0), (0, -1, 0)]
    d = np.array(dirs)
    top, bottom = len(dirs) - 2, len(dirs) - 1
    faces = []
    rings = n_rings - 1
    for i in range(n_around):
        i1 = (i + 1) % n_around
        faces.append((top, i1, i))
        for j in range(rings - 1):
            p, q, r, s = j * n_around + i, j * n_around + i1, (j + 1) * n_around + i1, (j + 1) * n_around + i
            faces += [(p, q, r), (p, r, s)]
        faces.append((bottom, (rings - 1) * n_around + i, (rings - 1) * n_around + i1))
    order = {1: [0, 1, 2], 2: [0, 2, 1], 0: [1, 0, 2]}[pole_axis]
    d = d[:, order]
    f = np.array(faces)
    if pole_axis != 1:  # swapping two axes mirrors the mesh: restore outward orientation
        f = f[:, [0, 2, 1]]
    return d, f


def random_rotation(rng):
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def write_obj(path, v, f):
    with open(path, "w") as out:
        out.write("# head_recon sample\n")
        out.writelines("v %.9g %.9g %.9g\n" % tuple(p) for p in v)
        out.writelines("f %d %d %d\n" % tuple(t + 1) for t in f)


def write_ply(path, v, f):
    with open(path, "wb") as out:
        out.write(("ply\nformat binary_little_endian 1.0\ncomment head_recon sample scan\n"
                   "element vertex %d\nproperty float x\nproperty float y\nproperty float z\n"
                   "element face %d\nproperty list uchar int vertex_indices\nend_header\n"
                   % (len(v), len(f))).encode())
        out.write(v.astype("<f4").tobytes())
        rows = np.zeros(len(f), dtype=[("n", "u1"), ("i", "<i4", 3)])
        rows["n"] = 3
        rows["i"] = f
        out.write(rows.tobytes())


REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def native_module():
    sys.path.insert(0, os.path.join(REPO, "addon", "head_recon"))
    try:
        import _native
    except ImportError as error:
        sys.exit("make_sample: the native module is not built (%s); run bash scripts/setup.sh" % error)
    return _native


def another_person(V, nose_tip):
    """The generic's vertices deformed smoothly into another face (metres)."""
    bump = 0.004 * np.exp(-np.sum((V - nose_tip) ** 2, axis=1) / (2 * 0.012 ** 2))
    out = V * np.array([1.05, 0.97, 1.02])
    out[:, 1] -= 0.3 * bump
    out[:, 2] += bump
    return out


def write_face_scan(out_dir, rng):
    core = native_module()
    template_dir = os.path.join(REPO, "blend_templates")
    with open(os.path.join(template_dir, "generic_head.json")) as f:
        template = json.load(f)
    head = core.load_mesh(os.path.join(template_dir, template["mesh"]))
    points = {p["name"]: p for p in template["feature_points"]}
    truth = another_person(head.V, np.array(points["nose_tip"]["position"]))

    step = 0.0012  # 1.2 mm depth-image spacing
    xs = np.arange(-0.085, 0.085, step)
    ys = np.arange(-0.13, 0.11, step)
    gx, gy = np.meshgrid(xs, ys)
    origins = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, 1.0)])
    dirs = np.tile([0.0, 0.0, -1.0], (gx.size, 1))
    hits = core.ScanSurface(truth, head.F).cast_rays(origins, dirs)
    hit = hits.hit.reshape(gx.shape)
    z = hits.points[:, 2].reshape(gx.shape)
    ids = -np.ones(gx.shape, dtype=np.int64)
    ids[hit] = np.arange(hit.sum())
    corner = lambda arr, r, c: arr[r:arr.shape[0] - 1 + r, c:arr.shape[1] - 1 + c]  # grid squares' corner (r, c)
    faces = []
    for (a, b, c) in (((0, 0), (0, 1), (1, 1)), ((0, 0), (1, 1), (1, 0))):
        ia, ib, ic = (corner(ids, *k) for k in (a, b, c))
        za, zb, zc = (corner(z, *k) for k in (a, b, c))
        ok = (ia >= 0) & (ib >= 0) & (ic >= 0)
        ok &= np.maximum(np.maximum(za, zb), zc) - np.minimum(np.minimum(za, zb), zc) < 0.004
        faces.append(np.column_stack([ia[ok], ib[ok], ic[ok]]))
    faces = np.vstack(faces)
    scan_m = hits.points[hits.hit] + rng.normal(scale=0.0001, size=(int(hit.sum()), 3))

    rotation = random_rotation(rng)
    translation = rng.uniform(-300, 300, size=3)
    to_scan = lambda p: 1000.0 * p @ rotation.T + translation
    write_ply(os.path.join(out_dir, "face_scan.ply"), to_scan(scan_m), faces)
    landmarks = {name: list(map(float, to_scan(truth[p["vertex"]][None, :])[0]))
                 for name, p in points.items() if p["key"] and abs(truth[p["vertex"], 0]) < 0.07}
    with open(os.path.join(out_dir, "face_landmarks.json"), "w") as out:
        json.dump({"format": "head_recon.landmarks", "version": 1, "units": "mm", "points": landmarks},
                  out, indent=2)
    print("sample: wrote %s/{face_scan.ply, face_landmarks.json} (%d vertices, %d triangles, %d landmarks)"
          % (out_dir, len(scan_m), len(faces), len(landmarks)))


def main(out_dir):
    os.makedirs(out_dir, exist_ok=True)
    rng = np.random.default_rng(20261212)
    landmark_dirs = np.array([LANDMARKS[k] for k in LANDMARKS], dtype=float)
    landmark_dirs /= np.linalg.norm(landmark_dirs, axis=1, keepdims=True)

    # The reference head, in metres: semi-axes from head breadth 15.2 cm, height 23 cm
    # (vertex to chin), length 19.6 cm (adult means, Farkas 1994).
    generic_axes, generic_nose = (0.076, 0.115, 0.098), 0.018
    d, f = lat_long(96, 64, pole_axis=1)
    generic_v = d * head_radius(d, generic_axes, generic_nose)[:, None]
    write_obj(os.path.join(out_dir, "generic.obj"), generic_v, f)
    generic_lm = landmark_dirs * head_radius(landmark_dirs, generic_axes, generic_nose)[:, None]

    # The scan: another person (other proportions), another tessellation (poles along z),
    # only the front, a hole at the left cheek, 0.2 mm noise, millimetres, unknown pose.
    scan_axes, scan_nose = (0.079, 0.112, 0.101), 0.021
    d, f = lat_long(220, 160, pole_axis=2)
    keep_face = np.all(d[f][:, :, 2] > -0.05, axis=1)
    hole_center = np.array([0.55, -0.1, 0.83]) / np.linalg.norm([0.55, -0.1, 0.83])
    keep_face &= np.linalg.norm(d[f].mean(axis=1) - hole_center, axis=1) > 0.08
    f = f[keep_face]
    used = np.unique(f)
    remap = -np.ones(len(d), dtype=int)
    remap[used] = np.arange(len(used))
    d, f = d[used], remap[f]
    scan_m = d * head_radius(d, scan_axes, scan_nose)[:, None]
    scan_m += rng.normal(scale=0.0002, size=scan_m.shape)
    scan_lm_m = landmark_dirs * head_radius(landmark_dirs, scan_axes, scan_nose)[:, None]

    rotation = random_rotation(rng)
    scale = 1000.0  # metres -> millimetres
    translation = rng.uniform(-300, 300, size=3)
    to_scan = lambda p: scale * p @ rotation.T + translation
    write_ply(os.path.join(out_dir, "scan.ply"), to_scan(scan_m), f)

    names = list(LANDMARKS)
    pairs = {
        "format": "head_recon.pairs",
        "version": 1,
        "comment": "9 registration landmarks: source = scan (mm), target = generic (m)",
        "source": {n: list(map(float, p)) for n, p in zip(names, to_scan(scan_lm_m))},
        "target": {n: list(map(float, p)) for n, p in zip(names, generic_lm)},
    }
    with open(os.path.join(out_dir, "pairs.json"), "w") as out:
        json.dump(pairs, out, indent=2)
    print("sample: wrote %s/{generic.obj, scan.ply, pairs.json} (scan: %d vertices, %d triangles)"
          % (out_dir, len(scan_m), len(f)))
    write_face_scan(out_dir, rng)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
