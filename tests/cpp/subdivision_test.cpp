#include "head_recon/subdivision.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <iostream>
#include <map>
#include <numeric>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "head_recon/exceptions.h"
#include "head_recon/io.h"
#include "helpers/meshes.h"

using namespace head_recon;

namespace {

// Number of faces on each undirected edge of a triangle or quad-dominant mesh.
std::map<std::pair<int, int>, int> edge_face_counts(const Eigen::MatrixXi& F) {
  std::map<std::pair<int, int>, int> counts;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const int n = face_size(F, f);
    for (int k = 0; k < n; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % n);
      ++counts[{std::min(a, b), std::max(a, b)}];
    }
  }
  return counts;
}

int boundary_edges(const Eigen::MatrixXi& F) {
  int count = 0;
  for (const auto& [edge, faces] : edge_face_counts(F)) count += faces == 1 ? 1 : 0;
  return count;
}

// Number of connected chains of boundary edges (boundary loops of a manifold mesh).
int boundary_loops(const Eigen::MatrixXi& F, Eigen::Index vertices) {
  std::vector<int> root(static_cast<size_t>(vertices));
  std::iota(root.begin(), root.end(), 0);
  const std::function<int(int)> find = [&](int v) {
    return root[v] == v ? v : root[v] = find(root[v]);
  };
  std::set<int> on_boundary;
  for (const auto& [edge, faces] : edge_face_counts(F)) {
    if (faces != 1) continue;
    on_boundary.insert(edge.first);
    on_boundary.insert(edge.second);
    root[find(edge.first)] = find(edge.second);
  }
  std::set<int> loops;
  for (const int v : on_boundary) loops.insert(find(v));
  return int(loops.size());
}

long corner_count(const Eigen::MatrixXi& F) {
  long corners = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) corners += face_size(F, f);
  return corners;
}

long euler_characteristic(const Mesh& mesh) {
  return long(mesh.V.rows()) - long(edge_face_counts(mesh.F).size()) + long(mesh.F.rows());
}

// Unit normal of a polygon face (Newell's method, exact for planar faces).
Eigen::Vector3d face_normal(const Mesh& mesh, Eigen::Index f) {
  const int n = face_size(mesh.F, f);
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d p = mesh.V.row(mesh.F(f, k)), q = mesh.V.row(mesh.F(f, (k + 1) % n));
    normal += p.cross(q);
  }
  return normal.normalized();
}

Eigen::RowVector3d face_centroid(const Mesh& mesh, Eigen::Index f) {
  const int n = face_size(mesh.F, f);
  Eigen::RowVector3d sum = Eigen::RowVector3d::Zero();
  for (int k = 0; k < n; ++k) sum += mesh.V.row(mesh.F(f, k));
  return sum / n;
}

// Largest angle (radians) between the normals of two faces sharing an edge.
double max_dihedral_turn(const Mesh& mesh) {
  std::map<std::pair<int, int>, std::vector<Eigen::Vector3d>> normals;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const Eigen::Vector3d n = face_normal(mesh, f);
    const int corners = face_size(mesh.F, f);
    for (int k = 0; k < corners; ++k) {
      const int p = mesh.F(f, k), q = mesh.F(f, (k + 1) % corners);
      normals[{std::min(p, q), std::max(p, q)}].push_back(n);
    }
  }
  double worst = 0;
  for (const auto& [edge, ns] : normals)
    if (ns.size() == 2) worst = std::max(worst, std::acos(std::clamp(ns[0].dot(ns[1]), -1.0, 1.0)));
  return worst;
}

SubdivisionResult loop_levels(const Mesh& mesh, int levels) {
  SubdivideOptions options;
  options.levels = levels;
  return loop_subdivide(mesh, options);
}

SubdivisionResult cc_levels(const Mesh& mesh, int levels) {
  SubdivideOptions options;
  options.levels = levels;
  return catmull_clark_subdivide(mesh, options);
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

// Closed triangular prism: two triangles (padded with -1) and three quads.
Mesh make_prism() {
  Mesh m;
  m.V.resize(6, 3);
  for (int i = 0; i < 3; ++i) {
    const double phi = 2 * M_PI * i / 3;
    m.V.row(i) << std::cos(phi), std::sin(phi), 0.0;
    m.V.row(i + 3) << std::cos(phi), std::sin(phi), 1.5;
  }
  m.F.resize(5, 4);
  m.F << 0, 2, 1, -1, 3, 4, 5, -1, 0, 1, 4, 3, 1, 2, 5, 4, 2, 0, 3, 5;
  return m;
}

// One Catmull-Clark level computed from the textbook rules, in the order the header
// documents: face points are centroids; an interior edge point is the mean of the edge's
// endpoints and its two face points, a boundary one the midpoint; an interior vertex of
// valence n moves to (Q + 2 R + (n - 3) P) / n (Q: mean of its face points, R: mean of its
// edge midpoints), a boundary vertex to 2/3 P + 1/6 of each boundary neighbour.
Eigen::MatrixXd reference_catmull_clark(const Mesh& mesh) {
  const Eigen::Index nv = mesh.V.rows();
  std::map<std::pair<int, int>, int> edge_id;
  std::vector<std::pair<int, int>> ends;
  std::vector<std::vector<int>> edge_faces;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const int n = face_size(mesh.F, f);
    for (int k = 0; k < n; ++k) {
      const int a = mesh.F(f, k), b = mesh.F(f, (k + 1) % n);
      const auto key = std::make_pair(std::min(a, b), std::max(a, b));
      const auto [it, inserted] = edge_id.emplace(key, int(ends.size()));
      if (inserted) {
        ends.push_back(key);
        edge_faces.emplace_back();
      }
      edge_faces[it->second].push_back(int(f));
    }
  }
  const Eigen::Index ne = Eigen::Index(ends.size()), nf = mesh.F.rows();
  Eigen::MatrixXd out(nv + ne + nf, 3);
  for (Eigen::Index f = 0; f < nf; ++f) out.row(nv + ne + f) = face_centroid(mesh, f);
  std::vector<Eigen::RowVector3d> q_sum(nv, Eigen::RowVector3d::Zero()),
      r_sum(nv, Eigen::RowVector3d::Zero()), boundary_sum(nv, Eigen::RowVector3d::Zero());
  std::vector<int> valence(nv, 0), faces(nv, 0), boundary(nv, 0);
  for (Eigen::Index e = 0; e < ne; ++e) {
    const auto [a, b] = ends[e];
    const Eigen::RowVector3d mid = 0.5 * (mesh.V.row(a) + mesh.V.row(b));
    if (edge_faces[e].size() == 1) {
      out.row(nv + e) = mid;
      boundary_sum[a] += mesh.V.row(b);
      boundary_sum[b] += mesh.V.row(a);
      ++boundary[a];
      ++boundary[b];
    } else {
      out.row(nv + e) = 0.5 * mid + 0.25 * (out.row(nv + ne + edge_faces[e][0]) +
                                            out.row(nv + ne + edge_faces[e][1]));
    }
    for (const int v : {a, b}) {
      r_sum[v] += mid;
      ++valence[v];
    }
  }
  for (Eigen::Index f = 0; f < nf; ++f) {
    for (int k = 0; k < face_size(mesh.F, f); ++k) {
      q_sum[mesh.F(f, k)] += out.row(nv + ne + f);
      ++faces[mesh.F(f, k)];
    }
  }
  for (Eigen::Index v = 0; v < nv; ++v) {
    const double n = valence[v];
    const Eigen::RowVector3d p = mesh.V.row(v);
    if (valence[v] == 0) {
      out.row(v) = p;
    } else if (boundary[v] > 0) {
      out.row(v) = 2.0 / 3.0 * p + boundary_sum[v] / 6.0;
    } else {
      out.row(v) = (q_sum[v] / faces[v] + 2 * r_sum[v] / n + (n - 3) * p) / n;
    }
  }
  return out;
}

// The documented vertex order of one level: originals, edges by first appearance, faces.
// Returns the expected parents and the expected faces of the level.
void documented_order(const Eigen::MatrixXi& F, Eigen::Index vertices, Eigen::MatrixXi& parents,
                      Eigen::MatrixXi& quads) {
  std::map<std::pair<int, int>, int> edge_id;
  std::vector<int> corner_edge;
  std::vector<std::pair<int, int>> ends;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const int n = face_size(F, f);
    for (int k = 0; k < n; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % n);
      const auto key = std::make_pair(std::min(a, b), std::max(a, b));
      const auto [it, inserted] = edge_id.emplace(key, int(ends.size()));
      if (inserted) ends.push_back(key);
      corner_edge.push_back(it->second);
    }
  }
  const int nv = int(vertices), ne = int(ends.size()), nf = int(F.rows());
  parents.resize(nv + ne + nf, 2);
  for (int v = 0; v < nv; ++v) parents.row(v) << v, v;
  for (int e = 0; e < ne; ++e) parents.row(nv + e) << ends[e].first, ends[e].second;
  for (int f = 0; f < nf; ++f) parents.row(nv + ne + f) << -1, -1;
  quads.resize(Eigen::Index(corner_edge.size()), 4);
  int row = 0;
  for (int f = 0; f < nf; ++f) {
    const int n = face_size(F, f);
    for (int k = 0; k < n; ++k, ++row) {
      quads.row(row) << F(f, k), nv + corner_edge[row], nv + ne + f,
          nv + corner_edge[row - k + (k + n - 1) % n];
    }
  }
}

// A UV atlas split along x = 0.5: faces whose centroid lies left map to (x, y), right ones
// to (x + 10, y), so the vertices on the cut carry two UV indices.
void split_uvs_at_half(Mesh& mesh) {
  std::vector<Eigen::RowVector2d> uvs;
  std::map<std::pair<int, bool>, int> uv_index;
  mesh.FUV = Eigen::MatrixXi::Constant(mesh.F.rows(), mesh.F.cols(), -1);
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const bool right = face_centroid(mesh, f).x() > 0.5;
    for (int k = 0; k < face_size(mesh.F, f); ++k) {
      const auto key = std::make_pair(mesh.F(f, k), right);
      auto it = uv_index.find(key);
      if (it == uv_index.end()) {
        it = uv_index.emplace(key, int(uvs.size())).first;
        const Eigen::RowVector3d p = mesh.V.row(mesh.F(f, k));
        uvs.emplace_back(p.x() + (right ? 10.0 : 0.0), p.y());
      }
      mesh.FUV(f, k) = it->second;
    }
  }
  mesh.UV.resize(Eigen::Index(uvs.size()), 2);
  for (size_t i = 0; i < uvs.size(); ++i) mesh.UV.row(Eigen::Index(i)) = uvs[i];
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
      const SubdivisionResult result = loop_levels(mesh, levels);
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
  const SubdivisionResult result = loop_levels(tet, 1);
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
    const SubdivisionResult result = loop_levels(sphere, levels);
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
  const SubdivisionResult one = loop_levels(grid, 1);
  // On a regular grid of parallelograms every Loop edge point is the edge midpoint.
  for (Eigen::Index v = grid.V.rows(); v < one.mesh.V.rows(); ++v) {
    const Eigen::RowVector3d mid =
        0.5 * (grid.V.row(one.parents(v, 0)) + grid.V.row(one.parents(v, 1)));
    EXPECT_NEAR((one.mesh.V.row(v) - mid).norm(), 0.0, 1e-12) << "vertex " << v;
  }
  const SubdivisionResult three = loop_levels(grid, 3);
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
  const SubdivisionResult one = loop_levels(grid, 1);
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
  const SubdivisionResult three = loop_levels(grid, 3);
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
  const SubdivisionResult result = loop_levels(padded, 2);
  ASSERT_EQ(result.mesh.F.cols(), 3);
  ASSERT_EQ(result.mesh.N.rows(), result.mesh.V.rows());
  for (Eigen::Index v = 0; v < result.mesh.V.rows(); ++v) {
    EXPECT_NEAR(result.mesh.N.row(v).norm(), 1.0, 1e-12);
    EXPECT_GT(result.mesh.N.row(v).dot(result.mesh.V.row(v).normalized()), 0.99);
  }
  EXPECT_EQ(loop_levels(test::make_icosphere(1), 1).mesh.N.rows(), 0);
}

TEST(Subdivision, HighValenceAndIsolatedVertices) {
  // Apices of valence 60, beyond OpenMesh's default table of 50 Loop weights.
  Mesh pyramid = make_bipyramid(60);
  const Eigen::Index isolated = pyramid.V.rows();
  pyramid.V.conservativeResize(isolated + 1, 3);
  pyramid.V.row(isolated) << 5, 6, 7;
  const SubdivisionResult result = loop_levels(pyramid, 2);
  EXPECT_TRUE(result.mesh.V.allFinite());
  EXPECT_EQ(result.mesh.V.row(isolated), Eigen::RowVector3d(5, 6, 7));
  // By symmetry the apices stay on the axis, inside the original hull.
  EXPECT_NEAR(result.mesh.V.row(60).head<2>().norm(), 0.0, 1e-12);
  EXPECT_GT(result.mesh.V(60, 2), 0.0);
  EXPECT_LT(result.mesh.V(60, 2), 1.0);
}

TEST(Subdivision, LevelZeroCopiesTheInput) {
  const Mesh grid = test::make_grid(2, 2, false);
  const SubdivisionResult result = loop_levels(grid, 0);
  EXPECT_EQ(result.mesh.V, grid.V);
  EXPECT_EQ(result.mesh.F, grid.F);
  for (Eigen::Index v = 0; v < grid.V.rows(); ++v)
    EXPECT_EQ(result.parents.row(v), Eigen::RowVector2i(int(v), int(v)));
}

TEST(Subdivision, RejectsBadInput) {
  EXPECT_THROW(loop_levels(test::make_cube_quads(), 1), InvalidInput);
  EXPECT_THROW(loop_levels(test::make_grid(2, 2, true), 1), InvalidInput);
  try {
    loop_levels(test::make_cube_quads(), 1);
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("triangles"), std::string::npos) << e.what();
  }
  const Mesh tet = test::make_tetrahedron();
  EXPECT_THROW(loop_levels(tet, -1), InvalidInput);
  EXPECT_THROW(loop_levels(tet, 6), InvalidInput);
  EXPECT_THROW(loop_levels(Mesh{}, 1), InvalidInput);
  Mesh cloud;
  cloud.V = tet.V;
  EXPECT_THROW(loop_levels(cloud, 1), InvalidInput);
  EXPECT_THROW(loop_subdivide(tet, {}, Eigen::MatrixXd::Zero(3, 2)), InvalidInput);
  EXPECT_THROW(loop_subdivide(tet, {}, {}, Eigen::VectorXi::Zero(5)), InvalidInput);
  Mesh degenerate = tet;
  degenerate.F(1, 2) = degenerate.F(1, 0);
  EXPECT_THROW(loop_levels(degenerate, 1), InvalidInput);
  // Three triangles on one edge.
  Mesh fin;
  fin.V.resize(5, 3);
  fin.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1;
  fin.F.resize(3, 3);
  fin.F << 0, 1, 2, 1, 0, 3, 0, 1, 4;
  EXPECT_THROW(loop_levels(fin, 1), InvalidInput);
  // Two triangles touching at one vertex only (a bowtie).
  Mesh bowtie;
  bowtie.V.resize(5, 3);
  bowtie.V << 0, 0, 0, 1, 0, 0, 1, 1, 0, -1, 0, 0, -1, -1, 0;
  bowtie.F.resize(2, 3);
  bowtie.F << 0, 1, 2, 0, 3, 4;
  EXPECT_THROW(loop_levels(bowtie, 1), InvalidInput);
  // Neighbours with opposite orientations.
  Mesh flipped = test::make_grid(1, 1, false);
  flipped.F.row(1) << flipped.F(1, 0), flipped.F(1, 2), flipped.F(1, 1);
  flipped.FUV.resize(0, 3);
  flipped.UV.resize(0, 2);
  EXPECT_THROW(loop_levels(flipped, 1), InvalidInput);
  Mesh bad_uv = test::make_grid(2, 2, false);
  bad_uv.FUV(0, 1) = int(bad_uv.UV.rows());
  EXPECT_THROW(loop_levels(bad_uv, 1), InvalidInput);
  Mesh uv_without_faces = test::make_grid(2, 2, false);
  uv_without_faces.FUV.resize(0, 3);
  EXPECT_THROW(loop_levels(uv_without_faces, 1), InvalidInput);
}

TEST(CatmullClark, CountsFollowVPlusEPlusFAndOneQuadPerCorner) {
  Mesh triangle_grid = test::make_grid(3, 2, false);
  const std::vector<std::pair<const char*, Mesh>> meshes = {
      {"quad cube", test::make_cube_quads()},
      {"tetrahedron", test::make_tetrahedron()},
      {"mixed prism", make_prism()},
      {"open quad grid", test::make_grid(3, 2, true)},
      {"open triangle grid", triangle_grid}};
  for (const auto& [name, mesh] : meshes) {
    SCOPED_TRACE(name);
    long V = mesh.V.rows(), E = long(edge_face_counts(mesh.F).size()), F = mesh.F.rows();
    long corners = corner_count(mesh.F), B = boundary_edges(mesh.F);
    const long chi = euler_characteristic(mesh);
    const int loops = boundary_loops(mesh.F, mesh.V.rows());
    for (int levels = 1; levels <= 3; ++levels) {
      // Each level adds a vertex per edge and per face, splits each edge in two, adds one
      // edge per corner and one quad per corner.
      const long previous = V, previous_faces = F;
      V += E + F;
      E = 2 * E + corners;
      F = corners;
      corners = 4 * F;
      B *= 2;
      const SubdivisionResult result = cc_levels(mesh, levels);
      ASSERT_EQ(result.mesh.F.cols(), 4);
      EXPECT_GE(result.mesh.F.minCoeff(), 0) << "every face is a quad";
      EXPECT_EQ(result.mesh.V.rows(), V) << levels << " levels";
      EXPECT_EQ(result.mesh.F.rows(), F) << levels << " levels";
      EXPECT_EQ(long(edge_face_counts(result.mesh.F).size()), E) << levels << " levels";
      EXPECT_EQ(euler_characteristic(result.mesh), chi) << levels << " levels";
      EXPECT_EQ(boundary_edges(result.mesh.F), B) << levels << " levels";
      EXPECT_EQ(boundary_loops(result.mesh.F, result.mesh.V.rows()), loops);
      for (const auto& [edge, faces] : edge_face_counts(result.mesh.F)) ASSERT_LE(faces, 2);
      // Parents: originals their own, edge vertices two earlier vertices, face vertices
      // (-1, -1) with their parent faces in order at the end.
      ASSERT_EQ(result.parents.rows(), V);
      ASSERT_EQ(result.parent_face.size(), V);
      EXPECT_LT(result.parents.maxCoeff(), previous);
      const long first_face_vertex = V - previous_faces;
      for (long v = 0; v < V; ++v) {
        if (v < previous) {
          ASSERT_EQ(result.parents.row(v), Eigen::RowVector2i(int(v), int(v)));
          ASSERT_EQ(result.parent_face[v], -1);
        } else if (v < first_face_vertex) {
          ASSERT_GE(result.parents(v, 0), 0);
          ASSERT_LT(result.parents(v, 0), result.parents(v, 1));
          ASSERT_EQ(result.parent_face[v], -1);
        } else {
          ASSERT_EQ(result.parents.row(v), Eigen::RowVector2i(-1, -1));
          ASSERT_EQ(result.parent_face[v], v - first_face_vertex);
        }
      }
    }
  }
}

TEST(CatmullClark, QuadCubeCountsAndKnownPositions) {
  const Mesh cube = test::make_cube_quads();
  const SubdivisionResult one = cc_levels(cube, 1);
  EXPECT_EQ(one.mesh.V.rows(), 26);
  EXPECT_EQ(one.mesh.F.rows(), 24);
  const SubdivisionResult two = cc_levels(cube, 2);
  EXPECT_EQ(two.mesh.V.rows(), 98);
  EXPECT_EQ(two.mesh.F.rows(), 96);
  // Cube centred at c: a corner (valence 3) moves to c + 5/9 (p - c) (the mean of its face
  // points is c + 1/3 (p - c), of its edge midpoints c + 2/3 (p - c)), an edge point to
  // c + 3/4 (midpoint - c), a face point is the face centre.
  const Eigen::RowVector3d c(0.5, 0.5, 0.5);
  for (int v = 0; v < 8; ++v) {
    EXPECT_NEAR((one.mesh.V.row(v) - (c + 5.0 / 9.0 * (cube.V.row(v) - c))).norm(), 0.0, 1e-15);
  }
  for (int v = 8; v < 20; ++v) {
    const Eigen::RowVector3d mid =
        0.5 * (cube.V.row(one.parents(v, 0)) + cube.V.row(one.parents(v, 1)));
    EXPECT_NEAR((one.mesh.V.row(v) - (c + 0.75 * (mid - c))).norm(), 0.0, 1e-15) << v;
  }
  for (int v = 20; v < 26; ++v) {
    EXPECT_NEAR((one.mesh.V.row(v) - face_centroid(cube, one.parent_face[v])).norm(), 0.0, 1e-15);
    EXPECT_NEAR((one.mesh.V.row(v) - c).norm(), 0.5, 1e-15);
  }
}

TEST(CatmullClark, CubeConvergesToASmoothClosedSymmetricSurface) {
  const Mesh cube = test::make_cube_quads();
  double turn = max_dihedral_turn(cube);
  EXPECT_NEAR(turn, M_PI / 2, 1e-12);
  for (int levels = 1; levels <= 4; ++levels) {
    SCOPED_TRACE(levels);
    const SubdivisionResult result = cc_levels(cube, levels);
    // Inside the cube; only the first level's face points (the face centres) touch it.
    if (levels == 1) {
      EXPECT_EQ(result.mesh.V.minCoeff(), 0.0);
      EXPECT_EQ(result.mesh.V.maxCoeff(), 1.0);
    } else {
      EXPECT_GT(result.mesh.V.minCoeff(), 0.0);
      EXPECT_LT(result.mesh.V.maxCoeff(), 1.0);
    }
    // Closed: every edge has two faces; still a sphere.
    for (const auto& [edge, faces] : edge_face_counts(result.mesh.F)) ASSERT_EQ(faces, 2);
    EXPECT_EQ(euler_characteristic(result.mesh), 2);
    // Every normal points away from the centre.
    for (Eigen::Index f = 0; f < result.mesh.F.rows(); ++f) {
      const Eigen::Vector3d out =
          (face_centroid(result.mesh, f).array() - 0.5).matrix().transpose();
      ASSERT_GT(face_normal(result.mesh, f).dot(out), 0.0) << "face " << f;
    }
    // Invariant under the cube's reflections x -> 1 - x (and y, z) and the swaps of axes.
    std::vector<Eigen::RowVector3d> points;
    for (Eigen::Index v = 0; v < result.mesh.V.rows(); ++v) points.push_back(result.mesh.V.row(v));
    const auto has_point = [&](const Eigen::RowVector3d& p) {
      return std::any_of(points.begin(), points.end(),
                         [&](const Eigen::RowVector3d& q) { return (p - q).norm() < 1e-12; });
    };
    for (const auto& p : points) {
      for (int axis = 0; axis < 3; ++axis) {
        Eigen::RowVector3d mirrored = p;
        mirrored[axis] = 1.0 - p[axis];
        ASSERT_TRUE(has_point(mirrored)) << "axis " << axis;
      }
      ASSERT_TRUE(has_point(Eigen::RowVector3d(p.y(), p.x(), p.z())));
      ASSERT_TRUE(has_point(Eigen::RowVector3d(p.z(), p.y(), p.x())));
    }
    // Smoother each level: the worst turn between neighbouring quads shrinks.
    // On a smooth limit surface the turn halves with the edge length; the first two levels
    // are still cutting the cube's edges, so only the later ones are held to the halving.
    const double finer = max_dihedral_turn(result.mesh);
    EXPECT_LT(finer, turn);
    if (levels >= 3) {
      EXPECT_LT(finer, 0.55 * turn);
    }
    turn = finer;
  }
}

TEST(CatmullClark, PositionsFollowCatmullClarkRulesInTheDocumentedOrder) {
  const std::vector<std::pair<const char*, Mesh>> meshes = {
      {"quad cube", test::make_cube_quads()},
      {"tetrahedron", test::make_tetrahedron()},
      {"mixed prism", make_prism()},
      {"open quad grid", test::make_grid(4, 3, true)},
      {"open triangle grid", test::make_grid(2, 3, false)},
      {"ellipsoid", test::make_ellipsoid(7, 5, 1.0, 0.7, 0.4)}};
  for (const auto& [name, mesh] : meshes) {
    SCOPED_TRACE(name);
    Mesh input = mesh;
    for (int level = 1; level <= 2; ++level) {
      SCOPED_TRACE(level);
      const SubdivisionResult result = cc_levels(input, 1);
      Eigen::MatrixXi parents, quads;
      documented_order(input.F, input.V.rows(), parents, quads);
      EXPECT_EQ(result.parents, parents);
      EXPECT_EQ(result.mesh.F, quads);
      const Eigen::MatrixXd expected = reference_catmull_clark(input);
      ASSERT_EQ(result.mesh.V.rows(), expected.rows());
      EXPECT_LT((result.mesh.V - expected).cwiseAbs().maxCoeff(), 1e-12);
      input = result.mesh;
      input.UV.resize(0, 2);
      input.FUV.resize(0, 4);
    }
  }
}

TEST(CatmullClark, PlanarQuadGridStaysPlanarWithMidpointsAndCentroids) {
  const Mesh grid = test::make_grid(4, 3, true);
  const SubdivisionResult one = cc_levels(grid, 1);
  const Eigen::Index nv = grid.V.rows();
  const auto on_border = [](const Eigen::RowVector3d& p) {
    return std::abs(p.x()) < 1e-12 || std::abs(p.x() - 1) < 1e-12 || std::abs(p.y()) < 1e-12 ||
           std::abs(p.y() - 1) < 1e-12;
  };
  const auto corner_of_square = [](const Eigen::RowVector3d& p) {
    return (std::abs(p.x()) < 1e-12 || std::abs(p.x() - 1) < 1e-12) &&
           (std::abs(p.y()) < 1e-12 || std::abs(p.y() - 1) < 1e-12);
  };
  for (Eigen::Index v = 0; v < one.mesh.V.rows(); ++v) {
    const Eigen::RowVector3d p = one.mesh.V.row(v);
    if (v < nv) {
      // On a regular grid every vertex but the four corners of the square stays put.
      if (!corner_of_square(grid.V.row(v))) {
        EXPECT_NEAR((p - grid.V.row(v)).norm(), 0.0, 1e-15) << "vertex " << v;
      }
    } else if (one.parent_face[v] >= 0) {
      EXPECT_NEAR((p - face_centroid(grid, one.parent_face[v])).norm(), 0.0, 1e-15) << v;
    } else {
      const Eigen::RowVector3d mid =
          0.5 * (grid.V.row(one.parents(v, 0)) + grid.V.row(one.parents(v, 1)));
      EXPECT_NEAR((p - mid).norm(), 0.0, 1e-15) << "vertex " << v;
    }
  }
  // A corner of the square moves by OpenMesh's boundary rule to 2/3 of itself plus 1/6 of
  // each boundary neighbour: (0, 0) with neighbours (1/4, 0), (0, 1/3) -> (1/24, 1/18).
  EXPECT_NEAR((one.mesh.V.row(0) - Eigen::RowVector3d(1.0 / 24, 1.0 / 18, 0)).norm(), 0.0, 1e-15);
  const SubdivisionResult three = cc_levels(grid, 3);
  EXPECT_LT(three.mesh.V.col(2).cwiseAbs().maxCoeff(), 1e-15);
  // Every rule is a convex combination, so the result stays in the square; the border is one
  // loop of 8 * 2 * (4 + 3) edges.
  EXPECT_GE(three.mesh.V.leftCols(2).minCoeff(), 0.0);
  EXPECT_LE(three.mesh.V.leftCols(2).maxCoeff(), 1.0);
  EXPECT_EQ(boundary_edges(three.mesh.F), 8 * 14);
  EXPECT_EQ(boundary_loops(three.mesh.F, three.mesh.V.rows()), 1);
  // Original vertices on the sides keep their positions: the boundary rule is symmetric along
  // a straight side, and the cut corners do not reach them.
  for (Eigen::Index v = 0; v < grid.V.rows(); ++v) {
    if (on_border(grid.V.row(v)) && !corner_of_square(grid.V.row(v))) {
      EXPECT_NEAR((three.mesh.V.row(v) - grid.V.row(v)).norm(), 0.0, 1e-15) << "vertex " << v;
    }
  }
}

TEST(CatmullClark, UvSeamsStaySharp) {
  Mesh grid = test::make_grid(4, 2, true);
  split_uvs_at_half(grid);
  const auto island_uv = [](const Eigen::RowVector3d& p, bool right) {
    return Eigen::RowVector2d(p.x() + (right ? 10.0 : 0.0), p.y());
  };
  // One level: every corner's UV is its island's map of the corner's parent position (the
  // original vertex, the parent edge's midpoint, the parent face's centroid).
  const SubdivisionResult one = cc_levels(grid, 1);
  ASSERT_EQ(one.mesh.FUV.rows(), one.mesh.F.rows());
  ASSERT_EQ(one.mesh.FUV.cols(), 4);
  for (Eigen::Index g = 0; g < one.mesh.F.rows(); ++g) {
    const bool right = face_centroid(one.mesh, g).x() > 0.5;
    for (int k = 0; k < 4; ++k) {
      const int v = one.mesh.F(g, k);
      const Eigen::RowVector3d parent =
          one.parent_face[v] >= 0 ? face_centroid(grid, one.parent_face[v])
                                  : Eigen::RowVector3d(0.5 * (grid.V.row(one.parents(v, 0)) +
                                                              grid.V.row(one.parents(v, 1))));
      EXPECT_NEAR((one.mesh.UV.row(one.mesh.FUV(g, k)) - island_uv(parent, right)).norm(), 0.0,
                  1e-15)
          << "face " << g << " corner " << k;
    }
  }
  // Three levels: vertices on the cut use two UV indices, all others exactly one, and no UV
  // is stored twice.
  const SubdivisionResult three = cc_levels(grid, 3);
  std::vector<std::set<int>> uv_of_vertex(three.mesh.V.rows());
  for (Eigen::Index g = 0; g < three.mesh.F.rows(); ++g)
    for (int k = 0; k < 4; ++k) uv_of_vertex[three.mesh.F(g, k)].insert(three.mesh.FUV(g, k));
  int on_seam = 0;
  long uv_uses = 0;
  for (Eigen::Index v = 0; v < three.mesh.V.rows(); ++v) {
    const bool seam = std::abs(three.mesh.V(v, 0) - 0.5) < 1e-9;
    on_seam += seam ? 1 : 0;
    uv_uses += long(uv_of_vertex[v].size());
    EXPECT_EQ(uv_of_vertex[v].size(), seam ? 2u : 1u) << "vertex " << v;
  }
  EXPECT_EQ(on_seam, 2 * 8 + 1);  // 2 cells tall, 8 segments per cell after 3 levels
  EXPECT_EQ(three.mesh.UV.rows(), uv_uses);
}

TEST(CatmullClark, AttributesAndLabelsFollowTheParents) {
  const Mesh cube = test::make_cube_quads();
  Eigen::MatrixXd weights(8, 2);
  weights << 1, 0, 0.5, 0.5, 0, 1, 0.25, 0.75, 0.8, 0.2, 0.1, 0.9, 0.6, 0.4, 0.3, 0.7;
  Eigen::VectorXi labels(8);
  labels << 4, 4, 4, 4, 9, 9, 2, 9;  // bottom face 4; top face mixed
  Mesh coloured = cube;
  coloured.C = weights.leftCols(1).replicate(1, 3);
  const SubdivisionResult one = catmull_clark_subdivide(coloured, {}, weights, labels);
  ASSERT_EQ(one.vertex_attributes.rows(), 26);
  ASSERT_EQ(one.labels.size(), 26);
  ASSERT_EQ(one.mesh.C.rows(), 26);
  for (int v = 0; v < 8; ++v) {
    EXPECT_EQ(one.vertex_attributes.row(v), weights.row(v));
    EXPECT_EQ(one.labels[v], labels[v]);
  }
  for (int v = 8; v < 20; ++v) {
    const int a = one.parents(v, 0), b = one.parents(v, 1);
    EXPECT_NEAR((one.vertex_attributes.row(v) - 0.5 * (weights.row(a) + weights.row(b))).norm(),
                0.0, 1e-15);
    EXPECT_EQ(one.labels[v], std::min(labels[a], labels[b]));
    EXPECT_NEAR(one.mesh.C(v, 2), one.vertex_attributes(v, 0), 1e-15);
  }
  // Face vertices: the mean of the four corners; the smallest corner label. Known values
  // for the bottom (0 3 2 1) and top (4 5 6 7) faces.
  EXPECT_NEAR((one.vertex_attributes.row(20) - Eigen::RowVector2d(0.4375, 0.5625)).norm(), 0.0,
              1e-15);
  EXPECT_EQ(one.labels[20], 4);
  EXPECT_NEAR((one.vertex_attributes.row(21) - Eigen::RowVector2d(0.45, 0.55)).norm(), 0.0, 1e-15);
  EXPECT_EQ(one.labels[21], 2);
  for (int v = 20; v < 26; ++v) {
    const int f = one.parent_face[v];
    Eigen::RowVector2d mean = Eigen::RowVector2d::Zero();
    int smallest = 1 << 30;
    for (int k = 0; k < 4; ++k) {
      mean += weights.row(cube.F(f, k)) / 4;
      smallest = std::min(smallest, labels[cube.F(f, k)]);
    }
    EXPECT_NEAR((one.vertex_attributes.row(v) - mean).norm(), 0.0, 1e-15);
    EXPECT_EQ(one.labels[v], smallest);
  }
  // Three levels: rows stay partitions of unity, labels stay in the input's set.
  SubdivideOptions three;
  three.levels = 3;
  const SubdivisionResult deeper = catmull_clark_subdivide(cube, three, weights, labels);
  EXPECT_NEAR((deeper.vertex_attributes.rowwise().sum().array() - 1.0).abs().maxCoeff(), 0.0,
              1e-15);
  for (Eigen::Index v = 0; v < deeper.labels.size(); ++v)
    EXPECT_TRUE(deeper.labels[v] == 2 || deeper.labels[v] == 4 || deeper.labels[v] == 9);
  EXPECT_EQ(deeper.labels.head(8), labels);
}

TEST(CatmullClark, RecomputesNormalsAndKeepsIsolatedVertices) {
  Mesh cube = test::make_cube_quads();
  cube.N = vertex_normals(cube.V, cube.F);
  cube.V.conservativeResize(9, 3);
  cube.V.row(8) << 5, 6, 7;
  cube.N.conservativeResize(9, 3);
  cube.N.row(8) << 0, 0, 1;
  const SubdivisionResult result = cc_levels(cube, 2);
  EXPECT_TRUE(result.mesh.V.allFinite());
  EXPECT_EQ(result.mesh.V.row(8), Eigen::RowVector3d(5, 6, 7));
  ASSERT_EQ(result.mesh.N.rows(), result.mesh.V.rows());
  for (Eigen::Index v = 0; v < result.mesh.V.rows(); ++v) {
    if (v == 8) continue;
    EXPECT_NEAR(result.mesh.N.row(v).norm(), 1.0, 1e-12);
    EXPECT_GT(result.mesh.N.row(v).dot((result.mesh.V.row(v).array() - 0.5).matrix().normalized()),
              0.9);
  }
  EXPECT_EQ(cc_levels(test::make_cube_quads(), 1).mesh.N.rows(), 0);
}

TEST(CatmullClark, LevelZeroCopiesTheInput) {
  const Mesh prism = make_prism();
  const SubdivisionResult result = cc_levels(prism, 0);
  EXPECT_EQ(result.mesh.V, prism.V);
  EXPECT_EQ(result.mesh.F, prism.F);
  for (Eigen::Index v = 0; v < prism.V.rows(); ++v) {
    EXPECT_EQ(result.parents.row(v), Eigen::RowVector2i(int(v), int(v)));
    EXPECT_EQ(result.parent_face[v], -1);
  }
}

TEST(CatmullClark, RejectsBadInput) {
  const Mesh cube = test::make_cube_quads();
  EXPECT_THROW(cc_levels(cube, -1), InvalidInput);
  EXPECT_THROW(cc_levels(cube, 6), InvalidInput);
  EXPECT_THROW(cc_levels(Mesh{}, 1), InvalidInput);
  Mesh cloud;
  cloud.V = cube.V;
  EXPECT_THROW(cc_levels(cloud, 1), InvalidInput);
  EXPECT_THROW(catmull_clark_subdivide(cube, {}, Eigen::MatrixXd::Zero(7, 2)), InvalidInput);
  EXPECT_THROW(catmull_clark_subdivide(cube, {}, {}, Eigen::VectorXi::Zero(9)), InvalidInput);
  Eigen::MatrixXd not_finite = Eigen::MatrixXd::Zero(8, 1);
  not_finite(3, 0) = std::nan("");
  EXPECT_THROW(catmull_clark_subdivide(cube, {}, not_finite), InvalidInput);
  Mesh degenerate = cube;
  degenerate.F(2, 3) = degenerate.F(2, 1);
  EXPECT_THROW(cc_levels(degenerate, 1), InvalidInput);
  try {
    cc_levels(degenerate, 1);
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("catmull_clark_subdivide: face 2"), std::string::npos)
        << e.what();
  }
  // A flipped quad: its neighbours' orientations disagree with it.
  Mesh flipped = cube;
  flipped.F.row(1) << 4, 7, 6, 5;
  EXPECT_THROW(cc_levels(flipped, 1), InvalidInput);
  EXPECT_THROW(cc_levels(flipped, 0), InvalidInput);
  // Three quads on one edge.
  Mesh fin;
  fin.V.resize(8, 3);
  fin.V << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 1, -1, 0, 0, -1, 0, 1, 0, 1, 0, 0, 1;
  fin.F.resize(3, 4);
  fin.F << 0, 1, 2, 3, 1, 0, 5, 4, 0, 1, 6, 7;
  EXPECT_THROW(cc_levels(fin, 1), InvalidInput);
  // Two quads touching at one vertex only.
  Mesh bowtie;
  bowtie.V.resize(7, 3);
  bowtie.V << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, -1, 0, 0, -1, -1, 0, 0, -1, 0;
  bowtie.F.resize(2, 4);
  bowtie.F << 0, 1, 2, 3, 0, 4, 5, 6;
  EXPECT_THROW(cc_levels(bowtie, 1), InvalidInput);
  Mesh bad_uv = test::make_grid(2, 2, true);
  bad_uv.FUV(0, 3) = int(bad_uv.UV.rows());
  EXPECT_THROW(cc_levels(bad_uv, 1), InvalidInput);
  Mesh uv_without_faces = test::make_grid(2, 2, true);
  uv_without_faces.FUV.resize(0, 4);
  EXPECT_THROW(cc_levels(uv_without_faces, 1), InvalidInput);
  Mesh grey = cube;
  grey.C = Eigen::MatrixXd::Constant(8, 1, 0.5);
  EXPECT_THROW(cc_levels(grey, 1), InvalidInput);
}

TEST(Subdivide, AutomaticSchemeFollowsTheFaces) {
  const Mesh tet = test::make_tetrahedron();
  const SubdivisionResult triangles = subdivide(tet);
  EXPECT_EQ(triangles.mesh.F.cols(), 3);
  EXPECT_EQ(triangles.mesh.V.rows(), 4 + 6);
  EXPECT_EQ(triangles.mesh.F.rows(), 16);
  // Triangles stored in four columns are still triangles.
  Mesh padded = tet;
  padded.F.conservativeResize(4, 4);
  padded.F.col(3).setConstant(-1);
  EXPECT_EQ(subdivide(padded).mesh.F.rows(), 16);
  const SubdivisionResult quads = subdivide(test::make_cube_quads());
  EXPECT_EQ(quads.mesh.F.cols(), 4);
  EXPECT_EQ(quads.mesh.V.rows(), 26);
  const SubdivisionResult mixed = subdivide(make_prism());
  EXPECT_EQ(mixed.mesh.V.rows(), 6 + 9 + 5);
  EXPECT_EQ(mixed.mesh.F.rows(), 18);
  // An explicit scheme wins: Catmull-Clark on triangles, Loop refuses quads.
  SubdivideOptions cc;
  cc.scheme = SubdivisionScheme::catmull_clark;
  EXPECT_EQ(subdivide(tet, cc).mesh.V.rows(), 4 + 6 + 4);
  SubdivideOptions loop;
  loop.scheme = SubdivisionScheme::loop;
  EXPECT_THROW(subdivide(test::make_cube_quads(), loop), InvalidInput);
  EXPECT_EQ(subdivide(tet, loop).mesh.V, triangles.mesh.V);
}

TEST(CatmullClark, GenericHeadOneLevel) {
  const Mesh head =
      load_mesh(std::string(HEAD_RECON_SOURCE_DIR) + "/blend_templates/generic_head.obj");
  ASSERT_EQ(head.F.cols(), 4);
  ASSERT_GE(head.F.minCoeff(), 0) << "the generic head is all quads";
  const long V = head.V.rows(), E = long(edge_face_counts(head.F).size()), F = head.F.rows();
  const int loops = boundary_loops(head.F, head.V.rows());
  EXPECT_EQ(loops, 1) << "the neck opening";

  const auto start = std::chrono::steady_clock::now();
  const SubdivisionResult result = catmull_clark_subdivide(head);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cout << "[ timing   ] Catmull-Clark of the generic head (" << V << " vertices, " << F
            << " quads -> " << result.mesh.V.rows() << " vertices, " << result.mesh.F.rows()
            << " quads): " << seconds << " s\n";

  EXPECT_EQ(result.mesh.V.rows(), V + E + F);
  EXPECT_EQ(result.mesh.F.rows(), 4 * F);
  ASSERT_EQ(result.mesh.F.cols(), 4);
  EXPECT_GE(result.mesh.F.minCoeff(), 0);
  EXPECT_EQ(boundary_loops(result.mesh.F, result.mesh.V.rows()), loops);
  EXPECT_EQ(boundary_edges(result.mesh.F), 2 * boundary_edges(head.F));
  EXPECT_EQ(euler_characteristic(result.mesh), euler_characteristic(head));
  Mesh plain = head;
  plain.UV.resize(0, 2);
  plain.FUV.resize(0, 4);
  EXPECT_LT((result.mesh.V - reference_catmull_clark(plain)).cwiseAbs().maxCoeff(), 1e-12);

  // UV seams: every original vertex keeps its number of distinct UV indices.
  ASSERT_TRUE(head.has_uvs());
  ASSERT_EQ(result.mesh.FUV.rows(), result.mesh.F.rows());
  const auto uv_counts = [](const Mesh& m, Eigen::Index vertices) {
    std::vector<std::set<int>> uvs(vertices);
    for (Eigen::Index f = 0; f < m.F.rows(); ++f)
      for (int k = 0; k < face_size(m.F, f); ++k) uvs[m.F(f, k)].insert(m.FUV(f, k));
    std::vector<size_t> counts;
    for (const auto& s : uvs) counts.push_back(s.size());
    return counts;
  };
  const std::vector<size_t> before = uv_counts(head, V), after = uv_counts(result.mesh, V + E + F);
  for (long v = 0; v < V; ++v) ASSERT_EQ(after[v], before[v]) << "vertex " << v;
  EXPECT_GT(std::count_if(before.begin(), before.end(), [](size_t n) { return n > 1; }), 0)
      << "the generic head has UV seams";
}
