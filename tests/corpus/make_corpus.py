"""The bad-input corpus: hostile and mistaken files and command lines, generated (no binary
files are kept in the repository), each with the exit code and the message fragment the
head-recon command must give.

    python3 tests/corpus/make_corpus.py OUT_DIR      # writes the files and OUT_DIR/cases.json

make_corpus(out_dir) returns the cases; run_corpus.py runs them through the CLI and the
Python module. A case is a dict:
    category  the reader or stage it attacks ("ply", "obj", "landmarks", "fit", ...)
    name      unique, short
    cli       argv after "head-recon" ({dir} is the corpus folder, {template} the template)
    code      expected exit code: 0 accepted, 2 bad input
    message   a fragment the one-line error (code 2) or stdout (code 0) must hold
    names     a path the error must name ("" when the error is about an option)
    module    [function, path] for the Python module (load_mesh, surface: load_mesh and
              ScanSurface, load_landmarks, load_template, check_landmarks), or None when
              the check is the fit's alone
"""

import json
import os
import struct
import sys

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TEMPLATE_DIR = os.path.join(REPO, "blend_templates")
TEMPLATE_JSON = os.path.join(TEMPLATE_DIR, "generic_head.json")
TEMPLATE_OBJ = os.path.join(TEMPLATE_DIR, "generic_head.obj")

XYZ = "property float x\nproperty float y\nproperty float z\n"
FACE = "property list uchar int vertex_indices\n"
TRIANGLE = "0 0 0\n1 0 0\n0 1 0\n"


def ply(fmt, header, body=b""):
    text = "ply\nformat " + fmt + " 1.0\n" + header + "end_header\n"
    return text.encode() + (body if isinstance(body, bytes) else body.encode())


def floats(values, endian="<"):
    return b"".join(struct.pack(endian + "f", v) for v in values)


def face_bytes(indices, endian="<"):
    return struct.pack(endian + "B", len(indices)) + b"".join(struct.pack(endian + "i", i) for i in indices)


def binary_stl(triangles, declared=None):
    out = b"head_recon corpus".ljust(80, b" ")
    out += struct.pack("<I", len(triangles) if declared is None else declared)
    for tri in triangles:
        out += struct.pack("<3f", 0, 0, 1)
        for p in tri:
            out += struct.pack("<3f", *p)
        out += b"\0\0"
    return out


def npy(shape, dtype="<f8", values=None, magic=b"\x93NUMPY", fortran=False):
    header = "{'descr': '%s', 'fortran_order': %s, 'shape': %s, }" % (dtype, fortran, shape)
    header = header.ljust(117) + "\n"
    count = 1
    for s in shape:
        count *= s
    data = values if values is not None else b"\0" * (count * int(dtype[-1]))
    return magic + b"\x01\x00" + struct.pack("<H", len(header)) + header.encode() + data


def template_points():
    with open(TEMPLATE_JSON) as f:
        t = json.load(f)
    points = {p["name"]: p["position"] for p in t["feature_points"]}
    key = {p["name"]: p["position"] for p in t["feature_points"] if p["key"]}
    ibug = [points[t["ibug68"][str(i)]] for i in range(68)]
    return t, key, ibug


def landmark_json(points, units="m"):
    return json.dumps({"format": "head_recon.landmarks", "version": 1, "units": units, "points": points})


def make_cases(out_dir):
    os.makedirs(out_dir, exist_ok=True)
    cases = []

    def add(category, name, files, cli, code, message, names="", module=None):
        for file_name, content in files.items():
            path = os.path.join(out_dir, file_name)
            if content is None:
                os.makedirs(path, exist_ok=True)
                continue
            with open(path, "wb") as f:
                f.write(content.encode() if isinstance(content, str) else content)
        cases.append({"category": category, "name": name, "cli": cli, "code": code, "message": message,
                      "names": names, "module": module})

    def mesh_case(category, name, file_name, content, message, code=2, command="info"):
        path = "{dir}/" + file_name
        argv = ["distance", "{dir}/good.obj", path] if command == "distance" else [command, path]
        add(category, name, {file_name: content}, argv, code, message,
            names=path if code == 2 else "", module=["surface" if command == "distance" else "load_mesh", path])

    # --- PLY ---------------------------------------------------------------------------------
    big = "9223372036854775807"
    for fmt, body in (("ascii", TRIANGLE), ("binary_little_endian", floats([0] * 9)),
                      ("binary_big_endian", floats([0] * 9, ">"))):
        short = fmt.split("_")[1] if "_" in fmt else fmt
        vertex = "element vertex 3\n" + XYZ
        mesh_case("ply", "count-2^63-no-props-" + short, "huge_np_%s.ply" % short,
                  ply(fmt, vertex + "element junk " + big + "\n", body), big + " 'junk' elements")
        mesh_case("ply", "count-2^63-props-" + short, "huge_p_%s.ply" % short,
                  ply(fmt, vertex + "element junk " + big + "\nproperty uchar a\n", body), big + " 'junk' elements")
        mesh_case("ply", "vertex-count-2^63-" + short, "huge_v_%s.ply" % short,
                  ply(fmt, "element vertex " + big + "\n" + XYZ, body), "too many vertices")
        mesh_case("ply", "face-count-2^62-" + short, "huge_f_%s.ply" % short,
                  ply(fmt, vertex + "element face 4611686018427387904\n" + FACE, body),
                  "file ends before the 4611686018427387904 faces")
        mesh_case("ply", "vertex-count-beyond-data-" + short, "short_v_%s.ply" % short,
                  ply(fmt, "element vertex 1000000\n" + XYZ, body), "file ends before the 1000000 vertices")
        mesh_case("ply", "propertyless-element-" + short, "noprops_%s.ply" % short,
                  ply(fmt, vertex + "element junk 5\n", body), "5 'junk' elements with no properties")
    tri = floats([0, 0, 0, 1, 0, 0, 0, 1, 0])
    bin_header = "element vertex 3\n" + XYZ + "element face %d\n" + FACE
    mesh_case("ply", "binary-fewer-faces-declared", "fewer_faces.ply",
              ply("binary_little_endian", bin_header % 1, tri + face_bytes([0, 1, 2]) * 2),
              "13 bytes follow the last element")
    mesh_case("ply", "binary-face-0-with-faces", "face0_data.ply",
              ply("binary_little_endian", bin_header % 0, tri + face_bytes([0, 1, 2])),
              "13 bytes follow the last element")
    mesh_case("ply", "binary-trailing-garbage", "trailing.ply",
              ply("binary_little_endian", bin_header % 1, tri + face_bytes([0, 1, 2]) + b"\n"),
              "1 bytes follow the last element")
    mesh_case("ply", "ascii-trailing-face", "ascii_trailing.ply",
              ply("ascii", "element vertex 3\n" + XYZ + "element face 1\n" + FACE, TRIANGLE + "3 0 1 2\n3 0 2 1\n"),
              "follows the last element")
    mesh_case("ply", "face-0-point-cloud-accepted", "face0_cloud.ply",
              ply("binary_little_endian", bin_header % 0, tri), "point cloud", code=0)
    mesh_case("ply", "ascii-trailing-blank-lines-accepted", "ascii_blank.ply",
              ply("ascii", "element vertex 3\n" + XYZ, TRIANGLE + "\n\n  \n"), "point cloud", code=0)
    mesh_case("ply", "two-format-lines", "two_formats.ply",
              b"ply\nformat ascii 1.0\nformat binary_little_endian 1.0\nelement vertex 3\n" + XYZ.encode()
              + b"end_header\n" + TRIANGLE.encode(), "a second format line")
    mesh_case("ply", "version-2", "version2.ply",
              b"ply\nformat ascii 2.0\nelement vertex 3\n" + XYZ.encode() + b"end_header\n" + TRIANGLE.encode(),
              "unsupported PLY version")
    mesh_case("ply", "two-vertex-elements", "two_vertex.ply",
              ply("ascii", ("element vertex 3\n" + XYZ) * 2, TRIANGLE * 2), "a second 'vertex' element")
    mesh_case("ply", "two-face-elements", "two_face.ply",
              ply("ascii", "element vertex 3\n" + XYZ + ("element face 0\n" + FACE) * 2, TRIANGLE),
              "a second 'face' element")
    mesh_case("ply", "duplicate-property", "dup_prop.ply",
              ply("ascii", "element vertex 3\n" + XYZ + "property float x\n", TRIANGLE), "two properties named 'x'")
    mesh_case("ply", "no-end-header", "no_end.ply", b"ply\nformat ascii 1.0\nelement vertex 3\n" + XYZ.encode(),
              "no end_header")
    mesh_case("ply", "no-format", "no_format.ply", b"ply\nelement vertex 3\n" + XYZ.encode() + b"end_header\n",
              "no format line")
    mesh_case("ply", "unknown-format", "bad_format.ply",
              b"ply\nformat binary_middle_endian 1.0\nelement vertex 3\n" + XYZ.encode() + b"end_header\n",
              "unknown PLY format")
    mesh_case("ply", "not-ply", "not.ply", b"PLY\nformat ascii 1.0\n", "not a PLY file")
    mesh_case("ply", "empty", "empty.ply", b"", "empty input")
    mesh_case("ply", "property-before-element", "prop_first.ply",
              b"ply\nformat ascii 1.0\nproperty float x\nend_header\n", "property before any element")
    mesh_case("ply", "unknown-type", "bad_type.ply",
              ply("ascii", "element vertex 3\nproperty float128 x\n", TRIANGLE), "unknown property type")
    mesh_case("ply", "float-list-count", "float_count.ply",
              ply("ascii", "element vertex 3\n" + XYZ + "element face 1\nproperty list float int vertex_indices\n",
                  TRIANGLE + "3 0 1 2\n"), "list length type must be an integer type")
    mesh_case("ply", "float-face-indices", "float_indices.ply",
              ply("ascii", "element vertex 3\n" + XYZ + "element face 1\nproperty list uchar float vertex_indices\n",
                  TRIANGLE + "3 0 1 2\n"), "integer type")
    mesh_case("ply", "no-x", "no_x.ply", ply("ascii", "element vertex 3\nproperty float y\nproperty float z\n",
                                             "0 0\n1 0\n0 1\n"), "no 'x' property")
    mesh_case("ply", "x-is-list", "x_list.ply",
              ply("ascii", "element vertex 1\nproperty list uchar float x\nproperty float y\nproperty float z\n",
                  "1 0 0 0\n"), "'x' is a list")
    mesh_case("ply", "index-out-of-range", "index_range.ply",
              ply("ascii", "element vertex 3\n" + XYZ + "element face 1\n" + FACE, TRIANGLE + "3 0 1 7\n"),
              "refers to vertex 7")
    mesh_case("ply", "negative-index", "index_negative.ply",
              ply("ascii", "element vertex 3\n" + XYZ + "element face 1\n" + FACE, TRIANGLE + "3 0 1 -1\n"),
              "refers to vertex -1")
    mesh_case("ply", "two-corner-face", "two_corners.ply",
              ply("ascii", "element vertex 3\n" + XYZ + "element face 1\n" + FACE, TRIANGLE + "2 0 1\n"),
              "has 2 corners")
    mesh_case("ply", "nan-coordinate", "nan.ply", ply("ascii", "element vertex 3\n" + XYZ, "0 0 0\nnan 0 0\n0 1 0\n"),
              "non-finite coordinate")
    mesh_case("ply", "inf-coordinate", "inf.ply", ply("ascii", "element vertex 3\n" + XYZ, "0 0 0\n1e999 0 0\n0 1 0\n"),
              "non-finite coordinate")
    mesh_case("ply", "huge-coordinate", "huge.ply",
              ply("binary_little_endian", "element vertex 3\nproperty double x\nproperty double y\nproperty double z\n",
                  struct.pack("<9d", 0, 0, 0, 1e308, 0, 0, 0, 1, 0)), "beyond +-1e+15")
    mesh_case("ply", "float-max-coordinate", "fmax.ply",
              ply("binary_little_endian", "element vertex 3\n" + XYZ, floats([0, 0, 0, 3.4e38, 0, 0, 0, 1, 0])),
              "beyond +-1e+15")
    mesh_case("ply", "binary-nan", "bin_nan.ply",
              ply("binary_little_endian", "element vertex 3\n" + XYZ, floats([0, 0, 0, float("nan"), 0, 0, 0, 1, 0])),
              "non-finite coordinate")
    mesh_case("ply", "truncated-binary", "truncated.ply",
              ply("binary_little_endian", bin_header % 2, tri + face_bytes([0, 1, 2]) + b"\x03\0\0"),
              "file ends after 1 of 2 faces")
    mesh_case("ply", "negative-count", "neg_count.ply", ply("ascii", "element vertex -3\n" + XYZ), "negative element count")
    mesh_case("ply", "malformed-count", "bad_count.ply", ply("ascii", "element vertex 3x\n" + XYZ), "malformed integer")
    mesh_case("ply", "element-without-count", "no_count.ply", ply("ascii", "element vertex\n" + XYZ),
              "element line must be")
    mesh_case("ply", "binary-bytes-in-header", "bytes_header.ply",
              b"ply\nformat ascii 1.0\n\x01\xfe\x1b[2J garbage\nend_header\n", "\\x01\\xfe\\x1b[2J")
    mesh_case("ply", "malformed-ascii-number", "bad_number.ply",
              ply("ascii", "element vertex 3\n" + XYZ, "0 0 0\n1 0 zero\n0 1 0\n"), "malformed number 'zero'")
    mesh_case("ply", "huge-list-count", "huge_list.ply",
              ply("binary_little_endian", "element vertex 3\n" + XYZ + "element face 1\nproperty list uint int vertex_indices\n",
                  tri + struct.pack("<I", 0xFFFFFFFF) + struct.pack("<3i", 0, 1, 2)), "file ends after 0 of 1 faces")
    mesh_case("ply", "zero-extent-distance", "one_point.ply",
              ply("ascii", "element vertex 3\n" + XYZ + "element face 1\n" + FACE, "1 1 1\n1 1 1\n1 1 1\n3 0 1 2\n"),
              "zero extent", command="distance")

    # --- OBJ ---------------------------------------------------------------------------------
    vs = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"
    mesh_case("obj", "bom-accepted", "bom.obj", b"\xef\xbb\xbf" + (vs + "f 1 2 3\n").encode(), "faces               1",
              code=0)
    mesh_case("obj", "uppercase-V", "upper_v.obj", vs + "V 9 9 9\nf 1 2 3\n", "line 4: unknown statement 'V'")
    mesh_case("obj", "unknown-word", "vertex_word.obj", vs + "vertex 1 2 3\n", "line 4: unknown statement 'vertex'")
    mesh_case("obj", "free-form-surface", "surf.obj", vs + "cstype bspline\nsurf 0 1 0 1 1 2 3\n",
              "free-form geometry")
    mesh_case("obj", "ignorable-statements-accepted", "ignorable.obj",
              "# c\nmtllib a.mtl\no head\ng face\ns 1\nusemtl skin\n" + vs + "vn 0 0 1\nvt 0 0\nvp 0.5\nl 1 2\np 3\n"
              "f 1 2 3\ns off\n", "faces               1", code=0)
    mesh_case("obj", "index-zero", "index0.obj", vs + "f 0 1 2\n", "OBJ indices start at 1")
    mesh_case("obj", "index-beyond", "index_beyond.obj", vs + "f 1 2 4\n", "refers to vertex 4")
    mesh_case("obj", "relative-too-far", "relative.obj", vs + "f -1 -2 -4\n", "only 3 precede it")
    mesh_case("obj", "index-too-large", "index_large.obj", vs + "f 1 2 99999999999\n", "too large")
    mesh_case("obj", "index-letters", "index_letters.obj", vs + "f 1 2 x\n", "malformed integer 'x'")
    mesh_case("obj", "two-corners", "two_corners.obj", vs + "f 1 2\n", "has 2 corners")
    mesh_case("obj", "nan", "nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", "non-finite coordinate")
    mesh_case("obj", "inf", "inf.obj", "v 0 0 0\nv inf 0 0\nv 0 1 0\nf 1 2 3\n", "non-finite coordinate")
    mesh_case("obj", "overflowing-number", "overflow.obj", "v 0 0 0\nv 1e400 0 0\nv 0 1 0\nf 1 2 3\n",
              "non-finite coordinate")
    mesh_case("obj", "huge-coordinate", "huge.obj", "v 0 0 0\nv 1e308 0 0\nv 0 1 0\nf 1 2 3\n", "beyond +-1e+15")
    mesh_case("obj", "huge-coordinate-distance", "huge_d.obj", "v 0 0 0\nv 1e308 0 0\nv 0 1 0\nf 1 2 3\n",
              "beyond +-1e+15", command="distance")
    mesh_case("obj", "malformed-number", "bad_number.obj", "v 0 0 0\nv 1.0.0 0 0\n", "malformed number '1.0.0'")
    mesh_case("obj", "two-values", "two_values.obj", "v 0 0\n", "vertex has 2 values")
    mesh_case("obj", "normal-two-values", "vn2.obj", vs + "vn 0 1\n", "normal has 2 values")
    mesh_case("obj", "vt-four-values", "vt4.obj", vs + "vt 0 0 0 0\n", "texture coordinate has 4 values")
    mesh_case("obj", "vn-nan", "vn_nan.obj", vs + "vn nan 0 1\n", "normal is not finite")
    mesh_case("obj", "binary-garbage", "garbage.obj", b"\x7fELF\x02\x01\x01\x00\x00\x00\x00\xff\xfe\n",
              "unknown statement '\\x7fELF\\x02\\x01\\x01")
    mesh_case("obj", "empty", "empty.obj", "", "empty input")
    mesh_case("obj", "comments-only", "comments.obj", "# nothing\n# here\n", "empty input")
    mesh_case("obj", "blank", "blank.obj", "\n  \n\t\n", "empty input")
    mesh_case("obj", "faces-no-vertices", "faces_only.obj", "f 1 2 3\n", "no vertices")
    mesh_case("obj", "all-at-one-point", "one_point.obj", "v 1 1 1\nv 1 1 1\nv 1 1 1\nf 1 2 3\n", "zero extent",
              command="distance")
    mesh_case("obj", "all-collinear", "collinear.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 3 2 1\n", "zero area",
              command="distance")
    mesh_case("obj", "nul-bytes", "nul.obj", b"v 0 0 0\x00\nv 1 0 0\n", "\\x00")
    mesh_case("obj", "uv-index-beyond", "uv_beyond.obj", vs + "vt 0 0\nf 1/1 2/2 3/1\n", "texture coordinate 2")

    # --- STL ---------------------------------------------------------------------------------
    t1 = [((0, 0, 0), (1, 0, 0), (0, 1, 0))]
    mesh_case("stl", "empty", "empty.stl", b"", "no triangles")
    mesh_case("stl", "count-mismatch", "count.stl", binary_stl(t1, declared=1000), "header says 1000 triangles")
    mesh_case("stl", "count-2^32-1", "count_max.stl", binary_stl(t1, declared=0xFFFFFFFF), "truncated?")
    mesh_case("stl", "truncated-binary", "truncated.stl", binary_stl(t1 * 4)[:-20], "truncated?")
    mesh_case("stl", "ascii-malformed", "bad.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0\n", "line 4")
    mesh_case("stl", "ascii-nan", "nan.stl",
              "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex nan 0 0\nvertex 0 1 0\nendloop\n"
              "endfacet\nendsolid x\n", "non-finite")
    mesh_case("stl", "binary-nan", "bin_nan.stl", binary_stl([((0, 0, 0), (float("nan"), 0, 0), (0, 1, 0))]),
              "non-finite")
    mesh_case("stl", "binary-huge", "bin_huge.stl", binary_stl([((0, 0, 0), (3e38, 0, 0), (0, 1, 0))]),
              "beyond +-1e+15")
    mesh_case("stl", "white-space", "blank.stl", "   \n", "not an STL file")
    mesh_case("stl", "ascii-truncated", "ascii_trunc.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n",
              "truncated")
    mesh_case("stl", "degenerate-distance", "degenerate.stl", binary_stl([((0, 0, 0), (0, 0, 0), (0, 0, 0))] * 5),
              "zero extent", command="distance")
    mesh_case("stl", "valid-accepted", "valid.stl", binary_stl(t1), "faces               1", code=0)

    # --- OFF ---------------------------------------------------------------------------------
    mesh_case("off", "not-off", "not.off", "OFX\n3 1 0\n", "not an OFF file")
    mesh_case("off", "huge-vertex-count", "huge_v.off", "OFF\n9223372036854775807 1 0\n0 0 0\n", "too many vertices")
    mesh_case("off", "vertex-count-beyond-data", "short.off", "OFF\n4 1 0\n0 0 0\n1 0 0\n", "file ends after 2 of 4")
    mesh_case("off", "huge-face-count", "huge_f.off", "OFF\n3 4611686018427387904 0\n" + TRIANGLE, "faces")
    mesh_case("off", "negative-count", "neg.off", "OFF\n-3 1 0\n", "negative vertex or face count")
    mesh_case("off", "binary-off", "binary.off", "OFF BINARY\n", "binary OFF is not supported")
    mesh_case("off", "nan", "nan.off", "OFF\n3 1 0\n0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n", "non-finite coordinate")
    mesh_case("off", "huge-coordinate", "huge.off", "OFF\n3 1 0\n0 0 0\n1e300 0 0\n0 1 0\n3 0 1 2\n", "beyond")
    mesh_case("off", "index-out-of-range", "index.off", "OFF\n3 1 0\n" + TRIANGLE + "3 0 1 5\n", "5")
    mesh_case("off", "missing-counts", "no_counts.off", "OFF\n", "empty input")
    mesh_case("off", "unsupported-variant", "variant.off", "ZOFF\n3 1 0\n", "unsupported OFF variant")
    mesh_case("off", "bom-accepted", "bom.off", b"\xef\xbb\xbfOFF\n3 1 0\n" + TRIANGLE.encode() + b"3 0 1 2\n",
              "faces               1", code=0)

    # --- XYZ ---------------------------------------------------------------------------------
    mesh_case("xyz", "empty", "empty.xyz", "", "empty input")
    mesh_case("xyz", "two-columns", "two.xyz", "0 0\n1 1\n", "line 1: 2 values")
    mesh_case("xyz", "mixed-columns", "mixed.xyz", "0 0 0\n1 1 1 0 0 1\n", "but line 1 has 3")
    mesh_case("xyz", "nan", "nan.xyz", "0 0 0\nnan 0 0\n", "non-finite")
    mesh_case("xyz", "huge", "huge.xyz", "0 0 0\n1e300 0 0\n", "beyond")
    mesh_case("xyz", "malformed", "bad.xyz", "0 0 0\n1 x 0\n", "malformed number 'x'")
    mesh_case("xyz", "binary", "binary.xyz", b"\x00\x01 \x02\x03 \xff\xfe\n", "malformed number '\\x00\\x01'")
    mesh_case("xyz", "one-point-distance", "one_point.xyz", "1 1 1\n1 1 1\n", "zero extent", command="distance")
    mesh_case("xyz", "bom-accepted", "bom.xyz", b"\xef\xbb\xbf0 0 0\n1 0 0\n", "point cloud", code=0)

    # --- paths and extensions ----------------------------------------------------------------
    add("path", "missing-file", {}, ["info", "{dir}/missing.obj"], 2, "cannot open file", "{dir}/missing.obj",
        ["load_mesh", "{dir}/missing.obj"])
    add("path", "folder-as-mesh", {"folder.obj": None}, ["info", "{dir}/folder.obj"], 2, "it is a directory",
        "{dir}/folder.obj", ["load_mesh", "{dir}/folder.obj"])
    add("path", "unknown-extension", {"mesh.foo": "v 0 0 0\n"}, ["info", "{dir}/mesh.foo"], 2,
        "unsupported extension '.foo'", "{dir}/mesh.foo", ["load_mesh", "{dir}/mesh.foo"])
    add("path", "no-extension", {"mesh": "v 0 0 0\n"}, ["info", "{dir}/mesh"], 2, "no file extension", "{dir}/mesh",
        ["load_mesh", "{dir}/mesh"])
    add("path", "uppercase-extension-accepted", {"upper.OBJ": vs + "f 1 2 3\n"}, ["info", "{dir}/upper.OBJ"], 0,
        "faces               1", "", ["load_mesh", "{dir}/upper.OBJ"])

    # --- outputs -----------------------------------------------------------------------------
    good = "{dir}/good.obj"
    add("output", "subdivide-out-is-folder", {"good.obj": vs + "v 1 1 0\nf 1 2 4 3\n", "out_folder.obj": None},
        ["subdivide", good, "{dir}/out_folder.obj"], 2, "the path is a folder", "{dir}/out_folder.obj")
    add("output", "subdivide-out-missing-folder", {}, ["subdivide", good, "{dir}/none/out.obj"], 2, "does not exist",
        "{dir}/none/out.obj")
    add("output", "report-is-folder", {"report_folder.json": None}, ["info", good, "--report", "{dir}/report_folder.json"],
        2, "the path is a folder", "{dir}/report_folder.json")
    add("output", "report-missing-folder", {}, ["info", good, "--report", "{dir}/none/r.json"], 2, "does not exist",
        "{dir}/none/r.json")
    add("output", "out-is-dev-null", {}, ["subdivide", good, "/dev/null"], 2, "", "/dev/null")
    add("output", "out-unknown-extension", {}, ["subdivide", good, "{dir}/out.foo"], 2, "unsupported extension",
        "{dir}/out.foo")
    add("output", "stl-point-cloud", {"cloud.xyz": "0 0 0\n1 0 0\n0 1 0\n"}, ["subdivide", "{dir}/cloud.xyz",
                                                                               "{dir}/cloud_out.stl"], 2, "", "")
    add("output", "register-out-is-folder", {}, ["register", "--source", good, "--target", good, "--pairs",
                                                 "{dir}/pairs.json", "--out", "{dir}/out_folder.obj"], 2,
        "the path is a folder", "{dir}/out_folder.obj")
    add("output", "fit-out-is-folder", {}, ["fit", "--scan", good, "--landmarks", "{dir}/lm_good.json", "--out",
                                            "{dir}/out_folder.obj"], 2, "the path is a folder", "{dir}/out_folder.obj")
    add("output", "fit-out-missing-folder", {}, ["fit", "--scan", good, "--landmarks", "{dir}/lm_good.json", "--out",
                                                 "{dir}/none/out.obj"], 2, "does not exist", "{dir}/none/out.obj")
    add("output", "fit-report-is-folder", {}, ["fit", "--scan", good, "--landmarks", "{dir}/lm_good.json", "--out",
                                               "{dir}/fit_out.obj", "--report", "{dir}/report_folder.json"], 2,
        "the path is a folder", "{dir}/report_folder.json")

    # --- options -----------------------------------------------------------------------------
    add("options", "unknown-command", {}, ["frobnicate"], 2, "unknown command")
    add("options", "unknown-option", {}, ["info", good, "--bogus"], 2, "unknown option --bogus")
    add("options", "missing-value", {}, ["info", good, "--report"], 2, "needs a value")
    add("options", "distance-samples-negative", {}, ["distance", good, good, "--samples", "-5"], 2, "--samples")
    add("options", "distance-samples-text", {}, ["distance", good, good, "--samples", "many"], 2, "--samples")
    add("options", "distance-seed-too-large", {}, ["distance", good, good, "--seed", "99999999999"], 2, "--seed")
    add("options", "distance-two-clouds", {}, ["distance", "{dir}/cloud.xyz", "{dir}/cloud.xyz"], 2,
        "both are point clouds")
    add("options", "subdivide-levels-text", {}, ["subdivide", good, "{dir}/o.obj", "--levels", "two"], 2, "--levels")
    add("options", "subdivide-levels-huge", {}, ["subdivide", good, "{dir}/o.obj", "--levels", "99"], 2, "levels")
    add("options", "fit-subdiv-9", {}, ["fit", "--scan", good, "--landmarks", "{dir}/lm_good.json", "--out",
                                        "{dir}/o.obj", "--subdiv", "9"], 2, "subdivision levels must be 0 to 3")
    add("options", "fit-mode-bogus", {}, ["fit", "--scan", good, "--landmarks", "{dir}/lm_good.json", "--out",
                                          "{dir}/o.obj", "--mode", "sideways"], 2, "--mode must be")
    add("options", "fit-keep-generic-empty", {}, ["fit", "--scan", good, "--landmarks", "{dir}/lm_good.json", "--out",
                                                  "{dir}/o.obj", "--keep-generic", ","], 2, "--keep-generic needs")
    add("options", "fit-missing-out", {}, ["fit", "--scan", good, "--landmarks", "{dir}/lm_good.json"], 2,
        "missing option --out")
    add("options", "decimate-triangles-text", {}, ["decimate", good, "{dir}/o.obj", "--triangles", "many"], 2,
        "--triangles must be a whole number")
    add("options", "decimate-triangles-few", {}, ["decimate", good, "{dir}/o.obj", "--triangles", "5"], 2,
        "at least 100 triangles", good)
    add("options", "decimate-point-cloud", {}, ["decimate", "{dir}/cloud.xyz", "{dir}/o.obj", "--triangles", "1000"], 2,
        "a point cloud has no triangles", "{dir}/cloud.xyz")
    add("options", "register-pairs-missing", {}, ["register", "--source", good, "--target", good, "--pairs",
                                                  "{dir}/no_pairs.json", "--out", "{dir}/o.obj"], 2, "cannot open")
    add("options", "register-pairs-collinear",
        {"pairs.json": json.dumps({"source": [[0, 0, 0], [1, 0, 0], [2, 0, 0]], "target": [[0, 0, 0], [1, 0, 0], [2, 0, 0]]})},
        ["register", "--source", good, "--target", good, "--pairs", "{dir}/pairs.json", "--out", "{dir}/o.obj"], 2,
        "{dir}/pairs.json")
    add("options", "register-pairs-two", {"pairs2.json": json.dumps({"source": [[0, 0, 0], [1, 0, 0]],
                                                                      "target": [[0, 0, 0], [1, 0, 0]]})},
        ["register", "--source", good, "--target", good, "--pairs", "{dir}/pairs2.json", "--out", "{dir}/o.obj"], 2,
        "at least 3")
    add("options", "register-pairs-malformed", {"pairs_bad.json": b"{\"source\": [\x01\xff"},
        ["register", "--source", good, "--target", good, "--pairs", "{dir}/pairs_bad.json", "--out", "{dir}/o.obj"], 2,
        "malformed JSON")

    # --- landmarks ---------------------------------------------------------------------------
    t, key, ibug = template_points()
    scan = TEMPLATE_OBJ

    def lm_case(name, file_name, content, message, names=True, module=True):
        path = "{dir}/" + file_name
        add("landmarks", name, {file_name: content},
            ["fit", "--scan", scan, "--landmarks", path, "--out", "{dir}/fit_out.obj"], 2, message,
            path if names else "", ["check_landmarks", path] if module else None)

    add("landmarks", "good-accepted", {"lm_good.json": landmark_json(key)}, [], 0, "", "",
        ["check_landmarks", "{dir}/lm_good.json"])
    mirrored = {n: [-p[0], p[1], p[2]] for n, p in key.items()}
    lm_case("mirrored-key-points", "lm_mirrored.json", landmark_json(mirrored), "the landmarks are mirrored")
    lm_case("mirrored-ibug68", "lm_mirrored68.json", json.dumps([[-p[0], p[1], p[2]] for p in ibug]),
            "the landmarks are mirrored")
    swapped = {}
    for n, p in key.items():
        other = n.replace("_left", "_TMP").replace("_right", "_left").replace("_TMP", "_right")
        swapped[other] = p
    lm_case("left-right-names-swapped", "lm_swapped.json", landmark_json(swapped), "the landmarks are mirrored")
    near = dict(key)
    near["nasion"] = [key["nose_tip"][0] + 1e-6, key["nose_tip"][1], key["nose_tip"][2]]
    lm_case("nasion-1um-from-nose-tip", "lm_near.json", landmark_json(near), "misplaced or duplicated")
    same = dict(key)
    same["nasion"] = key["nose_tip"]
    lm_case("two-at-one-point", "lm_same.json", landmark_json(same), "at the same position")
    scrambled = [ibug[(i + 7) % 68] for i in range(68)]
    lm_case("ibug-order-shifted", "lm_shifted.json", json.dumps(scrambled), "")
    reversed_rows = list(reversed(ibug))
    lm_case("ibug-order-reversed", "lm_reversed.json", json.dumps(reversed_rows), "")
    closed = [list(p) for p in ibug]
    for a, b in ((61, 67), (62, 66), (63, 65), (37, 41), (38, 40), (43, 47), (44, 46)):
        mid = [(closed[a][k] + closed[b][k]) / 2 for k in range(3)]
        closed[a] = closed[b] = mid
    add("landmarks", "closed-mouth-shut-eyes-accepted", {"lm_closed.json": json.dumps(closed)}, [], 0, "", "",
        ["check_landmarks", "{dir}/lm_closed.json"])
    one_point = {n: [0.1, 0.1, 0.1] for n in key}
    lm_case("all-at-one-point", "lm_one.json", landmark_json(one_point), "at the same position")
    lm_case("folder-json", "lm_folder.json", None, "it is a directory")
    lm_case("folder-npy", "lm_folder.npy", None, "it is a directory")
    lm_case("folder-csv", "lm_folder.csv", None, "it is a directory")
    lm_case("missing", "lm_missing_dummy.txt", "", "no landmarks")
    add("landmarks", "missing-file", {}, ["fit", "--scan", scan, "--landmarks", "{dir}/absent.json", "--out",
                                          "{dir}/fit_out.obj"], 2, "cannot open", "{dir}/absent.json",
        ["check_landmarks", "{dir}/absent.json"])
    lm_case("bad-extension", "lm.pts", "1 2 3\n", "unsupported landmark file extension")
    lm_case("malformed-json", "lm_bad.json", "{\"format\": ", "malformed JSON")
    lm_case("json-raw-bytes", "lm_bytes.json", b"[[0, 0, \x01\xff]]", "malformed JSON")
    lm_case("2d-points", "lm_2d.json", json.dumps([[p[0], p[1]] for p in ibug]), "2D")
    lm_case("nan-json", "lm_nan.json", "[[NaN, 0, 0]]", "malformed JSON")
    lm_case("67-rows", "lm_67.json", json.dumps(ibug[:67]), "67")
    lm_case("duplicate-key", "lm_dup.json", '{"format": "head_recon.landmarks", "version": 1, "units": "m", '
            '"points": {"nose_tip": [0, 0, 0], "nose_tip": [1, 1, 1]}}', "appears twice")
    lm_case("unknown-name", "lm_unknown.json", landmark_json({"nose_tipp": [0, 0, 0]}), "nose_tipp")
    lm_case("wrong-version", "lm_version.json", json.dumps({"format": "head_recon.landmarks", "version": 7,
                                                            "points": {}}), "version")
    lm_case("null-coordinate", "lm_null.json", json.dumps([[None, 0, 0]] * 68), "null")
    lm_case("npy-bad-magic", "lm_magic.npy", npy((68, 3), magic=b"\x93NUMPX"), "")
    lm_case("npy-wrong-shape", "lm_shape.npy", npy((68, 2)), "")
    lm_case("npy-float16", "lm_f16.npy", npy((68, 3), dtype="<f2"), "")
    lm_case("npy-big-endian", "lm_be.npy", npy((68, 3), dtype=">f8"), "")
    lm_case("npy-truncated", "lm_trunc.npy", npy((68, 3))[:-100], "")
    lm_case("npy-huge-shape", "lm_hshape.npy", npy((9223372036854775807, 3), values=b""), "")
    lm_case("npy-mirrored", "lm_mirrored.npy",
            npy((68, 3), values=b"".join(struct.pack("<3d", -p[0], p[1], p[2]) for p in ibug)),
            "the landmarks are mirrored")
    lm_case("csv-fields", "lm_fields.csv", "1,2\n", "fields")
    lm_case("csv-not-numbers", "lm_words.csv", "x,y,z\n1,2,3\na,b,c\n", "not numbers")
    lm_case("csv-mirrored", "lm_mirrored.csv", "".join("%r,%r,%r\n" % (-p[0], p[1], p[2]) for p in ibug),
            "the landmarks are mirrored")
    lm_case("csv-unknown-label", "lm_label.csv", "nose_tipp, 0, 0, 0\n", "nose_tipp")
    lm_case("csv-ibug-index-99", "lm_index.csv", "99, 0, 0, 0\n", "99")
    lm_case("csv-binary", "lm_binary.csv", b"\x00\x01\x02,\xff\xfe,\x80\n", "")
    lm_case("ljson-no-groups", "lm_empty.ljson", "{}", "")
    lm_case("ljson-2d", "lm_2d.ljson", json.dumps({"version": 2, "landmarks": {"points": [[0, 0]] * 68}}), "")
    units_mm = {n: [1000 * c for c in p] for n, p in key.items()}
    lm_case("units-say-m-but-mm", "lm_units.json", landmark_json(units_mm, "m"), "units", module=False)
    lm_case("units-unknown", "lm_units_bad.json", landmark_json(key, "furlongs"), "furlongs", module=False)
    few = {n: key[n] for n in ("nose_tip", "chin")}
    lm_case("two-landmarks", "lm_two.json", landmark_json(few), "", module=False)
    noisy_far = dict(key)
    noisy_far["chin"] = [key["chin"][0] + 0.08, key["chin"][1] + 0.08, key["chin"][2]]
    noisy_far["forehead_center"] = [key["forehead_center"][0] - 0.08, key["forehead_center"][1] - 0.1,
                                    key["forehead_center"][2]]
    lm_case("two-far-off", "lm_far.json", landmark_json(noisy_far), "do not match the template's layout")

    # --- fit preconditions on the scan --------------------------------------------------------
    def fit_scan_case(name, file_name, content, message):
        path = "{dir}/" + file_name
        add("fit", name, {file_name: content},
            ["fit", "--scan", path, "--landmarks", "{dir}/lm_good.json", "--out", "{dir}/fit_out.obj"], 2, message, path)

    fit_scan_case("scan-one-point", "scan_point.obj", "v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\n", "zero extent")
    fit_scan_case("scan-collinear", "scan_line.obj", "v 0 0 0\nv 0.1 0 0\nv 0.2 0 0\nf 1 2 3\n", "zero area")
    fit_scan_case("scan-huge", "scan_huge.obj", "v 0 0 0\nv 1e308 0 0\nv 0 1 0\nf 1 2 3\n", "beyond")
    fit_scan_case("scan-tiny", "scan_tiny.obj", "v 0 0 0\nv 1e-9 0 0\nv 0 1e-9 0\nf 1 2 3\n", "")
    fit_scan_case("scan-far-away", "scan_far.obj", "v 1e9 0 0\nv 1.0000001e9 0 0\nv 1e9 0.1 0\nf 1 2 3\n", "")
    fit_scan_case("scan-two-points", "scan_two.xyz", "0 0 0\n0.1 0 0\n", "")
    fit_scan_case("scan-bom-garbage", "scan_garbage.obj", b"\xef\xbb\xbf\xef\xbb\xbfv 0 0 0\n", "unknown statement")
    fit_scan_case("scan-empty", "scan_empty.ply", b"", "empty input")
    fit_scan_case("scan-2^63", "scan_hang.ply",
                  ply("binary_little_endian", "element vertex 3\n" + XYZ + "element junk " + big + "\n", floats([0] * 9)),
                  big)

    # --- template ------------------------------------------------------------------------------
    with open(TEMPLATE_JSON) as f:
        template = json.load(f)

    def template_case(name, folder, json_text, message, mesh=True):
        files = {folder: None}
        if json_text is not None:
            files[folder + "/generic_head.json"] = json_text
        add("template", name, files, ["fit", "--scan", good, "--landmarks", "{dir}/lm_good.json", "--out",
                                      "{dir}/fit_out.obj", "--template", "{dir}/" + folder], 2, message,
            "{dir}/" + folder, ["load_template", "{dir}/" + folder])
        if mesh and json_text is not None:
            with open(os.path.join(out_dir, folder, template.get("mesh", "generic_head.obj")), "w") as f:
                f.write(open(TEMPLATE_OBJ).read())

    template_case("missing-folder-json", "tpl_empty", None, "cannot open")
    template_case("malformed-json", "tpl_bad", "{\"format\": ", "malformed JSON")
    template_case("not-object", "tpl_list", "[]", "")
    template_case("raw-bytes", "tpl_bytes", b"{\x01\xff}", "malformed JSON")
    for field in ("feature_points", "mesh", "registration_landmarks"):
        broken = dict(template)
        del broken[field]
        template_case("no-" + field, "tpl_no_" + field, json.dumps(broken), field)
    wrong_type = dict(template)
    wrong_type["feature_points"] = "many"
    template_case("feature-points-string", "tpl_fp_string", json.dumps(wrong_type), "feature_points")
    bad_vertex = json.loads(json.dumps(template))
    bad_vertex["feature_points"][0]["vertex"] = 10 ** 9
    template_case("vertex-out-of-range", "tpl_vertex", json.dumps(bad_vertex), "")
    bad_mirror = json.loads(json.dumps(template))
    bad_mirror["feature_points"][0]["mirror"] = "nobody"
    template_case("mirror-unknown", "tpl_mirror", json.dumps(bad_mirror), "nobody")
    template_case("mesh-missing", "tpl_no_mesh_file", json.dumps(template), "cannot open", mesh=False)
    duplicate = json.loads(json.dumps(template))
    duplicate["feature_points"][1]["name"] = duplicate["feature_points"][0]["name"]
    template_case("duplicate-point-names", "tpl_dup", json.dumps(duplicate), "")
    control_name = dict(template)
    control_name["mesh"] = "generic\x7f\x1b[31mhead.obj"  # once echoed raw by the mesh reader
    template_case("mesh-name-control-bytes", "tpl_mesh_name", json.dumps(control_name), "field 'mesh'", mesh=False)
    huge_mesh = "tpl_huge_mesh"
    template_case("mesh-huge-coordinate", huge_mesh, json.dumps(template), "beyond", mesh=False)
    with open(os.path.join(out_dir, huge_mesh, template.get("mesh", "generic_head.obj")), "w") as f:
        f.write(open(TEMPLATE_OBJ).read().replace("\nv ", "\nv 1e300 ", 1))

    with open(os.path.join(out_dir, "cases.json"), "w") as f:
        json.dump(cases, f, indent=1)
    return cases


if __name__ == "__main__":
    out = sys.argv[1] if len(sys.argv) > 1 else "corpus_out"
    print("%d cases in %s" % (len(make_cases(out)), out))
