#include "head_recon/io.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include "head_recon/exceptions.h"
#include "helpers/meshes.h"

using namespace head_recon;

namespace {

// Message of the InvalidInput thrown by `body`; fails the test if none is thrown.
template <class Body>
std::string invalid_input_message(Body body) {
  try {
    body();
  } catch (const InvalidInput& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected InvalidInput, got another exception: " << e.what();
    return {};
  }
  ADD_FAILURE() << "expected InvalidInput, nothing was thrown";
  return {};
}

// Same shape and the same entries (Eigen's == needs equal shapes).
template <class A, class B>
::testing::AssertionResult same(const A& a, const B& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) {
    return ::testing::AssertionFailure() << "shapes differ: " << a.rows() << "x" << a.cols()
                                         << " vs " << b.rows() << "x" << b.cols();
  }
  if (!(a == b)) return ::testing::AssertionFailure() << "entries differ";
  return ::testing::AssertionSuccess();
}

std::string file_name(const std::string& path) {
  return std::filesystem::path(path).filename().string();
}

// Loads `text` saved under `suffix` and returns the error message (the test fails if it loads).
std::string load_error(const std::string& suffix, const std::string& text,
                       std::string* path_out = nullptr) {
  const std::string path = test::write_text(suffix, text);
  if (path_out) *path_out = path;
  return invalid_input_message([&] { load_mesh(path); });
}

#define EXPECT_CONTAINS(haystack, needle) \
  EXPECT_NE(std::string(haystack).find(needle), std::string::npos) << "message: " << (haystack)

template <typename T>
void put_big_endian(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  const std::uint16_t one = 1;
  unsigned char first = 0;
  std::memcpy(&first, &one, 1);
  if (first == 1) std::reverse(bytes, bytes + sizeof(T));
  out.append(bytes, sizeof(T));
}

template <typename T>
void put_little_endian(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  const std::uint16_t one = 1;
  unsigned char first = 0;
  std::memcpy(&first, &one, 1);
  if (first != 1) std::reverse(bytes, bytes + sizeof(T));
  out.append(bytes, sizeof(T));
}

// A quad grid with irrational-looking coordinates (so text precision matters), unit
// normals, colours and per-corner UVs.
Mesh decorated_grid() {
  Mesh m = test::make_grid(3, 2, true);
  m.V.col(2) = (m.V.col(0).array() * 7.1).sin() / 3.0;
  m.V.col(0) *= M_PI;
  const Eigen::MatrixXd directions = Eigen::MatrixXd::Random(m.V.rows(), 3);
  m.N = directions.rowwise().normalized();
  m.C = (Eigen::MatrixXd::Random(m.V.rows(), 3).array() + 1.0) / 2.0;
  return m;
}

Mesh round_trip(const Mesh& mesh, const std::string& suffix, const SaveOptions& options = {}) {
  const std::string path = test::temp_path(suffix);
  save_mesh(path, mesh, options);
  return load_mesh(path);
}

}  // namespace

TEST(Io, ObjRoundTripIsExactWithQuadsUvsNormalsAndColours) {
  const Mesh m = decorated_grid();
  const Mesh r = round_trip(m, ".obj");
  EXPECT_TRUE(same(r.V, m.V));
  EXPECT_TRUE(same(r.F, m.F));
  ASSERT_EQ(r.F.cols(), 4);
  EXPECT_TRUE(same(r.N, m.N));
  EXPECT_TRUE(same(r.C, m.C));
  EXPECT_TRUE(same(r.UV, m.UV));
  EXPECT_TRUE(same(r.FUV, m.FUV));
}

TEST(Io, PlyRoundTripsBinaryAndAscii) {
  const Mesh m = decorated_grid();
  for (bool binary : {true, false}) {
    SaveOptions options;
    options.binary = binary;
    const Mesh r = round_trip(m, ".ply", options);
    EXPECT_TRUE(same(r.V, m.V)) << "binary " << binary;
    EXPECT_TRUE(same(r.F, m.F)) << "binary " << binary;
    EXPECT_TRUE(same(r.N, m.N)) << "binary " << binary;
    ASSERT_EQ(r.C.rows(), m.C.rows());
    // Colours are stored as 8-bit channels.
    EXPECT_LE((r.C - m.C).cwiseAbs().maxCoeff(), 0.5 / 255.0 + 1e-12) << "binary " << binary;
  }
}

TEST(Io, PlySinglePrecisionStoresFloats) {
  const Mesh m = test::make_icosphere(2);
  SaveOptions options;
  options.single_precision = true;
  const std::string path = test::temp_path(".ply");
  save_mesh(path, m, options);
  // 3 floats a vertex, 1 + 3 * 4 bytes a triangle, after the header.
  const auto size = std::filesystem::file_size(path);
  const Mesh r = load_mesh(path);
  EXPECT_TRUE(same(r.F, m.F));
  EXPECT_TRUE(same(r.V, m.V.cast<float>().cast<double>()));
  EXPECT_GT(size, static_cast<std::uintmax_t>(m.V.rows() * 12 + m.F.rows() * 13));
  EXPECT_LT(size, static_cast<std::uintmax_t>(m.V.rows() * 12 + m.F.rows() * 13 + 400));
}

TEST(Io, OffRoundTripKeepsQuadsNormalsAndColours) {
  Mesh m = decorated_grid();
  m.C.row(0) << 1.0, 0.0, 1.0;  // whole-number colours must still read back as floats
  const Mesh r = round_trip(m, ".off");
  EXPECT_TRUE(same(r.V, m.V));
  EXPECT_TRUE(same(r.F, m.F));
  EXPECT_TRUE(same(r.N, m.N));
  EXPECT_TRUE(same(r.C, m.C));
}

TEST(Io, StlRoundTripMergesCornersBackIntoTheOriginalVertices) {
  const Mesh m = test::make_icosphere(2);
  const std::string path = test::temp_path(".stl");
  save_mesh(path, m);
  EXPECT_EQ(std::filesystem::file_size(path), static_cast<std::uintmax_t>(84 + 50 * m.F.rows()));
  const Mesh r = load_mesh(path);
  ASSERT_EQ(r.V.rows(), m.V.rows());
  ASSERT_EQ(r.F.rows(), m.F.rows());
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(r.V.row(r.F(f, k)), m.V.row(m.F(f, k)).cast<float>().cast<double>());
    }
  }
  LoadOptions unmerged;
  unmerged.merge_stl_vertices = false;
  EXPECT_EQ(load_mesh(path, unmerged).V.rows(), 3 * m.F.rows());
}

TEST(Io, StlSplitsQuadsIntoTriangles) {
  const Mesh r = round_trip(test::make_cube_quads(), ".stl");
  EXPECT_EQ(r.V.rows(), 8);
  EXPECT_EQ(r.F.rows(), 12);
  EXPECT_EQ(r.F.cols(), 3);
}

TEST(Io, AsciiStlWithSharedEdgeIsIndexed) {  // -0 and 0 are the same position
  const std::string text =
      "solid square\n"
      "  facet normal 0 0 1\n    outer loop\n      vertex 0 0 0\n      vertex 1 0 0\n"
      "      vertex 1 1 0\n    endloop\n  endfacet\n"
      "  facet normal 0 0 1\n    outer loop\n      vertex -0 0 0\n      vertex 1 1 0\n"
      "      vertex 0 1 0\n    endloop\n  endfacet\n"
      "endsolid square\n";
  const Mesh m = load_mesh(test::write_text(".stl", text));
  ASSERT_EQ(m.V.rows(), 4);
  ASSERT_EQ(m.F.rows(), 2);
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(0, 1, 2));
  EXPECT_EQ(m.F.row(1), Eigen::RowVector3i(0, 2, 3));
  EXPECT_EQ(m.V.row(3), Eigen::RowVector3d(0, 1, 0));
}

TEST(Io, XyzRoundTripWithAndWithoutNormals) {
  Mesh cloud = decorated_grid();
  cloud.F.resize(0, 3);
  cloud.UV.resize(0, 2);
  cloud.FUV.resize(0, 3);
  cloud.C.resize(0, 3);
  const Mesh r = round_trip(cloud, ".xyz");
  EXPECT_TRUE(r.is_point_cloud());
  EXPECT_EQ(r.F.rows(), 0);
  EXPECT_EQ(r.F.cols(), 3);
  EXPECT_TRUE(same(r.V, cloud.V));
  EXPECT_TRUE(same(r.N, cloud.N));
  cloud.N.resize(0, 3);
  const Mesh bare = round_trip(cloud, ".xyz");
  EXPECT_TRUE(same(bare.V, cloud.V));
  EXPECT_FALSE(bare.has_normals());
}

TEST(Io, XyzColumnsAndComments) {
  const Mesh colours =
      load_mesh(test::write_text(".xyz", "# scan\n0 0 0 255 0 0\n1,2,3,0,255,51\n"));
  ASSERT_EQ(colours.V.rows(), 2);
  EXPECT_FALSE(colours.has_normals());
  EXPECT_EQ(colours.C.row(1), Eigen::RowVector3d(0, 1, 0.2));
  EXPECT_EQ(colours.V.row(1), Eigen::RowVector3d(1, 2, 3));
  const Mesh both = load_mesh(test::write_text(".xyz", "0 0 0 0 0 1 0.5 0.5 0.5\n"));
  EXPECT_EQ(both.N.row(0), Eigen::RowVector3d(0, 0, 1));
  EXPECT_EQ(both.C.row(0), Eigen::RowVector3d(0.5, 0.5, 0.5));
}

TEST(Io, PointCloudsFromObjAndPly) {
  const Mesh obj = load_mesh(test::write_text(".obj", "v 0 0 0\nv 1 0 0\nvn 0 0 1\nvn 0 1 0\n"));
  EXPECT_TRUE(obj.is_point_cloud());
  EXPECT_EQ(obj.V.rows(), 2);
  EXPECT_EQ(obj.N.row(1), Eigen::RowVector3d(0, 1, 0));

  Mesh cloud;
  cloud.V = Eigen::MatrixXd::Random(50, 3);
  cloud.F.resize(0, 3);
  for (bool binary : {true, false}) {
    SaveOptions options;
    options.binary = binary;
    const std::string path = test::temp_path(".ply");
    save_mesh(path, cloud, options);
    std::ifstream in(path, std::ios::binary);
    const std::string content((std::istreambuf_iterator<char>(in)),
                              std::istreambuf_iterator<char>());
    EXPECT_EQ(content.find("element face"), std::string::npos);
    const Mesh r = load_mesh(path);
    EXPECT_TRUE(r.is_point_cloud());
    EXPECT_TRUE(same(r.V, cloud.V));
  }
}

TEST(Io, ObjIndexFormsNegativeIndicesAndPolygons) {
  const std::string text =
      "# comment\no pentagon\n"
      "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 1 1 0 0 0 1\nv 0.5 1.5 0 1 1 1\nv 0 1 0 0 0 0\n"
      "vt 0 0\nvt 1 0\nvt 1 1\nvt 0.5 1.5\nvt 0 1\n"
      "vn 0 0 1\n"
      "f -5/-5/-1 -4/-4/-1 -3/-3/-1 -2/-2/-1 -1/-1/-1\n";
  const Mesh m = load_mesh(test::write_text(".obj", text));
  ASSERT_EQ(m.F.rows(), 3);  // pentagon fan
  ASSERT_EQ(m.F.cols(), 3);
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(0, 1, 2));
  EXPECT_EQ(m.F.row(2), Eigen::RowVector3i(0, 3, 4));
  EXPECT_TRUE(same(m.FUV, m.F));
  ASSERT_TRUE(m.has_normals());
  EXPECT_EQ(m.N.row(4), Eigen::RowVector3d(0, 0, 1));
  ASSERT_TRUE(m.has_colors());
  EXPECT_EQ(m.C.row(1), Eigen::RowVector3d(0, 1, 0));

  // v//vn with two different normals at one vertex: no per-vertex normals.
  const Mesh flat = load_mesh(test::write_text(".obj",
                                               "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nvn 0 "
                                               "0 -1\nf 1//1 2//1 3//1\nf 1//2 3//2 4//2\n"));
  EXPECT_FALSE(flat.has_normals());
  EXPECT_FALSE(flat.has_uvs());
  EXPECT_EQ(flat.F.rows(), 2);

  LoadOptions geometry_only;
  geometry_only.read_attributes = false;
  const Mesh bare = load_mesh(test::write_text(".obj", text), geometry_only);
  EXPECT_FALSE(bare.has_normals());
  EXPECT_FALSE(bare.has_colors());
  EXPECT_TRUE(bare.has_uvs());
}

TEST(Io, ObjZeroBytesEndTheFileOnlyAfterTheLastStatement) {
  using namespace std::string_literals;
  const std::string body = "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n"s;
  const Mesh padded = load_mesh(test::write_text(".obj", body + "\n\0\0\n\0"s));
  EXPECT_EQ(padded.V.rows(), 3);
  EXPECT_EQ(padded.F.rows(), 1);
  // A zero byte before a statement is not padding.
  try {
    load_mesh(test::write_text(".obj", "v 0 0 0\n\0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n"s));
    ADD_FAILURE() << "a zero byte between statements was read";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("line 2"), std::string::npos) << e.what();
  }
}

TEST(Io, ObjMixedTrianglesAndQuadsUseMinusOnePadding) {
  const Mesh m = load_mesh(test::write_text(".OBJ",
                                            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\n"
                                            "f 1 2 3 4\nf 2 5 3\n"));
  ASSERT_EQ(m.F.cols(), 4);
  EXPECT_EQ(m.F.row(0), Eigen::RowVector4i(0, 1, 2, 3));
  EXPECT_EQ(m.F.row(1), Eigen::RowVector4i(1, 4, 2, -1));
}

TEST(Io, BigEndianPlyWrittenByHandWithSkippedPropertiesAndElements) {
  std::string data =
      "ply\nformat binary_big_endian 1.0\ncomment written by hand\n"
      "element vertex 4\nproperty float x\nproperty float y\nproperty double z\n"
      "property ushort quality\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
      "property list uchar int tags\n"
      "element face 2\nproperty uint flags\nproperty list uint uint vertex_indices\n"
      "element edge 1\nproperty int vertex1\nproperty int vertex2\n"
      "end_header\n";
  const double xyz[4][3] = {{0, 0, 0.25}, {1, 0, -1.5}, {1, 1, 2}, {0, 1, 1e-3}};
  for (int v = 0; v < 4; ++v) {
    put_big_endian(data, static_cast<float>(xyz[v][0]));
    put_big_endian(data, static_cast<float>(xyz[v][1]));
    put_big_endian(data, xyz[v][2]);
    put_big_endian(data, std::uint16_t{7});
    put_big_endian(data, static_cast<std::uint8_t>(v == 1 ? 255 : 0));
    put_big_endian(data, std::uint8_t{51});
    put_big_endian(data, std::uint8_t{0});
    put_big_endian(data, static_cast<std::uint8_t>(v));  // tag list of v ints
    for (int k = 0; k < v; ++k) put_big_endian(data, std::int32_t{-9});
  }
  put_big_endian(data, std::uint32_t{1});
  put_big_endian(data, std::uint32_t{3});
  for (std::uint32_t i : {0u, 1u, 2u}) put_big_endian(data, i);
  put_big_endian(data, std::uint32_t{2});
  put_big_endian(data, std::uint32_t{4});
  for (std::uint32_t i : {0u, 1u, 2u, 3u}) put_big_endian(data, i);
  put_big_endian(data, std::int32_t{0});
  put_big_endian(data, std::int32_t{1});
  const Mesh m = load_mesh(test::write_text(".ply", data));
  ASSERT_EQ(m.V.rows(), 4);
  for (int v = 0; v < 4; ++v) {
    EXPECT_EQ(m.V.row(v), Eigen::RowVector3d(xyz[v][0], xyz[v][1], xyz[v][2]));
  }
  ASSERT_EQ(m.F.cols(), 4);
  EXPECT_EQ(m.F.row(0), Eigen::RowVector4i(0, 1, 2, -1));
  EXPECT_EQ(m.F.row(1), Eigen::RowVector4i(0, 1, 2, 3));
  ASSERT_TRUE(m.has_colors());
  EXPECT_EQ(m.C.row(1), Eigen::RowVector3d(1, 0.2, 0));
  EXPECT_FALSE(m.has_normals());
}

TEST(Io, AsciiPlyWithVertexIndexAndExtraElement) {
  const std::string text =
      "ply\r\nformat ascii 1.0\r\nelement vertex 3\r\nproperty double x\r\nproperty double y\r\n"
      "property double z\r\nproperty float nx\r\nproperty float ny\r\nproperty float nz\r\n"
      "element material 1\r\nproperty list uchar float values\r\n"
      "element face 1\r\nproperty list int int vertex_index\r\nend_header\r\n"
      "0 0 0 0 0 1\r\n1 0 0 0 0 1\r\n0 1 0 0 0 1\r\n3 0.5 0.5 0.5\r\n3 2 1 0\r\n";
  const Mesh m = load_mesh(test::write_text(".ply", text));
  ASSERT_EQ(m.F.rows(), 1);
  EXPECT_EQ(m.F.row(0), Eigen::RowVector3i(2, 1, 0));
  ASSERT_TRUE(m.has_normals());
  EXPECT_EQ(m.N.row(2), Eigen::RowVector3d(0, 0, 1));
}

TEST(Io, OffVariantsAndIntegerColours) {
  const Mesh m = load_mesh(test::write_text(".off",
                                            "COFF 3 1 0\n# a comment\n0 0 0 255 0 0 255\n"
                                            "1 0 0 0 255 0 255\n0 1 0 0 0 51 255\n3 0 1 2\n"));
  ASSERT_EQ(m.V.rows(), 3);
  EXPECT_EQ(m.C.row(1), Eigen::RowVector3d(0, 1, 0));
  EXPECT_EQ(m.C.row(2), Eigen::RowVector3d(0, 0, 0.2));
  const Mesh n = load_mesh(
      test::write_text(".off", "NOFF\n3 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n"));
  EXPECT_EQ(n.N.row(0), Eigen::RowVector3d(0, 0, 1));
  EXPECT_FALSE(n.has_colors());
}

TEST(Io, MissingFileUnsupportedExtensionAndEmptyInput) {
  const std::string missing = test::temp_path("_missing.obj");
  std::string message = invalid_input_message([&] { load_mesh(missing); });
  EXPECT_CONTAINS(message, file_name(missing));
  EXPECT_CONTAINS(message, "cannot open file (No such file or directory)");

  const std::string foo = test::write_text(".foo", "v 0 0 0\n");
  message = invalid_input_message([&] { load_mesh(foo); });
  EXPECT_CONTAINS(message, file_name(foo));
  EXPECT_CONTAINS(message, "unsupported extension '.foo' (use .obj, .ply, .stl, .off or .xyz)");

  for (const char* suffix : {".obj", ".ply", ".off", ".xyz"}) {
    std::string path;
    message = load_error(suffix, "", &path);
    EXPECT_CONTAINS(message, file_name(path));
    EXPECT_CONTAINS(message, "no vertices (empty input)");
  }
  std::string path;
  message = load_error(".obj", "# only a comment\nmtllib x.mtl\n", &path);
  EXPECT_CONTAINS(message, "no vertices (empty input)");
  message = load_error(".stl", "", &path);
  EXPECT_CONTAINS(message, file_name(path));
  EXPECT_CONTAINS(message, "no triangles");
  message = load_error(".stl", "solid empty\nendsolid empty\n", &path);
  EXPECT_CONTAINS(message, "no triangles");
  std::string binary_empty(80, ' ');
  put_little_endian(binary_empty, std::uint32_t{0});
  message = load_error(".stl", binary_empty, &path);
  EXPECT_CONTAINS(message, "no triangles");
  message =
      load_error(".ply",
                 "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
                 "property float z\nend_header\n",
                 &path);
  EXPECT_CONTAINS(message, "no vertices (empty input)");
}

TEST(Io, NonFiniteCoordinatesAreRejected) {
  std::string path;
  std::string message = load_error(".obj", "v 0 0 0\nv nan 1 0\nv 1 1 0\nf 1 2 3\n", &path);
  EXPECT_CONTAINS(message, file_name(path));
  EXPECT_CONTAINS(message, "line 2: vertex 2 has a non-finite coordinate (nan)");
  message = load_error(".xyz", "0 0 0\n1 inf 0\n", &path);
  EXPECT_CONTAINS(message, "line 2: point has a non-finite coordinate (inf)");
  message = load_error(".off", "OFF\n3 1 0\n0 0 0\n1 0 -inf\n0 1 0\n3 0 1 2\n", &path);
  EXPECT_CONTAINS(message, "vertex 1 has a non-finite coordinate (-inf)");
  message =
      load_error(".ply",
                 "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                 "property float z\nend_header\n0 0 0\n1 NaN 2\n",
                 &path);
  EXPECT_CONTAINS(message, "vertex 1 has a non-finite coordinate (nan)");

  std::string binary =
      "ply\nformat binary_little_endian 1.0\nelement vertex 6\nproperty double x\n"
      "property double y\nproperty double z\nend_header\n";
  for (int v = 0; v < 6; ++v) {
    for (int k = 0; k < 3; ++k) {
      put_little_endian(binary,
                        v == 5 && k == 2 ? std::numeric_limits<double>::quiet_NaN() : double(v));
    }
  }
  message = load_error(".ply", binary, &path);
  EXPECT_CONTAINS(message, file_name(path));
  EXPECT_CONTAINS(message, "vertex 5 has a non-finite coordinate (nan)");

  std::string stl(80, ' ');
  put_little_endian(stl, std::uint32_t{1});
  for (int k = 0; k < 12; ++k)
    put_little_endian(stl, k == 7 ? std::numeric_limits<float>::infinity() : 0.0f);
  put_little_endian(stl, std::uint16_t{0});
  message = load_error(".stl", stl, &path);
  EXPECT_CONTAINS(message, "triangle 0 has a non-finite coordinate (inf)");
}

TEST(Io, FaceIndicesOutOfRangeOrZeroAreRejected) {
  std::string path;
  std::string message = load_error(".obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 7\n", &path);
  EXPECT_CONTAINS(message, file_name(path));
  EXPECT_CONTAINS(message, "line 5: face refers to vertex 7, but the file has 3 vertices");
  message = load_error(".obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n");
  EXPECT_CONTAINS(message, "line 4: face refers to vertex 0 (OBJ indices start at 1)");
  message = load_error(".obj", "v 0 0 0\nv 1 0 0\nf -1 -2 -3\nv 0 1 0\n");
  EXPECT_CONTAINS(message, "line 3: face refers to vertex -3, but only 2 precede it");
  message = load_error(".obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/2\n");
  EXPECT_CONTAINS(message,
                  "face refers to texture coordinate 2, but the file has 1 texture coordinates");
  message =
      load_error(".ply",
                 "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                 "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                 "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n",
                 &path);
  EXPECT_CONTAINS(message, file_name(path));
  EXPECT_CONTAINS(message, "face 0 refers to vertex 3, but the file has 3 vertices");
  message =
      load_error(".ply",
                 "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                 "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                 "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n");
  EXPECT_CONTAINS(message, "face 0 refers to vertex -1");
  message = load_error(".off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n");
  EXPECT_CONTAINS(message, "face 0 refers to vertex 5, but the file has 3 vertices");
}

TEST(Io, FacesWithFewerThanThreeCornersAreRejected) {
  std::string path;
  std::string message = load_error(".obj", "v 0 0 0\nv 1 0 0\nf 1 2\n", &path);
  EXPECT_CONTAINS(message, file_name(path));
  EXPECT_CONTAINS(message, "line 3: face has 2 corners (needs at least 3)");
  message =
      load_error(".ply",
                 "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                 "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                 "end_header\n0 0 0\n1 0 0\n2 0 1\n");
  EXPECT_CONTAINS(message, "face 0 has 2 corners (needs at least 3)");
  message = load_error(".off", "OFF\n2 1 0\n0 0 0\n1 0 0\n2 0 1\n");
  EXPECT_CONTAINS(message, "face 0 has 2 corners (needs at least 3)");
  message = load_error(".stl",
                       "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                       "endloop\nendfacet\nendsolid s\n");
  EXPECT_CONTAINS(message, "facet has 2 vertices (needs at least 3)");
}

TEST(Io, MalformedNumbersAreRejected) {
  std::string path;
  std::string message = load_error(".obj", "v 0 0 0\nv 1 0 x3\n", &path);
  EXPECT_CONTAINS(message, file_name(path));
  EXPECT_CONTAINS(message, "line 2: malformed number 'x3'");
  message = load_error(".obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3a\n");
  EXPECT_CONTAINS(message, "line 4: malformed integer '3a'");
  message =
      load_error(".ply",
                 "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                 "property float z\nend_header\n0 1.5.2 0\n");
  EXPECT_CONTAINS(message, "line 8: malformed number '1.5.2'");
  message = load_error(".xyz", "0 0 0\n1 0 0,5\n");
  EXPECT_CONTAINS(message, "line 2: 4 values, but line 1 has 3");
  message = load_error(".stl",
                       "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                       "vertex 0 one 0\nendloop\nendfacet\nendsolid s\n");
  EXPECT_CONTAINS(message, "line 6: malformed number 'one'");
}

TEST(Io, TruncatedFilesAreRejected) {
  std::string ply =
      "ply\nformat binary_little_endian 1.0\nelement vertex 5000\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n";
  for (int v = 0; v < 120 * 3 + 2; ++v) put_little_endian(ply, 1.0f);  // 120 vertices and a part
  std::string path;
  std::string message = load_error(".ply", ply, &path);
  EXPECT_CONTAINS(message, file_name(path));
  EXPECT_CONTAINS(message, "file ends before the 5000 vertices the header declares");

  std::string faces =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 10\n"
      "property list uchar int vertex_indices\nend_header\n";
  for (int v = 0; v < 9; ++v) put_little_endian(faces, 0.5f);
  for (int f = 0; f < 4; ++f) {
    put_little_endian(faces, std::uint8_t{3});
    for (int k = 0; k < 3; ++k) put_little_endian(faces, std::int32_t{k});
  }
  put_little_endian(faces, std::uint8_t{3});
  message = load_error(".ply", faces);
  EXPECT_CONTAINS(message, "file ends after 4 of 10 faces (truncated?)");

  message =
      load_error(".ply",
                 "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                 "property float z\nend_header\n0 0 0\n1 0 0\n");
  EXPECT_CONTAINS(message, "file ends before the 4 vertices the header declares");
  message = load_error(".ply", "ply\nformat ascii 1.0\nelement vertex 4\n");
  EXPECT_CONTAINS(message, "no end_header");

  const Mesh sphere = test::make_icosphere(1);
  const std::string stl_path = test::temp_path(".stl");
  save_mesh(stl_path, sphere);
  std::filesystem::resize_file(stl_path, 84 + 50 * 30 + 17);
  message = invalid_input_message([&] { load_mesh(stl_path); });
  EXPECT_CONTAINS(message, file_name(stl_path));
  EXPECT_CONTAINS(message, "binary STL header says 80 triangles");
  EXPECT_CONTAINS(message, "(truncated?)");

  message = load_error(".off", "OFF\n4 1 0\n0 0 0\n1 0 0\n");
  EXPECT_CONTAINS(message, "file ends after 2 of 4 vertices (truncated?)");
}

TEST(Io, SaveRejectsBadPathsExtensionsAndMeshes) {
  const Mesh m = test::make_tetrahedron();
  const std::string dir_missing = test::temp_path("_no_such_dir") + "/out.obj";
  std::string message = invalid_input_message([&] { save_mesh(dir_missing, m); });
  EXPECT_CONTAINS(message, dir_missing);
  EXPECT_CONTAINS(message, "does not exist");

  const std::string foo = test::temp_path(".foo");
  message = invalid_input_message([&] { save_mesh(foo, m); });
  EXPECT_CONTAINS(message, foo);
  EXPECT_CONTAINS(message, "unsupported extension '.foo'");
  EXPECT_FALSE(std::filesystem::exists(foo));

  Mesh cloud;
  cloud.V = m.V;
  cloud.F.resize(0, 3);
  message = invalid_input_message([&] { save_mesh(test::temp_path(".stl"), cloud); });
  EXPECT_CONTAINS(message, "point cloud");

  Mesh bad = m;
  bad.N = Eigen::MatrixXd::Zero(2, 3);
  message = invalid_input_message([&] { save_mesh(test::temp_path(".ply"), bad); });
  EXPECT_CONTAINS(message, "normals must be #V by 3");
  bad = m;
  bad.F(0, 1) = 9;
  message = invalid_input_message([&] { save_mesh(test::temp_path(".obj"), bad); });
  EXPECT_CONTAINS(message, "refers to vertex 9");
}

TEST(Io, HugeCountsAndIndicesAreRejectedWithoutAllocatingForThem) {
  const std::string xyz =
      "property float x\nproperty float y\nproperty float z\n";
  std::string path;
  // PLY element counts: 2^63 is no integer of 64 bits, 2^63 - 1 vertices need more than
  // 32-bit indices, and 2^62 faces after 3 vertices end as a truncated file.
  std::string message = load_error(
      ".ply", "ply\nformat ascii 1.0\nelement vertex 9223372036854775808\n" + xyz + "end_header\n",
      &path);
  EXPECT_CONTAINS(message, file_name(path));
  EXPECT_CONTAINS(message, "line 3: malformed integer '9223372036854775808'");
  message = load_error(".ply", "ply\nformat binary_little_endian 1.0\n"
                               "element vertex 9223372036854775807\n" + xyz + "end_header\n");
  EXPECT_CONTAINS(message, "too many vertices for 32-bit indices");
  std::string faces = "ply\nformat binary_little_endian 1.0\nelement vertex 3\n" + xyz +
                      "element face 4611686018427387904\n"
                      "property list uint int vertex_indices\nend_header\n";
  for (int v = 0; v < 9; ++v) put_little_endian(faces, 0.5f * static_cast<float>(v % 4));
  const std::string three_faces = faces;
  message = load_error(".ply", faces);
  EXPECT_CONTAINS(message, "file ends before the 4611686018427387904 faces the header declares");
  // A face whose list length (uint) is 2^32 - 1 in a file that holds 3 indices.
  faces = three_faces;
  put_little_endian(faces, std::uint32_t{0xffffffffu});
  for (std::int32_t i : {0, 1, 2}) put_little_endian(faces, i);
  message = load_error(".ply", faces);
  EXPECT_CONTAINS(message, "file ends before the 4611686018427387904 faces the header declares");

  // OFF counts.
  message = load_error(".off", "OFF\n9223372036854775808 1 0\n");
  EXPECT_CONTAINS(message, "line 2: malformed integer '9223372036854775808'");
  message = load_error(".off", "OFF\n2147483648 0 0\n");
  EXPECT_CONTAINS(message, "too many vertices for 32-bit indices");
  message = load_error(".off", "OFF\n3 9223372036854775807 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  EXPECT_CONTAINS(message, "file ends after 1 of 9223372036854775807 faces (truncated?)");

  // OBJ indices beyond int and beyond 64 bits.
  message = load_error(".obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 2147483648\n");
  EXPECT_CONTAINS(message, "line 4: face refers to vertex 2147483648, which is too large");
  message = load_error(".obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9223372036854775808\n");
  EXPECT_CONTAINS(message, "line 4: malformed integer '9223372036854775808'");

  // A binary STL header that claims 2^32 - 1 triangles.
  std::string stl(80, ' ');
  put_little_endian(stl, std::uint32_t{0xffffffffu});
  stl.append(50, '\0');
  message = load_error(".stl", stl);
  EXPECT_CONTAINS(message,
                  "binary STL header says 4294967295 triangles (214748364834 bytes), but the file "
                  "has 134 bytes (truncated?)");
}

TEST(Io, NumbersFollowTheSharedParsingPolicy) {
  // 1e400 reads as infinity and is rejected as such; 1e-400 reads as 0; a '+' may lead.
  std::string message = load_error(".obj", "v 0 0 0\nv 1e400 1 0\nv 1 1 0\nf 1 2 3\n");
  EXPECT_CONTAINS(message, "line 2: vertex 2 has a non-finite coordinate (inf)");
  message = load_error(".xyz", "0 0 0\n1 -1e400 0\n");
  EXPECT_CONTAINS(message, "line 2: point has a non-finite coordinate (-inf)");
  message = load_error(".ply",
                       "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                       "property float y\nproperty float z\nend_header\n0 1e400 0\n");
  EXPECT_CONTAINS(message, "vertex 0 has a non-finite coordinate (inf)");
  const Mesh tiny =
      load_mesh(test::write_text(".obj", "v 1e-400 -1e-400 +2\nv 1 0 0\nv 0 1 0\nf +1 2 3\n"));
  EXPECT_EQ(tiny.V.row(0), Eigen::RowVector3d(0, 0, 2));
  EXPECT_TRUE(std::signbit(tiny.V(0, 1)));
  EXPECT_EQ(tiny.F.row(0), Eigen::RowVector3i(0, 1, 2));
  // Hexadecimal, a sign after the '+' and trailing characters are malformed.
  message = load_error(".obj", "v 0x1p3 0 0\n");
  EXPECT_CONTAINS(message, "line 1: malformed number '0x1p3'");
  message = load_error(".obj", "v +-1 0 0\n");
  EXPECT_CONTAINS(message, "line 1: malformed number '+-1'");
  message = load_error(".off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 +-2\n");
  EXPECT_CONTAINS(message, "line 6: malformed integer '+-2'");
  message = load_error(".xyz", "0 0 0\n1 0 0.5e\n");
  EXPECT_CONTAINS(message, "line 2: malformed number '0.5e'");
}
