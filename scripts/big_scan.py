"""Writes a big scan for the memory and time figures of a fit: the generic head in
millimetres, every quad cut into an N by N grid of quads and each of those into two
triangles (N = 20: 5.15M triangles, 2.6M vertices), 0.02 mm of noise, as a binary PLY,
and its key points as a landmark file (mm). Nothing it writes belongs in the repository.

    /usr/bin/python3 scripts/big_scan.py OUT_DIR [--grid N] [--cloud N]   # OUT_DIR/big_scan.ply, big_scan_landmarks.json

scripts/bench_big_scan.sh fits it under /usr/bin/time -v.
"""

import argparse
import json
import os

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TEMPLATE = os.path.join(REPO, "blend_templates", "generic_head.json")


def read_quads(path):
    V, F = [], []
    with open(path) as f:
        for line in f:
            if line.startswith("v "):
                V.append([float(x) for x in line.split()[1:4]])
            elif line.startswith("f "):
                F.append([int(c.split("/")[0]) - 1 for c in line.split()[1:]])
    F = np.array(F)
    assert F.shape[1] == 4, "the generic head is all quads"
    return np.array(V), F


def grid_mesh(V, F, n):
    """Each quad as an n by n grid (bilinear), the grids sharing the quads' edges; (V, triangles)."""
    edges = np.sort(np.stack([F, np.roll(F, -1, axis=1)], axis=2).reshape(-1, 2), axis=1)
    unique, edge_of = np.unique(edges, axis=0, return_inverse=True)
    edge_of = edge_of.reshape(-1, 4)
    t = np.arange(1, n) / n
    edge_points = (V[unique[:, 0], None, :] * (1 - t)[None, :, None] + V[unique[:, 1], None, :] * t[None, :, None])
    edge_base = len(V)
    face_base = edge_base + len(unique) * (n - 1)
    u = np.arange(n + 1) / n
    uu, vv = np.meshgrid(u, u, indexing="ij")  # [i, j]
    c = [V[F[:, k]][:, None, None, :] for k in range(4)]
    grid = ((1 - uu)[..., None] * (1 - vv)[..., None] * c[0] + uu[..., None] * (1 - vv)[..., None] * c[1]
            + uu[..., None] * vv[..., None] * c[2] + (1 - uu)[..., None] * vv[..., None] * c[3])
    interior = grid[:, 1:n, 1:n].reshape(-1, 3)
    index = np.empty((len(F), n + 1, n + 1), dtype=np.int64)
    index[:, 1:n, 1:n] = face_base + np.arange(len(F) * (n - 1) ** 2).reshape(len(F), n - 1, n - 1)
    index[:, 0, 0], index[:, n, 0], index[:, n, n], index[:, 0, n] = F[:, 0], F[:, 1], F[:, 2], F[:, 3]
    k = np.arange(1, n)

    def along(side, start, steps):
        """Indices of the points of edge `side` of each quad, at steps/n from corner `start`."""
        e = edge_of[:, side]
        forward = unique[e, 0] == F[:, start]
        step = np.where(forward[:, None], steps[None, :], n - steps[None, :])
        return edge_base + e[:, None] * (n - 1) + step - 1

    index[:, 1:n, 0] = along(0, 0, k)   # c0 -> c1
    index[:, n, 1:n] = along(1, 1, k)   # c1 -> c2
    index[:, 1:n, n] = along(2, 3, k)   # c3 -> c2 (edge 2 is c2-c3)
    index[:, 0, 1:n] = along(3, 0, k)   # c0 -> c3 (edge 3 is c3-c0)
    a, b = index[:, :-1, :-1], index[:, 1:, :-1]
    cc, d = index[:, 1:, 1:], index[:, :-1, 1:]
    tris = np.concatenate([np.stack([a, b, cc], -1).reshape(-1, 3), np.stack([a, cc, d], -1).reshape(-1, 3)])
    points = np.concatenate([V, edge_points.reshape(-1, 3), interior])
    return points, tris


def write_ply(path, V, T):
    header = ("ply\nformat binary_little_endian 1.0\nelement vertex %d\nproperty float x\nproperty float y\n"
              "property float z\nelement face %d\nproperty list uchar int vertex_indices\nend_header\n" % (len(V), len(T)))
    faces = np.empty(len(T), dtype=[("n", "u1"), ("i", "<i4", 3)])
    faces["n"], faces["i"] = 3, T
    with open(path, "wb") as f:
        f.write(header.encode())
        f.write(V.astype("<f4").tobytes())
        f.write(faces.tobytes())


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out_dir")
    parser.add_argument("--grid", type=int, default=20, help="each quad becomes N by N quads (default 20)")
    parser.add_argument("--cloud", type=int, default=0, metavar="N",
                        help="also write N of the scan's vertices as a point cloud, OUT_DIR/big_scan_cloud.xyz")
    args = parser.parse_args()
    with open(TEMPLATE) as f:
        template = json.load(f)
    V, F = read_quads(os.path.join(os.path.dirname(TEMPLATE), template["mesh"]))
    points, tris = grid_mesh(V * 1000.0, F, args.grid)
    points += np.random.default_rng(1).normal(scale=0.02, size=points.shape)
    os.makedirs(args.out_dir, exist_ok=True)
    scan = os.path.join(args.out_dir, "big_scan.ply")
    write_ply(scan, points, tris)
    key = {p["name"]: [1000.0 * x for x in p["position"]] for p in template["feature_points"] if p["key"]}
    landmarks = os.path.join(args.out_dir, "big_scan_landmarks.json")
    with open(landmarks, "w") as f:
        json.dump({"format": "head_recon.landmarks", "version": 1, "units": "mm", "points": key}, f)
    if args.cloud:
        chosen = np.random.default_rng(2).choice(len(points), size=min(args.cloud, len(points)), replace=False)
        np.savetxt(os.path.join(args.out_dir, "big_scan_cloud.xyz"), points[np.sort(chosen)], fmt="%.5f")
    print("%s: %d vertices, %d triangles; %s" % (scan, len(points), len(tris), landmarks))


if __name__ == "__main__":
    main()
