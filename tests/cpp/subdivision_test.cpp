#include "head_recon/subdivision.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <utility>
#include <vector>

#include "head_recon/exceptions.h"
#include "helpers/meshes.h"

using namespace head_recon;

namespace {

// Number of faces on each undirected edge of a triangle mesh.
std::map<std::pair<int, int>, int> edge_face_counts(const Eigen::MatrixXi& F) {
  std::map<std::pair<int, int>, int> counts;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      ++counts[{std::min(a, b), std::max(a, b)}];
    }
  return counts;
}

int boundary_edges(const Eigen::MatrixXi& F) {
  int count = 0;
  for (const auto& [edge, faces] : edge_face_counts(F)) count += faces == 1 ? 1 : 0;
  return count;
}

long euler_characteristic(const Mesh& mesh) {
  return long(mesh.V.rows()) - long(edge_face_counts(mesh.F).size()) + long(mesh.F.rows());
}

// Largest angle (radians) between the normals of two faces sharing an edge.
double max_dihedral_turn(const Mesh& mesh) {
  std::map<std::pair<int, int>, std::vector<Eigen::Vector3d>> normals;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
                          c = mesh.V.row(mesh.F(f, 2));
    const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
    for (int k = 0; k < 3; ++k) {
      const int p = mesh.F(f, k), q = mesh.F(f, (k + 1) % 3);
      normals[{std::min(p, q), std::max(p, q)}].push_back(n);
    }
  }
  double worst = 0;
  for (const auto& [edge, ns] : normals)
    if (ns.size() == 2) worst = std::max(worst, std::acos(std::clamp(ns[0].dot(ns[1]), -1.0, 1.0)));
  return worst;
}

SubdivisionResult subdivide(const Mesh& mesh, int levels) {
  SubdivideOptions options;
  options.levels = levels;
  return loop_subdivide(mesh, options);
}

// Closed bipyramid: a ring of `ring` vertices and two apices of valence `ring`.
Mesh make_bipyramid(int ring) {
  Mesh m;
  m.V.resize(ring + 2, 3);
  for (int i = 0; i < ring; ++i) {
    const double phi = 2 * M_PI * i / ring;
    m.V.row(i) << std::cos(phi), std::sin(phi), 0.0;
  }
  m.V.row(ring) << 0, 0, 1;
  m.V.row(ring + 1) << 0, 0, -1;
  m.F.resize(2 * ring, 3);
  for (int i = 0; i < ring; ++i) {
    const int j = (i + 1) % ring;
    m.F.row(2 * i) << i, j, ring;
    m.F.row(2 * i + 1) << j, i, ring + 1;
  }
  return m;
}

}  // namespace

TEST(Subdivision, CountsFollowVPlusEAndFourF) {
  const std::vector<std::pair<const char*, Mesh>> meshes = {
      {"tetrahedron", test::make_tetrahedron()},
      {"icosphere", test::make_icosphere(0)},
      {"open grid", test::make_grid(3, 2, false)}};
  for (const auto& [name, mesh] : meshes) {
    SCOPED_TRACE(name);
    long V = mesh.V.rows(), E = long(edge_face_counts(mesh.F).size()), F = mesh.F.rows();
    long B = boundary_edges(mesh.F);
    const long chi = euler_characteristic(mesh);
    for (int levels = 1; levels <= 3; ++levels) {
      // Each level adds a vertex per edge, splits each edge in two and adds 3 edges a face.
      const long previous = V;
      V += E;
      E = 2 * E + 3 * F;
      F *= 4;
      B *= 2;
      const SubdivisionResult result = subdivide(mesh, levels);
      EXPECT_EQ(result.mesh.V.rows(), V) << levels << " levels";
      EXPECT_EQ(result.mesh.F.rows(), F) << levels << " levels";
      EXPECT_EQ(long(edge_face_counts(result.mesh.F).size()), E) << levels << " levels";
      EXPECT_EQ(euler_characteristic(result.mesh), chi) << levels << " levels";
      EXPECT_EQ(boundary_edges(result.mesh.F), B) << levels << " levels";
      for (const auto& [edge, faces] : edge_face_counts(result.mesh.F)) ASSERT_LE(faces, 2);
      // Parents index the previous level's vertices; originals are their own parents.
      ASSERT_EQ(result.parents.rows(), V);
      EXPECT_LT(result.parents.maxCoeff(), previous);
      for (long v = 0; v < previous; ++v)
        ASSERT_EQ(result.parents.row(v), Eigen::RowVector2i(int(v), int(v)));
      for (long v = previous; v < V; ++v) ASSERT_LT(result.parents(v, 0), result.parents(v, 1));
    }
  }
}

TEST(Subdivision, TetrahedronMatchesLoopRulesAndKeepsVertexOrder) {
  // Regular tetrahedron centred at the origin: the Loop vertex rule for valence 3
  // (7/16 p + 3/16 of the neighbours) gives p / 4, the edge rule (3/8 of the endpoints plus
  // 1/8 of the opposite vertices) gives (a + b) / 4.
  const Mesh tet = test::make_tetrahedron();
  const SubdivisionResult result = subdivide(tet, 1);
  ASSERT_EQ(result.mesh.V.rows(), 10);
  for (int v = 0; v < 4; ++v) {
    EXPECT_EQ(result.parents.row(v), Eigen::RowVector2i(v, v));
    EXPECT_NEAR((result.mesh.V.row(v) - tet.V.row(v) / 4).norm(), 0.0, 1e-12);
  }
  std::set<std::pair<int, int>> edges;
  for (int v = 4; v < 10; ++v) {
    const int p = result.parents(v, 0), q = result.parents(v, 1);
    ASSERT_LT(p, q);
    ASSERT_LT(q, 4);
    edges.insert({p, q});
    EXPECT_NEAR((result.mesh.V.row(v) - (tet.V.row(p) + tet.V.row(q)) / 4).norm(), 0.0, 1e-12);
  }
  EXPECT_EQ(edges.size(), 6u);
}

TEST(Subdivision, SphereStaysCloseAndGetsSmoother) {
  Mesh sphere = test::make_icosphere(1);
  double turn = max_dihedral_turn(sphere);
  for (int levels = 1; levels <= 3; ++levels) {
    const SubdivisionResult result = subdivide(sphere, levels);
    const Eigen::VectorXd radius = result.mesh.V.rowwise().norm();
    // Loop shrinks a coarse sphere slightly towards its limit surface.
    EXPECT_GT(radius.minCoeff(), 0.9) << levels << " levels";
    EXPECT_LT(radius.maxCoeff(), 1.0 + 1e-12) << levels << " levels";
    EXPECT_LT(radius.maxCoeff() - radius.minCoeff(), 0.02) << levels << " levels";
    const double finer = max_dihedral_turn(result.mesh);
    EXPECT_LT(finer, 0.6 * turn) << levels << " levels";
    turn = finer;
  }
}

TEST(Subdivision, PlanarGridStaysPlanarWithEdgeVerticesAtMidpoints) {
  const Mesh grid = test::make_grid(4, 3, false);
  const SubdivisionResult one = subdivide(grid, 1);
  // On a regular grid of parallelograms every Loop edge point is the edge midpoint.
  for (Eigen::Index v = grid.V.rows(); v < one.mesh.V.rows(); ++v) {
    const Eigen::RowVector3d mid =
        0.5 * (grid.V.row(one.parents(v, 0)) + grid.V.row(one.parents(v, 1)));
    EXPECT_NEAR((one.mesh.V.row(v) - mid).norm(), 0.0, 1e-12) << "vertex " << v;
  }
  const SubdivisionResult three = subdivide(grid, 3);
  EXPECT_LT(three.mesh.V.col(2).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Subdivision, AttributesAndLabelsFollowTheParentEdge) {
  const Mesh tet = test::make_tetrahedron();
  Eigen::MatrixXd weights(4, 2);
  weights << 1.0, 0.0, 0.0, 0.5, 0.0, 1.0, 0.25, 0.25;
  Eigen::VectorXi labels(4);
  labels << 2, 2, 5, 7;
  Mesh coloured = tet;
  coloured.C = weights.leftCols(1).replicate(1, 3);
  const SubdivisionResult result = loop_subdivide(coloured, {}, weights, labels);
  ASSERT_EQ(result.vertex_attributes.rows(), 10);
  ASSERT_EQ(result.labels.size(), 10);
  ASSERT_EQ(result.mesh.C.rows(), 10);
  for (int v = 0; v < 4; ++v) {
    EXPECT_EQ(result.vertex_attributes.row(v), weights.row(v));
    EXPECT_EQ(result.labels[v], labels[v]);
  }
  // Known values by parent edge: the mean of the endpoints' weights; the common label, or
  // the smaller one where the endpoints disagree.
  const std::map<std::pair<int, int>, std::pair<Eigen::RowVector2d, int>> expected = {
      {{0, 1}, {{0.5, 0.25}, 2}}, {{0, 2}, {{0.5, 0.5}, 2}},     {{0, 3}, {{0.625, 0.125}, 2}},
      {{1, 2}, {{0.0, 0.75}, 2}}, {{1, 3}, {{0.125, 0.375}, 2}}, {{2, 3}, {{0.125, 0.625}, 5}}};
  for (int v = 4; v < 10; ++v) {
    const auto it = expected.find({result.parents(v, 0), result.parents(v, 1)});
    ASSERT_NE(it, expected.end());
    EXPECT_NEAR((result.vertex_attributes.row(v) - it->second.first).norm(), 0.0, 1e-15);
    EXPECT_EQ(result.labels[v], it->second.second);
    EXPECT_NEAR(result.mesh.C(v, 1), it->second.first[0], 1e-15);
  }
  // Two levels: rows still sum as partitions of unity would, and labels stay in the set.
  Eigen::MatrixXd partition(4, 2);
  partition << 1, 0, 0.5, 0.5, 0, 1, 0.2, 0.8;
  SubdivideOptions two;
  two.levels = 2;
  const SubdivisionResult deeper = loop_subdivide(tet, two, partition, labels);
  EXPECT_NEAR((deeper.vertex_attributes.rowwise().sum().array() - 1.0).abs().maxCoeff(), 0.0,
              1e-15);
  for (Eigen::Index v = 0; v < deeper.labels.size(); ++v)
    EXPECT_TRUE(deeper.labels[v] == 2 || deeper.labels[v] == 5 || deeper.labels[v] == 7);
  EXPECT_EQ(deeper.labels[2], 5);
  EXPECT_EQ(deeper.labels[3], 7);
}

TEST(Subdivision, UvSeamsStaySharp) {
  // A grid cut into two UV islands along x = 0.5: the left faces map to (x, y), the right
  // ones to (x + 10, y), so the vertices on the cut carry two UV indices.
  Mesh grid = test::make_grid(4, 2, false);
  const auto island_uv = [](const Eigen::RowVector3d& p, bool right) {
    return Eigen::RowVector2d(p.x() + (right ? 10.0 : 0.0), p.y());
  };
  grid.UV.resize(0, 2);
  std::vector<Eigen::RowVector2d> uvs;
  std::map<std::pair<int, bool>, int> uv_index;
  grid.FUV.resize(grid.F.rows(), 3);
  std::vector<bool> face_right(grid.F.rows());
  for (Eigen::Index f = 0; f < grid.F.rows(); ++f) {
    const Eigen::RowVector3d centroid =
        (grid.V.row(grid.F(f, 0)) + grid.V.row(grid.F(f, 1)) + grid.V.row(grid.F(f, 2))) / 3;
    face_right[f] = centroid.x() > 0.5;
    for (int k = 0; k < 3; ++k) {
      const auto key = std::make_pair(grid.F(f, k), bool(face_right[f]));
      auto it = uv_index.find(key);
      if (it == uv_index.end()) {
        it = uv_index.emplace(key, int(uvs.size())).first;
        uvs.push_back(island_uv(grid.V.row(grid.F(f, k)), face_right[f]));
      }
      grid.FUV(f, k) = it->second;
    }
  }
  grid.UV.resize(Eigen::Index(uvs.size()), 2);
  for (size_t i = 0; i < uvs.size(); ++i) grid.UV.row(Eigen::Index(i)) = uvs[i];

  // One level: every corner's UV is the island's map of its parents' mean input position.
  const SubdivisionResult one = subdivide(grid, 1);
  ASSERT_EQ(one.mesh.FUV.rows(), one.mesh.F.rows());
  for (Eigen::Index g = 0; g < one.mesh.F.rows(); ++g) {
    Eigen::RowVector3d centroid = Eigen::RowVector3d::Zero();
    for (int k = 0; k < 3; ++k) centroid += one.mesh.V.row(one.mesh.F(g, k)) / 3;
    const bool right = centroid.x() > 0.5;
    for (int k = 0; k < 3; ++k) {
      const int v = one.mesh.F(g, k);
      const Eigen::RowVector3d mean =
          0.5 * (grid.V.row(one.parents(v, 0)) + grid.V.row(one.parents(v, 1)));
      EXPECT_NEAR((one.mesh.UV.row(one.mesh.FUV(g, k)) - island_uv(mean, right)).norm(), 0.0, 1e-12)
          << "face " << g << " corner " << k;
    }
  }

  // Three levels: vertices on the cut use two UV indices, all others exactly one.
  const SubdivisionResult three = subdivide(grid, 3);
  std::vector<std::set<int>> uv_of_vertex(three.mesh.V.rows());
  for (Eigen::Index g = 0; g < three.mesh.F.rows(); ++g)
    for (int k = 0; k < 3; ++k) uv_of_vertex[three.mesh.F(g, k)].insert(three.mesh.FUV(g, k));
  int on_seam = 0;
  for (Eigen::Index v = 0; v < three.mesh.V.rows(); ++v) {
    const bool seam = std::abs(three.mesh.V(v, 0) - 0.5) < 1e-9;
    on_seam += seam ? 1 : 0;
    EXPECT_EQ(uv_of_vertex[v].size(), seam ? 2u : 1u) << "vertex " << v;
  }
  EXPECT_EQ(on_seam, 2 * 8 + 1);  // 2 cells tall, 8 segments per cell after 3 levels
}

TEST(Subdivision, RecomputesNormalsAndAcceptsPaddedTriangles) {
  Mesh sphere = test::make_icosphere(1);
  sphere.N = vertex_normals(sphere.V, sphere.F);
  Mesh padded = sphere;
  padded.F.resize(sphere.F.rows(), 4);
  padded.F << sphere.F, Eigen::VectorXi::Constant(sphere.F.rows(), -1);
  const SubdivisionResult result = subdivide(padded, 2);
  ASSERT_EQ(result.mesh.F.cols(), 3);
  ASSERT_EQ(result.mesh.N.rows(), result.mesh.V.rows());
  for (Eigen::Index v = 0; v < result.mesh.V.rows(); ++v) {
    EXPECT_NEAR(result.mesh.N.row(v).norm(), 1.0, 1e-12);
    EXPECT_GT(result.mesh.N.row(v).dot(result.mesh.V.row(v).normalized()), 0.99);
  }
  EXPECT_EQ(subdivide(test::make_icosphere(1), 1).mesh.N.rows(), 0);
}

TEST(Subdivision, HighValenceAndIsolatedVertices) {
  // Apices of valence 60, beyond OpenMesh's default table of 50 Loop weights.
  Mesh pyramid = make_bipyramid(60);
  const Eigen::Index isolated = pyramid.V.rows();
  pyramid.V.conservativeResize(isolated + 1, 3);
  pyramid.V.row(isolated) << 5, 6, 7;
  const SubdivisionResult result = subdivide(pyramid, 2);
  EXPECT_TRUE(result.mesh.V.allFinite());
  EXPECT_EQ(result.mesh.V.row(isolated), Eigen::RowVector3d(5, 6, 7));
  // By symmetry the apices stay on the axis, inside the original hull.
  EXPECT_NEAR(result.mesh.V.row(60).head<2>().norm(), 0.0, 1e-12);
  EXPECT_GT(result.mesh.V(60, 2), 0.0);
  EXPECT_LT(result.mesh.V(60, 2), 1.0);
}

TEST(Subdivision, LevelZeroCopiesTheInput) {
  const Mesh grid = test::make_grid(2, 2, false);
  const SubdivisionResult result = subdivide(grid, 0);
  EXPECT_EQ(result.mesh.V, grid.V);
  EXPECT_EQ(result.mesh.F, grid.F);
  for (Eigen::Index v = 0; v < grid.V.rows(); ++v)
    EXPECT_EQ(result.parents.row(v), Eigen::RowVector2i(int(v), int(v)));
}

TEST(Subdivision, RejectsBadInput) {
  EXPECT_THROW(subdivide(test::make_cube_quads(), 1), InvalidInput);
  EXPECT_THROW(subdivide(test::make_grid(2, 2, true), 1), InvalidInput);
  try {
    subdivide(test::make_cube_quads(), 1);
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("triangles"), std::string::npos) << e.what();
  }
  const Mesh tet = test::make_tetrahedron();
  EXPECT_THROW(subdivide(tet, -1), InvalidInput);
  EXPECT_THROW(subdivide(tet, 6), InvalidInput);
  EXPECT_THROW(subdivide(Mesh{}, 1), InvalidInput);
  Mesh cloud;
  cloud.V = tet.V;
  EXPECT_THROW(subdivide(cloud, 1), InvalidInput);
  EXPECT_THROW(loop_subdivide(tet, {}, Eigen::MatrixXd::Zero(3, 2)), InvalidInput);
  EXPECT_THROW(loop_subdivide(tet, {}, {}, Eigen::VectorXi::Zero(5)), InvalidInput);
  Mesh degenerate = tet;
  degenerate.F(1, 2) = degenerate.F(1, 0);
  EXPECT_THROW(subdivide(degenerate, 1), InvalidInput);
  // Three triangles on one edge.
  Mesh fin;
  fin.V.resize(5, 3);
  fin.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1;
  fin.F.resize(3, 3);
  fin.F << 0, 1, 2, 1, 0, 3, 0, 1, 4;
  EXPECT_THROW(subdivide(fin, 1), InvalidInput);
  // Two triangles touching at one vertex only (a bowtie).
  Mesh bowtie;
  bowtie.V.resize(5, 3);
  bowtie.V << 0, 0, 0, 1, 0, 0, 1, 1, 0, -1, 0, 0, -1, -1, 0;
  bowtie.F.resize(2, 3);
  bowtie.F << 0, 1, 2, 0, 3, 4;
  EXPECT_THROW(subdivide(bowtie, 1), InvalidInput);
  // Neighbours with opposite orientations.
  Mesh flipped = test::make_grid(1, 1, false);
  flipped.F.row(1) << flipped.F(1, 0), flipped.F(1, 2), flipped.F(1, 1);
  flipped.FUV.resize(0, 3);
  flipped.UV.resize(0, 2);
  EXPECT_THROW(subdivide(flipped, 1), InvalidInput);
  Mesh bad_uv = test::make_grid(2, 2, false);
  bad_uv.FUV(0, 1) = int(bad_uv.UV.rows());
  EXPECT_THROW(subdivide(bad_uv, 1), InvalidInput);
  Mesh uv_without_faces = test::make_grid(2, 2, false);
  uv_without_faces.FUV.resize(0, 3);
  EXPECT_THROW(subdivide(uv_without_faces, 1), InvalidInput);
}
