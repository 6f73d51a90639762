"""Tests of the generic head asset (blend_templates/): pytest with numpy and the native module.

    /usr/bin/python3 -m pytest tests/python/test_generic_head.py
    blender -b --factory-startup --python-exit-code 1 -P tests/blender/run_tests.py

The builder is run into temporary directories with the system Python (/usr/bin/python3,
which has numpy; inside Blender sys.executable may not); the checks read what it wrote.
"""
import collections
import filecmp
import json
import os
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TEMPLATES = os.path.join(ROOT, "blend_templates")
BUILDER = os.path.join(TEMPLATES, "build_generic_head.py")
OUTPUTS = ("generic_head.obj", "generic_head.json")
BUILD_PYTHON = "/usr/bin/python3" if os.path.exists("/usr/bin/python3") else sys.executable
NATIVE_DIR = os.path.join(ROOT, "addon", "head_recon")


def run_builder(out_dir):
    subprocess.run([BUILD_PYTHON, BUILDER, "--out-dir", str(out_dir)], check=True,
                   stdout=subprocess.DEVNULL)


def native_module():
    """The compiled core: the add-on package's copy when addon/ is on sys.path (inside
    Blender's test runner), else the module file itself."""
    try:
        from head_recon import _native
    except ImportError:
        if NATIVE_DIR not in sys.path:
            sys.path.insert(0, NATIVE_DIR)
        import _native
    return _native


def read_obj(path):
    V, UV, F, FT = [], [], [], []
    with open(path) as fh:
        for line in fh:
            if line.startswith("v "):
                V.append([float(x) for x in line.split()[1:4]])
            elif line.startswith("vt "):
                UV.append([float(x) for x in line.split()[1:3]])
            elif line.startswith("f "):
                corners = [c.split("/") for c in line.split()[1:]]
                F.append([int(c[0]) - 1 for c in corners])
                FT.append([int(c[1]) - 1 for c in corners])
    return np.array(V), np.array(UV), F, FT


@pytest.fixture(scope="session")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("generic_a")
    run_builder(out)
    V, UV, F, FT = read_obj(os.path.join(out, "generic_head.obj"))
    with open(os.path.join(out, "generic_head.json")) as fh:
        template = json.load(fh)
    return {"dir": out, "V": V, "UV": UV, "F": F, "FT": FT, "T": template}


def edge_faces(F):
    directed = collections.Counter()
    undirected = collections.Counter()
    for f in F:
        for i in range(len(f)):
            a, b = f[i], f[(i + 1) % len(f)]
            directed[(a, b)] += 1
            undirected[(min(a, b), max(a, b))] += 1
    return directed, undirected


def triangulate(F):
    tris = []
    for f in F:
        for i in range(1, len(f) - 1):
            tris.append([f[0], f[i], f[i + 1]])
    return np.array(tris)


def segment_triangle_hits(V, T, cell=0.005, eps=1e-9):
    """Pairs (edge, triangle) where an edge of the triangulation crosses a triangle that
    shares no vertex with it. Candidates come from a uniform grid of cell buckets; the
    crossing test is Moller-Trumbore, vectorised. Two non-coplanar triangles intersect
    exactly when an edge of one crosses the other, so no hits means no self-intersection
    between non-adjacent triangles."""
    E = set()
    for t in T:
        for i in range(3):
            a, b = int(t[i]), int(t[(i + 1) % 3])
            E.add((min(a, b), max(a, b)))
    E = np.array(sorted(E))
    lo = V.min(axis=0)

    def cells(mins, maxs):
        c0 = np.floor((mins - lo) / cell).astype(int)
        c1 = np.floor((maxs - lo) / cell).astype(int)
        out = collections.defaultdict(list)
        for i in range(len(mins)):
            for x in range(c0[i, 0], c1[i, 0] + 1):
                for y in range(c0[i, 1], c1[i, 1] + 1):
                    for z in range(c0[i, 2], c1[i, 2] + 1):
                        out[(x, y, z)].append(i)
        return out

    tv = V[T]
    tri_cells = cells(tv.min(axis=1), tv.max(axis=1))
    ev = V[E]
    edge_cells = cells(ev.min(axis=1), ev.max(axis=1))
    pairs = set()
    for key, es in edge_cells.items():
        ts = tri_cells.get(key)
        if ts:
            for e in es:
                for t in ts:
                    pairs.add((e, t))
    pairs = np.array(sorted(pairs))
    pe, pt = pairs[:, 0], pairs[:, 1]
    shares = (E[pe][:, :, None] == T[pt][:, None, :]).any(axis=(1, 2))
    pe, pt = pe[~shares], pt[~shares]
    o = V[E[pe, 0]]
    d = V[E[pe, 1]] - o
    a, b, c = V[T[pt, 0]], V[T[pt, 1]], V[T[pt, 2]]
    e1, e2 = b - a, c - a
    p = np.cross(d, e2)
    det = (e1 * p).sum(1)
    ok = np.abs(det) > eps * np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1) \
        * np.linalg.norm(d, axis=1)
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = o - a
    u = (s * p).sum(1) * inv
    q = np.cross(s, e1)
    v = (d * q).sum(1) * inv
    t = (e2 * q).sum(1) * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= 0) & (t <= 1)
    return list(zip(E[pe[hit]].tolist(), T[pt[hit]].tolist()))


# ----------------------------------------------------------------------------------------
def test_builder_is_deterministic_and_committed_files_are_current(built, tmp_path):
    run_builder(tmp_path)
    for name in OUTPUTS:
        assert filecmp.cmp(os.path.join(built["dir"], name), os.path.join(tmp_path, name),
                           shallow=False), name + " differs between two runs"
        assert filecmp.cmp(os.path.join(built["dir"], name), os.path.join(TEMPLATES, name),
                           shallow=False), name + " in blend_templates/ is stale: rebuild it"


def test_counts_match_the_thesis_scale_and_the_json(built):
    V, F, T = built["V"], built["F"], built["T"]
    quads = sum(1 for f in F if len(f) == 4)
    tris = sum(1 for f in F if len(f) == 3)
    assert len(F) == quads + tris
    assert 6000 <= len(V) <= 6800          # thesis generic: 6420 vertices
    assert 12000 <= 2 * quads + tris <= 13200  # thesis generic: 12600 triangles
    assert quads >= 0.9 * len(F)           # quad dominant
    c = T["counts"]
    assert (c["vertices"], c["faces"], c["quads"], c["triangles"]) == (len(V), len(F), quads, tris)
    assert c["triangles_equivalent"] == 2 * quads + tris


def test_closed_manifold_except_the_neck_loop(built):
    V, F, T = built["V"], built["F"], built["T"]
    directed, undirected = edge_faces(F)
    assert max(directed.values()) == 1, "inconsistent orientation or non-manifold edge"
    counts = collections.Counter(undirected.values())
    assert set(counts) <= {1, 2}
    border = [e for e, n in undirected.items() if n == 1]
    loop = T["open_boundaries"]["neck"]
    assert len(border) == len(loop) > 0
    loop_edges = {(min(a, b), max(a, b)) for a, b in zip(loop, loop[1:] + loop[:1])}
    assert loop_edges == set(border), "the neck loop is not the only open boundary"
    ys = V[loop, 1]
    assert ys.max() - ys.min() < 1e-6 and ys.max() < V[:, 1].min() + 1e-6, \
        "the open boundary is not the flat neck base"
    for f in F:
        assert len(set(f)) == len(f), "face with a repeated vertex"
    used = {i for f in F for i in f}
    assert used == set(range(len(V))), "unreferenced vertices"
    # disc topology: V - E + F = 1, and one connected component
    assert len(V) - len(undirected) + len(F) == 1
    parent = list(range(len(V)))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for a, b in undirected:
        parent[find(a)] = find(b)
    assert len({find(i) for i in range(len(V))}) == 1


def test_orientation_is_outwards(built):
    V, F = built["V"], built["F"]
    tris = triangulate(F)
    a, b, c = V[tris[:, 0]], V[tris[:, 1]], V[tris[:, 2]]
    # the neck base is open: close it with a fan to measure the enclosed volume
    loop = built["T"]["open_boundaries"]["neck"]
    centre = V[loop].mean(axis=0)
    vol = (a * np.cross(b, c)).sum() / 6.0
    for i, j in zip(loop, loop[1:] + loop[:1]):
        vol += V[j] @ np.cross(V[i], centre) / 6.0
    # an adult head and neck: between 3 and 8 litres
    assert 0.003 < vol < 0.008, vol


def test_no_degenerate_faces(built):
    V, F = built["V"], built["F"]
    tris = triangulate(F)
    e1 = V[tris[:, 1]] - V[tris[:, 0]]
    e2 = V[tris[:, 2]] - V[tris[:, 0]]
    area = 0.5 * np.linalg.norm(np.cross(e1, e2), axis=1)
    assert area.min() > 1e-8, "triangle with an area under 0.01 mm^2"


def test_no_self_intersections(built):
    V, F = built["V"], built["F"]
    hits = segment_triangle_hits(V, triangulate(F))
    assert hits == [], "%d edge-triangle crossings, e.g. %s" % (len(hits), hits[:3])


def test_self_intersection_check_detects_a_fold(built):
    # the checker must be able to fail: push one vertex through the surface
    V = built["V"].copy()
    F = built["F"]
    T = built["T"]
    tip = next(f["vertex"] for f in T["feature_points"] if f["name"] == "nose_tip")
    V[tip, 2] -= 0.20  # through the head and out of the back
    assert segment_triangle_hits(V, triangulate(F)) != []


def test_mirror_symmetric_below_a_tenth_of_a_millimetre(built):
    V, T = built["V"], built["T"]
    mirror = np.array(T["vertex_mirror"])
    assert (mirror[mirror] == np.arange(len(V))).all()
    err = np.abs(V[mirror] * [-1.0, 1.0, 1.0] - V).max()
    assert err < 1e-4
    # independently of the map: every mirrored vertex has a vertex within 0.1 mm
    flipped = V * [-1.0, 1.0, 1.0]
    worst = 0.0
    for s in range(0, len(V), 500):
        d = ((flipped[s:s + 500, None, :] - V[None, :, :]) ** 2).sum(-1).min(axis=1)
        worst = max(worst, float(np.sqrt(d.max())))
    assert worst < 1e-4
    # faces map onto faces (reversed)
    faces = {tuple(sorted(f)) for f in built["F"]}
    for f in built["F"]:
        assert tuple(sorted(int(mirror[i]) for i in f)) in faces
    centre = np.abs(V[:, 0]) < 1e-12
    assert (mirror[centre] == np.nonzero(centre)[0]).all()


def test_template_header_and_groups(built):
    T, V = built["T"], built["V"]
    assert T["format"] == "head_recon.template" and T["version"] == 1 and T["units"] == "m"
    assert T["axes"]["up"] == "+y" and T["axes"]["front"] == "+z" and T["axes"]["left"] == "+x"
    groups = T["vertex_groups"]
    for name in ("face", "scalp", "ears", "neck", "upper_lip", "lower_lip", "eyelids",
                 "upper_eyelid_left", "upper_eyelid_right", "lower_eyelid_left",
                 "lower_eyelid_right", "eye_socket"):
        ids = groups[name]
        assert ids and ids == sorted(set(ids)), name
        assert 0 <= min(ids) and max(ids) < len(V)
    assert not set(groups["upper_lip"]) & set(groups["lower_lip"])
    lids = [set(groups[lid + "_eyelid_" + side]) for lid in ("upper", "lower")
            for side in ("left", "right")]
    assert set().union(*lids) == set(groups["eyelids"])
    assert sum(len(g) for g in lids) == len(groups["eyelids"]), "the lid groups overlap"
    assert set(groups["eyelids"]) <= set(groups["face"])
    assert (V[groups["upper_eyelid_left"] + groups["lower_eyelid_left"], 0] > 0).all()
    socket = set(groups["eye_socket"])
    for name in ("face", "scalp", "ears", "neck", "eyelids", "upper_lip", "lower_lip"):
        assert not socket & set(groups[name]), "eye_socket vertices in " + name
    covered = set(groups["face"]) | set(groups["scalp"]) | set(groups["ears"]) | \
        set(groups["neck"]) | socket
    assert covered == set(range(len(V)))
    ears = V[groups["ears"]]
    assert (np.abs(ears[:, 0]) > 0.06).all(), "ear vertices must stand off the side of the head"
    assert (V[groups["neck"], 1] < -0.05).all()
    assert (V[groups["scalp"], 1] > -0.08).all()


def test_feature_points(built):
    T, V = built["T"], built["V"]
    fps = T["feature_points"]
    assert len(fps) == 128 == T["counts"]["feature_points"]
    assert sum(f["key"] for f in fps) == 20
    names = [f["name"] for f in fps]
    assert len(set(names)) == 128
    assert len({f["vertex"] for f in fps}) == 128, "two feature points share a vertex"
    by = {f["name"]: f for f in fps}
    for required in ("eye_outer_corner_left", "eye_inner_corner_right", "nose_tip",
                     "nose_wing_left", "mouth_corner_right", "upper_lip_center",
                     "lower_lip_center", "chin", "jaw_angle_left", "brow_middle_right",
                     "forehead_center", "ear_top_left", "nasion"):
        assert by[required]["key"], required
    for f in fps:
        p = V[f["vertex"]]
        assert np.allclose(p, f["position"], atol=1e-6), f["name"]
        if f["name"].endswith("_left"):
            assert f["side"] == "left" and p[0] > 0.001, f["name"]
        elif f["name"].endswith("_right"):
            assert f["side"] == "right" and p[0] < -0.001, f["name"]
        else:
            assert f["side"] == "mid" and p[0] == 0.0, f["name"]
    mirror = T["vertex_mirror"]
    for f in fps:
        other = by[f["mirror"]]
        assert mirror[f["vertex"]] == other["vertex"], f["name"]
    pairs = T["mirror_pairs"]
    assert len(pairs) == sum(1 for n in names if n.endswith("_left"))
    for left, right in pairs:
        assert left.endswith("_left") and right == left[:-5] + "_right"
    # a few anatomical orderings that must hold on any believable head
    y = {n: V[by[n]["vertex"], 1] for n in names}
    z = {n: V[by[n]["vertex"], 2] for n in names}
    assert y["forehead_center"] > y["nasion"] > y["nose_tip"] > y["upper_lip_center"] \
        > y["lower_lip_center"] > y["chin"]
    assert z["nose_tip"] == max(z.values())
    assert y["inner_lip_upper_center"] - y["inner_lip_lower_center"] > 0.001, "lips not parted"
    assert 0.08 < V[by["eye_outer_corner_left"]["vertex"], 0] * 2 < 0.10  # ex-ex
    assert 0.028 < V[by["eye_inner_corner_left"]["vertex"], 0] * 2 < 0.036  # en-en
    assert 0.045 < V[by["mouth_corner_left"]["vertex"], 0] * 2 < 0.056  # ch-ch


def test_drivers_are_two_distinct_key_points_per_view(built):
    T = built["T"]
    by = {f["name"]: f for f in T["feature_points"]}
    for f in T["feature_points"]:
        if f["key"]:
            assert f["drivers"] is None
            continue
        for view, axes in (("front", [0, 1]), ("side", [2, 1])):
            a, b = f["drivers"][view]
            assert a != b and by[a]["key"] and by[b]["key"], (f["name"], view)
            pa = np.array(by[a]["position"])[axes]
            pb = np.array(by[b]["position"])[axes]
            assert np.linalg.norm(pa - pb) >= 0.015, (f["name"], view)  # eq. 3.2 solvable
            if view == "side":
                bad = "_right" if f["side"] != "right" else "_left"
                assert not a.endswith(bad) and not b.endswith(bad), (f["name"], a, b)


def test_registration_back_points_and_ibug(built):
    T, V = built["T"], built["V"]
    by = {f["name"]: f for f in T["feature_points"]}
    reg = T["registration_landmarks"]
    assert len(reg) == 9 == len(set(reg)) and all(r in by for r in reg)
    assert sum("eye" in r for r in reg) == 4 and sum("mouth" in r for r in reg) == 2
    back = T["back_of_head_points"]
    assert len(back) == 10
    fc = by["forehead_center"]["position"]
    ys = [V[b["vertex"], 1] for b in back]
    assert all(ys[i] > ys[i + 1] for i in range(9))
    for b in back:
        p = V[b["vertex"]]
        assert p[0] == fc[0] == 0.0 and p[2] < -0.05
        assert b["reference"] == "forehead_center"
    ibug = {f["ibug68"]: f for f in T["feature_points"] if f["ibug68"] is not None}
    assert sorted(ibug) == list(range(68))
    assert {int(k): v for k, v in T["ibug68"].items()} == {k: f["name"] for k, f in ibug.items()}
    for f in T["feature_points"]:
        assert f["ibug51"] == (f["ibug68"] is not None and f["ibug68"] >= 17)
    # subject's left is image right in iBUG: 36-41 are the right eye, 42-47 the left
    assert ibug[36]["name"] == "eye_outer_corner_right" and ibug[45]["name"] == "eye_outer_corner_left"
    assert ibug[48]["name"] == "mouth_corner_right" and ibug[54]["name"] == "mouth_corner_left"
    # every key point without an iBUG-51 equivalent can be estimated from ones that have one
    for f in T["feature_points"]:
        if f["key"] and not f["ibug51"]:
            src = f["estimate_from"]
            assert src and len(src) >= 3, f["name"]
            assert all(by[s]["key"] and by[s]["ibug51"] for s in src), f["name"]


def test_uvs_cover_every_corner_inside_the_unit_square(built):
    UV, F, FT = built["UV"], built["F"], built["FT"]
    assert len(FT) == len(F) and all(len(a) == len(b) for a, b in zip(F, FT))
    assert UV.min() >= 0.0 and UV.max() <= 1.0
    area = []
    for ft in FT:
        p = UV[ft]
        area.append(0.5 * sum(p[i, 0] * p[(i + 1) % len(p), 1] - p[(i + 1) % len(p), 0] * p[i, 1]
                              for i in range(len(p))))
    area = np.abs(np.array(area))
    assert area.min() > 0.0, "a face with a degenerate uv polygon"


# ----------------------------------------------------------------------------------------
# Lip contours, frames and regions (thesis 3.6.1-3.6.3)
def cylindrical(P):
    P = np.asarray(P, float)
    return np.column_stack([np.arctan2(P[:, 0], P[:, 2]), P[:, 1]])


def vertex_normals(V, F):
    N = np.zeros_like(V)
    for f in F:
        p = V[f]
        N[f] += sum(np.cross(p[i], p[(i + 1) % len(f)]) for i in range(len(f)))
    return N / np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-15)


def visible_from_front(V, tris, ids, eps=1e-6):
    """Mask of ids whose ray towards +z meets no triangle (xy containment, depth in front)."""
    a, b, c = V[tris[:, 0]], V[tris[:, 1]], V[tris[:, 2]]
    den = (b[:, 1] - c[:, 1]) * (a[:, 0] - c[:, 0]) + (c[:, 0] - b[:, 0]) * (a[:, 1] - c[:, 1])
    ok = np.abs(den) > 1e-18
    den = np.where(ok, den, 1.0)
    out = []
    for i in ids:
        p = V[i]
        l1 = ((b[:, 1] - c[:, 1]) * (p[0] - c[:, 0]) + (c[:, 0] - b[:, 0]) * (p[1] - c[:, 1])) / den
        l2 = ((c[:, 1] - a[:, 1]) * (p[0] - c[:, 0]) + (a[:, 0] - c[:, 0]) * (p[1] - c[:, 1])) / den
        l3 = 1.0 - l1 - l2
        inside = ok & (l1 >= 0) & (l2 >= 0) & (l3 >= 0)
        z = l1 * a[:, 2] + l2 * b[:, 2] + l3 * c[:, 2]
        out.append(not (inside & (z > p[2] + eps)).any())
    return np.array(out)


def point_in_polygon(uv, poly):
    """Crossing rule (a ray towards increasing u) for #P by 2 points in a #K by 2 polygon."""
    inside = np.zeros(len(uv), bool)
    u, v = uv[:, 0], uv[:, 1]
    for k in range(len(poly)):
        (pu, pv), (qu, qv) = poly[k], poly[k - 1]
        spans = (pv > v) != (qv > v)
        with np.errstate(divide="ignore", invalid="ignore"):
            cross = pu + (v - pv) * (qu - pu) / (qv - pv)
        inside ^= spans & (u < cross)
    return inside


def is_simple_polygon(uv):
    k = len(uv)
    if len({tuple(p) for p in np.round(uv, 12)}) != k:
        return False

    def orient(p, q, r):
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])

    for i in range(k):
        for j in range(k):
            if len({i, (i + 1) % k, j, (j + 1) % k}) < 4:
                continue  # the same or neighbouring edges
            a, b, c, d = uv[i], uv[(i + 1) % k], uv[j], uv[(j + 1) % k]
            if orient(a, b, c) * orient(a, b, d) <= 0 and orient(c, d, a) * orient(c, d, b) <= 0:
                return False
    return True


def signed_area(uv):
    return 0.5 * float((uv[:, 0] * np.roll(uv[:, 1], -1) - np.roll(uv[:, 0], -1) * uv[:, 1]).sum())


def lip_masks(T):
    """(upper, lower) mask vertex ids by the documented rule: upper = upper contour +
    upper frame, lower = reverse of (lower contour + lower frame)."""
    vertex = {f["name"]: f["vertex"] for f in T["feature_points"]}
    lc, fr = T["lip_contours"], T["lip_frames"]
    upper = lc["upper_lip"] + [vertex[n] for n in fr["upper"]]
    lower = (lc["lower_lip"] + [vertex[n] for n in fr["lower"]])[::-1]
    return upper, lower


def resolved_labels(V, T):
    """0 lower lip, 1 upper lip, 2 elsewhere: point-in-polygon (the lower mask first), then
    the boundary rule: frame points elsewhere, contour vertices their own lip."""
    upper, lower = lip_masks(T)
    uv = cylindrical(V)
    labels = np.full(len(V), 2)
    labels[point_in_polygon(uv, cylindrical(V[upper]))] = 1
    labels[point_in_polygon(uv, cylindrical(V[lower]))] = 0
    vertex = {f["name"]: f["vertex"] for f in T["feature_points"]}
    labels[[vertex[n] for k in ("upper", "lower") for n in T["lip_frames"][k]]] = 2
    labels[T["lip_contours"]["upper_lip"]] = 1
    labels[T["lip_contours"]["lower_lip"]] = 0
    return labels


def test_lip_contours_have_15_symmetric_front_visible_vertices_per_lip(built):
    V, T = built["V"], built["T"]
    lc = T["lip_contours"]
    mirror = T["vertex_mirror"]
    groups = T["vertex_groups"]
    tris = triangulate(built["F"])
    for name in ("upper_lip", "lower_lip"):
        ids = lc[name]
        assert len(ids) >= 15, (name, len(ids))
        assert len(set(ids)) == len(ids)
        assert (np.diff(V[ids, 0]) > 0).all(), name + " not sorted by x"
        assert [mirror[i] for i in ids] == ids[::-1], name + " not mirror symmetric"
        assert set(ids) <= set(groups[name]), name
        assert visible_from_front(V, tris, ids).all(), name + " vertex hidden from the front"
    # the upper contour lies above the lower one: the lips are parted along the whole slit
    assert V[lc["upper_lip"], 1].min() > V[lc["lower_lip"], 1].max()


def test_lip_window_is_the_box_of_its_four_cheek_and_jaw_points(built):
    V, T = built["V"], built["T"]
    lc = T["lip_contours"]
    by = {f["name"]: f for f in T["feature_points"]}
    names = lc["window_from"]
    assert len(names) == 4 == len(set(names)) and all(n in by for n in names)
    assert all(n.startswith(("cheek", "jaw")) for n in names)
    uv = cylindrical([V[by[n]["vertex"]] for n in names])
    w = lc["window"]
    assert np.allclose([w["u_min"], w["u_max"], w["v_min"], w["v_max"]],
                       [uv[:, 0].min(), uv[:, 0].max(), uv[:, 1].min(), uv[:, 1].max()],
                       atol=1e-7)
    # the window encloses the mouth: both corners and every contour vertex
    inner = lc["upper_lip"] + lc["lower_lip"] + [by["mouth_corner_left"]["vertex"],
                                                 by["mouth_corner_right"]["vertex"]]
    cuv = cylindrical(V[inner])
    assert (cuv[:, 0] > w["u_min"]).all() and (cuv[:, 0] < w["u_max"]).all()
    assert (cuv[:, 1] > w["v_min"]).all() and (cuv[:, 1] < w["v_max"]).all()


def test_lip_contours_are_the_native_detection_on_the_written_mesh(built):
    native = native_module()
    V, T = built["V"], built["T"]
    F = np.array([f + [-1] * (4 - len(f)) for f in built["F"]], dtype=np.int32)
    found = native.find_lip_contours(V, F, native.LipContourOptions(**T["lip_contours"]["window"]))
    assert list(found.upper) == T["lip_contours"]["upper_lip"]
    assert list(found.lower) == T["lip_contours"]["lower_lip"]


def test_lip_masks_are_simple_counter_clockwise_polygons(built):
    V, T = built["V"], built["T"]
    names = {f["name"] for f in T["feature_points"]}
    fr = T["lip_frames"]
    for key in ("upper", "lower"):
        assert len(fr[key]) >= 3 and all(n in names for n in fr[key]), key
        assert fr[key][0] == "mouth_corner_left" and fr[key][-1] == "mouth_corner_right"
    for mask in lip_masks(T):
        uv = cylindrical(V[mask])
        assert is_simple_polygon(uv)
        assert signed_area(uv) > 0.0, "mask not counter-clockwise seen from the front"
    # the upper frame passes above the upper contour, the lower one below the lower contour
    by = {f["name"]: f for f in T["feature_points"]}
    lc = T["lip_contours"]
    assert min(V[by[n]["vertex"], 1] for n in fr["upper"][1:-1]) > V[lc["upper_lip"], 1].max()
    assert max(V[by[n]["vertex"], 1] for n in fr["lower"][1:-1]) < V[lc["lower_lip"], 1].min()


def test_polygon_checks_can_fail():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    assert is_simple_polygon(square) and signed_area(square) == 1.0
    bowtie = square[[0, 2, 1, 3]]
    assert not is_simple_polygon(bowtie)
    assert signed_area(square[::-1]) < 0.0
    pts = np.array([[0.5, 0.5], [1.5, 0.5], [-0.5, 0.5], [0.5, -0.1]])
    assert point_in_polygon(pts, square).tolist() == [True, False, False, False]


def test_lip_masks_label_the_lip_groups_front_vertices(built):
    V, T = built["V"], built["T"]
    groups = T["vertex_groups"]
    labels = resolved_labels(V, T)
    stored = np.full(len(V), 2)
    stored[T["lip_regions"]["upper_lip"]] = 1
    stored[T["lip_regions"]["lower_lip"]] = 0
    assert (labels == stored).all(), "lip_regions differ from the masks' labels"
    mirror = np.array(T["vertex_mirror"])
    assert (labels[mirror] == labels).all(), "lip regions not mirror symmetric"
    # the front view of each lip: visible towards +z, facing forwards, not a frame point,
    # not the inside of the mouth seen through the slit
    vertex = {f["name"]: f["vertex"] for f in T["feature_points"]}
    frame = {vertex[n] for k in ("upper", "lower") for n in T["lip_frames"][k]}
    lc = T["lip_contours"]
    slit = lc["upper_lip"] + [vertex["mouth_corner_left"]] + lc["lower_lip"][::-1] + \
        [vertex["mouth_corner_right"]]
    in_slit = point_in_polygon(cylindrical(V), cylindrical(V[slit]))
    in_slit[lc["upper_lip"] + lc["lower_lip"]] = False
    N = vertex_normals(V, built["F"])
    tris = triangulate(built["F"])
    for name, label in (("upper_lip", 1), ("lower_lip", 0)):
        group = np.array(groups[name])
        cand = [i for i in group if N[i, 2] > 0.0 and i not in frame and not in_slit[i]]
        front = np.array(cand)[visible_from_front(V, tris, cand)]
        assert len(front) >= 40, (name, len(front))
        assert (labels[front] == label).mean() >= 0.95, name
        assert not (labels[front] == 1 - label).any(), name + " vertices labelled as the other lip"
        # nothing far away: every labelled vertex is within 15 mm of its lip group
        lab = np.nonzero(labels == label)[0]
        reach = np.sqrt(((V[lab, None, :] - V[None, group, :]) ** 2).sum(-1).min(axis=1))
        assert reach.max() < 0.015, (name, reach.max())
    # the inner lip feature points fall in their own lip
    by = {f["name"]: f for f in T["feature_points"]}
    for f in T["feature_points"]:
        if f["name"].startswith("inner_lip_upper"):
            assert labels[f["vertex"]] == 1, f["name"]
        if f["name"].startswith("inner_lip_lower"):
            assert labels[f["vertex"]] == 0, f["name"]
    assert labels[by["nose_tip"]["vertex"]] == 2 and labels[by["chin"]["vertex"]] == 2


# ----------------------------------------------------------------------------------------
# Eyelids: an open slit between separate lids, closed behind by the eye socket
def lid_faces(F, ids):
    ids = set(ids)
    return [f for f in F if ids & set(f)]


def test_lid_margins_are_open_symmetric_and_almond_shaped(built):
    V, T, F = built["V"], built["T"], built["F"]
    by = {f["name"]: f for f in T["feature_points"]}
    mirror = T["vertex_mirror"]
    groups = T["vertex_groups"]
    margins = T["lid_margins"]
    assert set(margins) == {"left", "right"}
    for side, sign in (("left", 1.0), ("right", -1.0)):
        upper, lower = margins[side]["upper_lid"], margins[side]["lower_lid"]
        assert len(upper) == len(lower) == 7
        for ids in (upper, lower):
            assert (np.diff(V[ids, 0]) > 0).all(), "margin not sorted by x"
            assert (np.sign(V[ids, 0]) == sign).all()
        assert set(upper) <= set(groups["upper_eyelid_" + side])
        assert set(lower) <= set(groups["lower_eyelid_" + side])
        # paired by x, the upper margin is above the lower one: the slit is open throughout
        assert np.abs(V[upper, 0] - V[lower, 0]).max() < 0.0005
        gap = V[upper, 1] - V[lower, 1]
        assert gap.min() > 0.003
        # an adult's palpebral fissure: 28-30 mm from canthus to canthus, 9-11 mm high
        inner = V[by["eye_inner_corner_" + side]["vertex"]]
        outer = V[by["eye_outer_corner_" + side]["vertex"]]
        assert 0.028 <= np.linalg.norm(outer - inner) <= 0.030
        assert 0.009 <= gap.max() <= 0.011
        # an almond: the canthi on the canthal line, the margins curving away from it
        assert abs(inner[1] - outer[1]) < 0.001
        assert (V[upper, 1] > max(inner[1], outer[1])).all()
        assert (V[lower, 1] < min(inner[1], outer[1])).all()
        # the iBUG-68 lid points lie on their margins, a third of the way from either
        # canthus (each margin's third and fifth of 7 vertices, counted from the inner one),
        # and no other feature point does: a point derived from the key points alone would
        # hold the margin where the generic has it, against the landmarks of a closed eye
        inward = upper if side == "left" else upper[::-1]
        assert [by[n + "_" + side]["vertex"] for n in ("upper_lid_inner", "upper_lid_outer")] == \
            [inward[2], inward[4]]
        inward = lower if side == "left" else lower[::-1]
        assert [by[n + "_" + side]["vertex"] for n in ("lower_lid_inner", "lower_lid_outer")] == \
            [inward[2], inward[4]]
        on_margin = [f["name"] for f in T["feature_points"] if f["vertex"] in upper + lower]
        assert sorted(on_margin) == sorted(n + "_" + side for n in (
            "upper_lid_inner", "upper_lid_outer", "lower_lid_inner", "lower_lid_outer"))
        # the lower lid's crease lies below its margin
        crease = V[[by["lower_lid_crease%s_%s" % (k, side)]["vertex"]
                    for k in ("_inner", "", "_outer")]]
        assert (crease[:, 1] < V[lower, 1].min() - 0.003).all()
    for lid in ("upper_lid", "lower_lid"):
        assert [mirror[i] for i in margins["left"][lid]] == margins["right"][lid][::-1]
    ibug = {f["ibug68"]: f["name"] for f in T["feature_points"] if f["ibug68"] is not None}
    assert [ibug[i] for i in (42, 43, 44, 45, 46, 47)] == [
        "eye_inner_corner_left", "upper_lid_inner_left", "upper_lid_outer_left",
        "eye_outer_corner_left", "lower_lid_outer_left", "lower_lid_inner_left"]


def test_each_slit_is_closed_behind_by_the_eye_socket(built):
    V, T, F = built["V"], built["T"], built["F"]
    by = {f["name"]: f for f in T["feature_points"]}
    socket = set(T["vertex_groups"]["eye_socket"])
    lid = set(T["vertex_groups"]["eyelids"])
    for side in ("left", "right"):
        m = T["lid_margins"][side]
        # inner canthus, upper margin, outer canthus, lower margin (margins sorted by x)
        inward = 1 if side == "left" else -1
        loop = [by["eye_inner_corner_" + side]["vertex"]] + m["upper_lid"][::inward] + \
            [by["eye_outer_corner_" + side]["vertex"]] + m["lower_lid"][::-inward]
        # every edge of the slit loop has one lid face on one side and one socket face on
        # the other: the lids are separate surfaces and the socket closes the slit
        for a, b in zip(loop, loop[1:] + loop[:1]):
            faces = [f for f in F if a in f and b in f]
            assert len(faces) == 2, (side, a, b)
            kinds = sorted(bool(socket & set(f)) for f in faces)
            assert kinds == [False, True], (side, a, b)
        # the socket lies behind the slit: inside the opening seen from the front, behind
        # both lid margins (each taken from canthus to canthus, at the vertex's x)
        ids = [i for i in socket if np.sign(V[i, 0]) == (1 if side == "left" else -1)]
        assert len(ids) == 41
        xs, ys = V[loop, 0], V[loop, 1]
        assert V[ids, 0].min() >= xs.min() - 1e-9 and V[ids, 0].max() <= xs.max() + 1e-9
        assert V[ids, 1].min() >= ys.min() - 0.0005 and V[ids, 1].max() <= ys.max() + 0.0005
        corners = [by[n + "_" + side]["vertex"] for n in ("eye_inner_corner", "eye_outer_corner")]
        for margin in ("upper_lid", "lower_lid"):
            line = sorted(corners + m[margin], key=lambda i: V[i, 0])
            margin_z = np.interp(V[ids, 0], V[line, 0], V[line, 2])
            assert (V[ids, 2] < margin_z - 0.0002).all(), "socket vertex not behind " + margin
    # the socket is reached only through the slits: its faces touch no other vertex
    for f in lid_faces(F, socket):
        assert set(f) <= socket | lid, f


def test_the_slits_are_open_from_the_front(built):
    # a ray from the front through the middle of each slit meets the socket, not a lid
    V, T, F = built["V"], built["T"], built["F"]
    tris = triangulate(F)
    socket = set(T["vertex_groups"]["eye_socket"])
    on_socket = np.array([bool(socket & set(t)) for t in tris.tolist()])
    for side in ("left", "right"):
        m = T["lid_margins"][side]
        mid = 0.5 * (V[m["upper_lid"][3]] + V[m["lower_lid"][3]])
        a, b, c = V[tris[:, 0]], V[tris[:, 1]], V[tris[:, 2]]
        # 2D containment of (x, y) and the depth of the hit
        d = (b[:, 1] - c[:, 1]) * (a[:, 0] - c[:, 0]) + (c[:, 0] - b[:, 0]) * (a[:, 1] - c[:, 1])
        ok = np.abs(d) > 1e-18
        d = np.where(ok, d, 1.0)
        px, py = mid[0] - c[:, 0], mid[1] - c[:, 1]
        l1 = ((b[:, 1] - c[:, 1]) * px + (c[:, 0] - b[:, 0]) * py) / d
        l2 = ((c[:, 1] - a[:, 1]) * px + (a[:, 0] - c[:, 0]) * py) / d
        inside = ok & (l1 >= 0) & (l2 >= 0) & (1 - l1 - l2 >= 0)
        z = l1 * a[:, 2] + l2 * b[:, 2] + (1 - l1 - l2) * c[:, 2]
        front = np.argmax(np.where(inside, z, -np.inf))
        assert inside[front] and on_socket[front], side


def test_lid_regions_are_the_lid_groups_without_the_canthal_row(built):
    V, T = built["V"], built["T"]
    groups = T["vertex_groups"]
    regions = T["lid_regions"]
    mirror = np.array(T["vertex_mirror"])
    by = {f["name"]: f for f in T["feature_points"]}
    assert set(regions) == {"left", "right"}
    for side in ("left", "right"):
        upper, lower = set(regions[side]["upper_lid"]), set(regions[side]["lower_lid"])
        assert lower == set(groups["lower_eyelid_" + side])
        assert upper <= set(groups["upper_eyelid_" + side])
        assert set(T["lid_margins"][side]["upper_lid"]) <= upper
        left_out = set(groups["upper_eyelid_" + side]) - upper
        corners = {by[n + "_" + side]["vertex"] for n in ("eye_inner_corner", "eye_outer_corner")}
        assert corners <= left_out
        assert np.abs(V[sorted(left_out), 1] - V[sorted(corners), 1].mean()).max() < 0.002, \
            "only the canthal row is left to neither lid"
        assert not upper & lower
        lips = set(T["lip_regions"]["upper_lip"]) | set(T["lip_regions"]["lower_lip"])
        assert not (upper | lower) & lips
    for lid in ("upper_lid", "lower_lid"):
        assert sorted(mirror[regions["left"][lid]].tolist()) == sorted(regions["right"][lid])
