#include "head_recon/fill_holes.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <utility>
#include <vector>

#include "head_recon/exceptions.h"
#include "helpers/meshes.h"

using namespace head_recon;
using namespace head_recon::test;

namespace {

// Largest and mean | |v| - r | over the given rows of V.
std::pair<double, double> sphere_error(const Eigen::MatrixXd& V, double r, Eigen::Index first = 0) {
  double worst = 0.0, sum = 0.0;
  for (Eigen::Index v = first; v < V.rows(); ++v) {
    const double e = std::abs(V.row(v).norm() - r);
    worst = std::max(worst, e);
    sum += e;
  }
  return {worst, V.rows() > first ? sum / double(V.rows() - first) : 0.0};
}

// Removes the triangles whose centroid lies within `angle` radians of each unit direction,
// then the vertices no longer used (order kept).
Mesh cut_holes(const Mesh& mesh, const std::vector<Eigen::Vector3d>& directions, double angle) {
  std::vector<int> keep_faces;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) c += mesh.V.row(mesh.F(f, k)).transpose() / 3.0;
    bool cut = false;
    for (const auto& d : directions)
      cut = cut || std::acos(std::clamp(c.normalized().dot(d.normalized()), -1.0, 1.0)) < angle;
    if (!cut) keep_faces.push_back(int(f));
  }
  std::vector<int> new_index(mesh.V.rows(), -1);
  for (int f : keep_faces)
    for (int k = 0; k < 3; ++k) new_index[mesh.F(f, k)] = 0;
  int count = 0;
  for (auto& i : new_index)
    if (i == 0) i = count++;
  Mesh out;
  out.V.resize(count, 3);
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v)
    if (new_index[v] >= 0) out.V.row(new_index[v]) = mesh.V.row(v);
  out.F.resize(keep_faces.size(), 3);
  for (size_t f = 0; f < keep_faces.size(); ++f)
    for (int k = 0; k < 3; ++k) out.F(f, k) = new_index[mesh.F(keep_faces[f], k)];
  return out;
}

// V - E + F of a triangle mesh.
Eigen::Index euler_characteristic(const Mesh& mesh) {
  const Eigen::MatrixXi T = triangulate(mesh.F);
  std::set<std::pair<int, int>> edges;
  for (Eigen::Index t = 0; t < T.rows(); ++t)
    for (int k = 0; k < 3; ++k) {
      const int a = T(t, k), b = T(t, (k + 1) % 3);
      edges.insert({std::min(a, b), std::max(a, b)});
    }
  return mesh.V.rows() - Eigen::Index(edges.size()) + T.rows();
}

void expect_original_kept(const Mesh& before, const Mesh& after) {
  ASSERT_GE(after.V.rows(), before.V.rows());
  ASSERT_GE(after.F.rows(), before.F.rows());
  EXPECT_EQ(after.V.topRows(before.V.rows()), before.V);
  EXPECT_EQ(after.F.topRows(before.F.rows()), before.F);
}

}  // namespace

TEST(FillHoles, ClosesEveryHoleOfAClosedSphere) {
  const Mesh sphere = make_icosphere(3, 1.0);  // edge length about 0.1
  const Mesh holed = cut_holes(sphere, {{1, 0, 0}, {0, 1, 0.3}, {-0.5, -0.5, -1}}, 0.3);
  ASSERT_EQ(boundary_loops(holed).size(), 3u);
  FillHolesOptions options;
  options.keep_longest_loop_open = false;
  const FillHolesResult result = fill_holes(holed, options);
  validate_mesh(result.mesh, "filled");
  expect_original_kept(holed, result.mesh);
  EXPECT_EQ(result.loops_left_open, 0);
  ASSERT_EQ(result.filled.size(), 3u);
  EXPECT_TRUE(boundary_loops(result.mesh).empty());
  EXPECT_EQ(euler_characteristic(result.mesh), 2);  // a closed sphere again

  Eigen::Index added_v = 0, added_f = 0, edges = 0;
  for (const auto& hole : result.filled) {
    added_v += hole.added_vertices;
    added_f += hole.added_triangles;
    edges += hole.boundary_edges;
    // A disc patch with b border edges and i inner vertices has b + 2 i - 2 triangles.
    EXPECT_EQ(hole.added_triangles, hole.boundary_edges + 2 * hole.added_vertices - 2);
    EXPECT_GT(hole.area, 0.0);
  }
  EXPECT_EQ(added_v, result.mesh.V.rows() - holed.V.rows());
  EXPECT_EQ(added_f, result.mesh.F.rows() - holed.F.rows());
  EXPECT_EQ(sphere.V.rows() - holed.V.rows() > 0, true);
  EXPECT_GT(added_v, 0);  // refined, not just the border's triangulation
  // Fairing brings the new vertices towards the sphere, from the border's plane.
  options.fair = false;
  const FillHolesResult flat = fill_holes(holed, options);
  ASSERT_EQ(flat.mesh.V.rows(), result.mesh.V.rows());
  const auto [worst, mean] = sphere_error(result.mesh.V, 1.0, holed.V.rows());
  const auto [flat_worst, flat_mean] = sphere_error(flat.mesh.V, 1.0, holed.V.rows());
  EXPECT_GT(flat_worst, 0.02);
  EXPECT_LT(worst, 0.5 * flat_worst);
  EXPECT_LT(mean, 0.5 * flat_mean);
}

TEST(FillHoles, FairingContinuesTheSurface) {
  const Mesh sphere = make_icosphere(3, 1.0);
  const Mesh holed = cut_holes(sphere, {{0, 0, 1}}, 0.45);  // a large cap, sagitta about 0.1
  FillHolesOptions options;
  options.keep_longest_loop_open = false;
  options.max_hole_edges = 1000;
  const FillHolesResult faired = fill_holes(holed, options);
  options.fair = false;
  const FillHolesResult flat = fill_holes(holed, options);
  ASSERT_EQ(flat.filled.size(), 1u);
  const auto faired_error = sphere_error(faired.mesh.V, 1.0, holed.V.rows());
  const auto flat_error = sphere_error(flat.mesh.V, 1.0, holed.V.rows());
  EXPECT_GT(flat_error.first, 0.05);  // the unfaired patch lies in the border's plane
  EXPECT_LT(faired_error.first, 0.1 * flat_error.first);
  EXPECT_LT(faired_error.second, 0.1 * flat_error.second);
  // The faired patch's area matches the area of the triangles cut out (the flat one's is
  // smaller by the cap's curvature, about 3 percent here).
  auto area_of = [](const Mesh& m) {
    double area = 0.0;
    for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
      const Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
      area += 0.5 * (b - a).cross(c - a).norm();
    }
    return area;
  };
  const double removed = area_of(sphere) - area_of(holed);
  EXPECT_NEAR(faired.filled[0].area, removed, 0.01 * removed);
  EXPECT_LT(flat.filled[0].area, 0.98 * removed);
  EXPECT_LT(flat.filled[0].area, faired.filled[0].area);
}

TEST(FillHoles, OuterBorderOfAnOpenScanStaysOpen) {
  // The front of a sphere (z > -0.2) with two small holes, like a face scan with eyes open.
  const Mesh sphere = make_icosphere(3, 1.0);
  Mesh front = cut_holes(sphere, {{0, 0, -1}}, std::acos(-0.2) - 0.0);
  front = cut_holes(front, {{0.4, 0.3, 1}, {-0.4, 0.3, 1}}, 0.12);
  const auto loops_before = boundary_loops(front);
  ASSERT_EQ(loops_before.size(), 3u);
  size_t border = 0;
  for (size_t l = 1; l < loops_before.size(); ++l)
    if (loops_before[l].size() > loops_before[border].size()) border = l;

  const FillHolesResult result = fill_holes(front);  // defaults: the longest loop stays open
  expect_original_kept(front, result.mesh);
  EXPECT_EQ(result.filled.size(), 2u);
  EXPECT_EQ(result.loops_left_open, 1);
  const auto loops_after = boundary_loops(result.mesh);
  ASSERT_EQ(loops_after.size(), 1u);
  EXPECT_EQ(std::set<int>(loops_after[0].begin(), loops_after[0].end()),
            std::set<int>(loops_before[border].begin(), loops_before[border].end()));
  const auto [worst, mean] = sphere_error(result.mesh.V, 1.0, front.V.rows());
  EXPECT_LT(worst, 0.01);
}

TEST(FillHoles, LoopsLongerThanTheLimitStayOpen) {
  const Mesh sphere = make_icosphere(3, 1.0);
  const Mesh holed = cut_holes(sphere, {{1, 0, 0}, {-1, 0, 0}}, 0.3);
  const auto loops = boundary_loops(holed);
  ASSERT_EQ(loops.size(), 2u);
  FillHolesOptions options;
  options.keep_longest_loop_open = false;
  options.max_hole_edges = Eigen::Index(std::min(loops[0].size(), loops[1].size())) - 1;
  const FillHolesResult result = fill_holes(holed, options);
  EXPECT_TRUE(result.filled.empty());
  EXPECT_EQ(result.loops_left_open, 2);
  EXPECT_EQ(result.mesh.V, holed.V);
  EXPECT_EQ(result.mesh.F, holed.F);
}

TEST(FillHoles, QuadMeshGetsPaddedTriangles) {
  Mesh cube = make_cube_quads();
  const Eigen::MatrixXi all = cube.F;
  cube.F = all.topRows(5);  // one face missing: a hole of 4 edges
  FillHolesOptions options;
  options.keep_longest_loop_open = false;
  options.refine = 0;
  const FillHolesResult result = fill_holes(cube, options);
  ASSERT_EQ(result.filled.size(), 1u);
  EXPECT_EQ(result.filled[0].boundary_edges, 4);
  EXPECT_EQ(result.filled[0].added_vertices, 0);
  EXPECT_EQ(result.filled[0].added_triangles, 2);
  EXPECT_NEAR(result.filled[0].area, 1.0, 1e-12);  // the unit square
  expect_original_kept(cube, result.mesh);
  ASSERT_EQ(result.mesh.F.cols(), 4);
  ASSERT_EQ(result.mesh.F.rows(), 7);
  EXPECT_EQ(result.mesh.F(5, 3), -1);
  EXPECT_EQ(result.mesh.F(6, 3), -1);
  EXPECT_TRUE(boundary_loops(result.mesh).empty());
}

TEST(FillHoles, PlanarHoleStaysFlatAndCarriesColoursAndUvs) {
  Mesh grid = make_grid(12, 12, false);  // cell 1/12, UV = (x, y)
  // Remove the 4 by 4 cells around (0.5, 0.5) (a hole of 16 edges); colours = (x, y, 0).
  std::vector<int> keep;
  for (Eigen::Index f = 0; f < grid.F.rows(); ++f) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) c += grid.V.row(grid.F(f, k)).transpose() / 3.0;
    if (std::abs(c.x() - 0.5) > 1.0 / 6.0 || std::abs(c.y() - 0.5) > 1.0 / 6.0)
      keep.push_back(int(f));
  }
  Mesh holed = grid;
  holed.F.resize(keep.size(), 3);
  holed.FUV.resize(keep.size(), 3);
  for (size_t f = 0; f < keep.size(); ++f) {
    holed.F.row(f) = grid.F.row(keep[f]);
    holed.FUV.row(f) = grid.FUV.row(keep[f]);
  }
  holed.C = Eigen::MatrixXd::Zero(grid.V.rows(), 3);
  holed.C.leftCols(2) = grid.V.leftCols(2);
  holed.N = vertex_normals(holed.V, holed.F);
  ASSERT_EQ(boundary_loops(holed).size(), 2u);  // the grid's border and the hole

  const FillHolesResult result = fill_holes(holed);
  ASSERT_EQ(result.filled.size(), 1u);
  EXPECT_EQ(result.filled[0].boundary_edges, 16);
  EXPECT_NEAR(result.filled[0].area, 4.0 / 36.0, 1e-9);  // the square, exactly
  const Mesh& mesh = result.mesh;
  validate_mesh(mesh, "filled");
  expect_original_kept(holed, mesh);
  EXPECT_EQ(mesh.UV.topRows(holed.UV.rows()), holed.UV);
  EXPECT_EQ(mesh.FUV.topRows(holed.FUV.rows()), holed.FUV);
  ASSERT_EQ(mesh.C.rows(), mesh.V.rows());
  ASSERT_EQ(mesh.N.rows(), mesh.V.rows());
  ASSERT_EQ(mesh.FUV.rows(), mesh.F.rows());
  const double cell = 1.0 / 12.0;
  for (Eigen::Index v = holed.V.rows(); v < mesh.V.rows(); ++v) {
    EXPECT_NEAR(mesh.V(v, 2), 0.0, 1e-12);
    EXPECT_LT(std::abs(mesh.V(v, 0) - 0.5), 2.0 * cell);
    EXPECT_LT(std::abs(mesh.V(v, 1) - 0.5), 2.0 * cell);
    EXPECT_NEAR(std::abs(mesh.N(v, 2)), 1.0, 1e-12);
    EXPECT_NEAR(mesh.C(v, 0), mesh.V(v, 0), 0.25 * cell);
    EXPECT_NEAR(mesh.C(v, 1), mesh.V(v, 1), 0.25 * cell);
  }
  for (Eigen::Index f = holed.F.rows(); f < mesh.F.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const Eigen::RowVector2d uv = mesh.UV.row(mesh.FUV(f, k));
      EXPECT_LT((uv - mesh.V.row(mesh.F(f, k)).head<2>()).norm(), 0.25 * cell);
    }
  }
}

TEST(FillHoles, NonManifoldBoundaryIsLeftOpen) {
  // Two holes that touch at one vertex: every loop through it is skipped, nothing crashes.
  const Mesh grid = make_grid(4, 4, false);
  auto in_cell = [&](Eigen::Index f, double x, double y) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) c += grid.V.row(grid.F(f, k)).transpose() / 3.0;
    return c.x() > x && c.x() < x + 0.25 && c.y() > y && c.y() < y + 0.25;
  };
  std::vector<int> keep;
  for (Eigen::Index f = 0; f < grid.F.rows(); ++f)
    if (!in_cell(f, 0.25, 0.25) && !in_cell(f, 0.5, 0.5)) keep.push_back(int(f));
  Mesh holed;
  holed.V = grid.V;
  holed.F.resize(keep.size(), 3);
  for (size_t f = 0; f < keep.size(); ++f) holed.F.row(f) = grid.F.row(keep[f]);
  ASSERT_EQ(holed.F.rows(), grid.F.rows() - 4);

  FillHolesOptions options;
  options.keep_longest_loop_open = false;
  const FillHolesResult result = fill_holes(holed, options);
  // The grid's border is manifold and gets closed; the bow tie is left open.
  const auto loops = boundary_loops(holed);
  EXPECT_EQ(result.loops_left_open, Eigen::Index(loops.size()) - 1);
  EXPECT_GE(result.loops_left_open, 1);
  ASSERT_EQ(result.filled.size(), 1u);
  EXPECT_EQ(result.filled[0].boundary_edges, 16);
  expect_original_kept(holed, result.mesh);
}

TEST(FillHoles, BadMeshesThrowInvalidInput) {
  Mesh cloud;
  cloud.V = Eigen::MatrixXd::Random(10, 3);
  EXPECT_THROW(fill_holes(cloud), InvalidInput);
  Mesh mesh = make_icosphere(1);
  mesh.V(3, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(fill_holes(mesh), InvalidInput);
  mesh = make_icosphere(1);
  mesh.F(0, 0) = int(mesh.V.rows());
  EXPECT_THROW(fill_holes(mesh), InvalidInput);
  mesh = make_icosphere(1);
  FillHolesOptions options;
  options.max_hole_edges = 2;
  EXPECT_THROW(fill_holes(mesh, options), InvalidInput);
  options.max_hole_edges = 1001;
  EXPECT_THROW(fill_holes(mesh, options), InvalidInput);
  options = {};
  options.refine = -1;
  EXPECT_THROW(fill_holes(mesh, options), InvalidInput);
  // A closed mesh has nothing to fill.
  const FillHolesResult closed = fill_holes(make_icosphere(1));
  EXPECT_TRUE(closed.filled.empty());
  EXPECT_EQ(closed.loops_left_open, 0);
}
