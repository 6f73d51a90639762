#include "head_recon/reconstruct.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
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

// Points on a Fibonacci lattice of the sphere of radius r about the origin (outward unit
// normals in *normals); with min_z > -1 only the cap z > min_z * r (a scan from +z).
Eigen::MatrixXd sphere_points(int count, double r, double min_z, Eigen::MatrixXd* normals) {
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  std::vector<Eigen::Vector3d> kept;
  for (int i = 0; i < count; ++i) {
    const double z = 1.0 - 2.0 * (i + 0.5) / count;
    const double rho = std::sqrt(1.0 - z * z);
    const Eigen::Vector3d n(rho * std::cos(golden * i), rho * std::sin(golden * i), z);
    if (z > min_z) kept.push_back(n);
  }
  Eigen::MatrixXd P(kept.size(), 3);
  if (normals) normals->resize(kept.size(), 3);
  for (size_t i = 0; i < kept.size(); ++i) {
    P.row(i) = r * kept[i].transpose();
    if (normals) normals->row(i) = kept[i].transpose();
  }
  return P;
}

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

TEST(Reconstruct, DepthIsTheSmallestWhoseCellMeetsTheResolution) {
  // Cube side 1.1 * extent; cell at depth d is 1.1 / 2^d for extent 1.
  EXPECT_EQ(poisson_depth_for_resolution(1.0, 1.1 / 128.0, 10), 7);
  EXPECT_EQ(poisson_depth_for_resolution(1.0, 1.1 / 128.0 * 0.999, 10), 8);
  EXPECT_EQ(poisson_depth_for_resolution(1.0, 1.1 / 64.0 * 1.001, 10), 6);
  EXPECT_EQ(poisson_depth_for_resolution(1.0, 0.5, 10), 5);    // clamped up to 5
  EXPECT_EQ(poisson_depth_for_resolution(1.0, 1e-6, 10), 10);  // never finer than max_depth
  EXPECT_EQ(poisson_depth_for_resolution(1.0, 1e-6, 4), 4);
  EXPECT_THROW(poisson_depth_for_resolution(0.0, 0.1, 10), InvalidInput);
  EXPECT_THROW(poisson_depth_for_resolution(1.0, 0.0, 10), InvalidInput);

  // Sphere of radius 1: extent 2, resolution 0.05 -> 2.2 / 2^d <= 0.05 first at d = 6.
  Eigen::MatrixXd N;
  const Eigen::MatrixXd P = sphere_points(1500, 1.0, -1.0, &N);
  ReconstructOptions options;
  options.target_resolution = 0.05;
  options.threads = 1;
  EXPECT_EQ(reconstruct_surface(P, N, options).depth, 6);
}

TEST(Reconstruct, DefaultResolutionGivesDepthEightForAFaceSizedScan) {
  // The front of a head-sized ellipsoid (0.15 by 0.19 by 0.115 m, diagonal 0.27 m): the
  // default resolution, diagonal / 200 = 1.34 mm, is first met by the 0.21 m / 2^8 =
  // 0.82 mm cells of depth 8 (depth 7's are 1.63 mm).
  Eigen::MatrixXd P = sphere_points(2000, 1.0, 0.0, nullptr);
  P = P * Eigen::Vector3d(0.075, 0.095, 0.115).asDiagonal();
  ReconstructOptions options;
  options.threads = 1;
  EXPECT_EQ(reconstruct_surface(P, Eigen::MatrixXd(), options).depth, 8);
}

TEST(Reconstruct, MoreThreadsThanTheHardwareAreNotUsed) {
  Eigen::MatrixXd N;
  const Eigen::MatrixXd P = sphere_points(3000, 1.0, -1.0, &N);
  ReconstructOptions options;
  options.depth = 6;
  options.threads = 64;  // Open3D 0.16 itself crashes when asked for more than the hardware
  const ReconstructResult result = reconstruct_surface(P, N, options);
  validate_mesh(result.mesh, "reconstructed");
  ASSERT_GT(result.mesh.F.rows(), 500);
  const auto [worst, mean] = sphere_error(result.mesh.V, 1.0);
  EXPECT_LT(worst, 0.034);
  EXPECT_LT(mean, 0.01);
}

TEST(Reconstruct, FullSphereWithGivenNormals) {
  Eigen::MatrixXd N;
  const Eigen::MatrixXd P = sphere_points(3000, 1.0, -1.0, &N);
  ReconstructOptions options;
  options.depth = 6;    // finest cell 2.2 / 64 = 0.034
  options.threads = 1;  // small clouds: threads only add synchronisation
  const ReconstructResult result = reconstruct_surface(P, N, options);
  validate_mesh(result.mesh, "reconstructed");
  ASSERT_GT(result.mesh.F.rows(), 500);
  const auto [worst, mean] = sphere_error(result.mesh.V, 1.0);
  EXPECT_LT(worst, 0.034);
  EXPECT_LT(mean, 0.01);
  // Triangles face outwards: vertex normals agree with the radial direction.
  double agreement = 0.0;
  for (Eigen::Index v = 0; v < result.mesh.V.rows(); ++v)
    agreement += result.mesh.N.row(v).dot(result.mesh.V.row(v).normalized());
  EXPECT_GT(agreement / double(result.mesh.V.rows()), 0.95);
  // Every vertex of a closed sphere lies near the samples: none is trimmed as far.
  EXPECT_EQ(result.removed_far, 0);
}

TEST(Reconstruct, DenseCloudIsMergedPerFinestCellAndFitsAsClosely) {
  Eigen::MatrixXd N;
  const Eigen::MatrixXd P = sphere_points(40000, 1.0, -1.0, &N);  // spacing about 0.018
  ReconstructOptions options;
  options.depth = 6;  // finest cell 0.034: about four samples per cell
  options.threads = 1;
  const ReconstructResult merged = reconstruct_surface(P, N, options);
  options.merge_fraction = 0.0;
  const ReconstructResult all = reconstruct_surface(P, N, options);
  EXPECT_EQ(all.merged_points, P.rows());
  EXPECT_LT(merged.merged_points, P.rows() / 2);
  EXPECT_GT(merged.merged_points, P.rows() / 8);
  const auto [worst_merged, mean_merged] = sphere_error(merged.mesh.V, 1.0);
  const auto [worst_all, mean_all] = sphere_error(all.mesh.V, 1.0);
  EXPECT_LT(worst_merged, 0.034);
  EXPECT_LT(mean_merged, 0.01);
  EXPECT_LT(mean_merged, 1.5 * mean_all + 1e-3);
  options.merge_fraction = 1.5;
  EXPECT_THROW(reconstruct_surface(P, N, options), InvalidInput);
}

TEST(Reconstruct, FullSphereWithEstimatedConsistentNormals) {
  const Eigen::MatrixXd P = sphere_points(3000, 2.0, -1.0, nullptr);
  ReconstructOptions options;
  options.depth = 6;
  options.orientation = NormalOrientation::consistent;
  options.threads = 1;
  const ReconstructResult result = reconstruct_surface(P, Eigen::MatrixXd(), options);
  const auto [worst, mean] = sphere_error(result.mesh.V, 2.0);
  EXPECT_LT(worst, 0.068);  // one finest cell: 4.4 / 64
  EXPECT_LT(mean, 0.02);
  double agreement = 0.0;
  for (Eigen::Index v = 0; v < result.mesh.V.rows(); ++v)
    agreement += result.mesh.N.row(v).dot(result.mesh.V.row(v).normalized());
  EXPECT_GT(agreement / double(result.mesh.V.rows()), 0.95);
}

TEST(Reconstruct, FrontOnlyScanDoesNotInventABack) {
  // The cap z > 0.1 seen from +z, normals estimated and oriented towards the scanner.
  const Eigen::MatrixXd P = sphere_points(4000, 1.0, 0.1, nullptr);
  ReconstructOptions options;
  options.depth = 6;
  options.target_resolution = 0.02;  // trim distance 3 * max(0.02, spacing)
  options.threads = 1;
  const ReconstructResult result = reconstruct_surface(P, Eigen::MatrixXd(), options);
  const Mesh& mesh = result.mesh;
  ASSERT_GT(mesh.F.rows(), 200);
  EXPECT_GT(result.removed_far, 0);  // Poisson closed the surface behind the cap
  double spacing = 0.0;
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    double nearest = std::numeric_limits<double>::infinity();
    for (Eigen::Index j = 0; j < P.rows(); ++j)
      if (j != i) nearest = std::min(nearest, (P.row(i) - P.row(j)).squaredNorm());
    spacing += std::sqrt(nearest);
  }
  spacing /= double(P.rows());
  const double trim = 3.0 * std::max(0.02, spacing);
  // Over the data the surface is the sphere; beyond the rim Poisson may flare out, but never
  // by more than the trim distance.
  double worst_over_data = 0.0, sum_over_data = 0.0;
  int over_data = 0;
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
    double nearest = std::numeric_limits<double>::infinity();
    for (Eigen::Index j = 0; j < P.rows(); ++j)
      nearest = std::min(nearest, (mesh.V.row(v) - P.row(j)).norm());
    ASSERT_LE(nearest, trim + 1e-9) << "vertex " << v << " is far from the scan";
    ASSERT_GT(mesh.V(v, 2), 0.1 - trim);
    const double error = std::abs(mesh.V.row(v).norm() - 1.0);
    ASSERT_LT(error, trim);
    if (nearest < spacing) {
      worst_over_data = std::max(worst_over_data, error);
      sum_over_data += error;
      ++over_data;
    }
  }
  ASSERT_GT(over_data, mesh.V.rows() / 2);
  EXPECT_LT(worst_over_data, 0.034);  // one finest cell, 2.2 / 64
  EXPECT_LT(sum_over_data / over_data, 0.01);
  // An open cap: its rim is a boundary loop, normals face the scanner.
  EXPECT_GE(boundary_loops(mesh).size(), 1u);
  double towards = 0.0;
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v)
    towards += mesh.N.row(v).dot(mesh.V.row(v).normalized());
  EXPECT_GT(towards / double(mesh.V.rows()), 0.9);
}

TEST(Reconstruct, BadPointCloudsThrowInvalidInput) {
  Eigen::MatrixXd N;
  const Eigen::MatrixXd P = sphere_points(500, 1.0, -1.0, &N);
  EXPECT_THROW(reconstruct_surface(P.topRows(99)), InvalidInput);
  Eigen::MatrixXd bad = P;
  bad(7, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(reconstruct_surface(bad), InvalidInput);
  bad(7, 1) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(reconstruct_surface(bad), InvalidInput);
  EXPECT_THROW(reconstruct_surface(P, N.topRows(10)), InvalidInput);
  EXPECT_THROW(reconstruct_surface(P.leftCols(2)), InvalidInput);
  Eigen::MatrixXd flat = P;
  flat.col(2).setZero();
  EXPECT_THROW(reconstruct_surface(flat), InvalidInput);
  Eigen::MatrixXd line = Eigen::MatrixXd::Zero(200, 3);
  line.col(0).setLinSpaced(200, 0.0, 1.0);
  line.col(1) = 2.0 * line.col(0);
  EXPECT_THROW(reconstruct_surface(line), InvalidInput);
  ReconstructOptions options;
  options.depth = 11;
  EXPECT_THROW(reconstruct_surface(P, N, options), InvalidInput);
  options = {};
  options.density_trim_quantile = 1.0;
  EXPECT_THROW(reconstruct_surface(P, N, options), InvalidInput);
}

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

TEST(Reconstruct, DropOutBecomesAHoleThatFillHolesCloses) {
  // A front-only scan with a drop-out (no points within 0.35 of a spot on the cap): Poisson
  // bridges it, the distance trim reopens it, fill_holes closes it and keeps the rim open.
  const Eigen::MatrixXd all = sphere_points(4000, 1.0, 0.1, nullptr);
  const Eigen::Vector3d spot = Eigen::Vector3d(0.3, 0.0, 1.0).normalized();
  std::vector<int> kept;
  for (Eigen::Index i = 0; i < all.rows(); ++i)
    if ((all.row(i).transpose() - spot).norm() > 0.35) kept.push_back(int(i));
  Eigen::MatrixXd P(kept.size(), 3);
  for (size_t i = 0; i < kept.size(); ++i) P.row(i) = all.row(kept[i]);
  ReconstructOptions options;
  options.depth = 6;
  options.target_resolution = 0.02;
  options.threads = 1;
  const Mesh scan = reconstruct_surface(P, Eigen::MatrixXd(), options).mesh;
  for (Eigen::Index v = 0; v < scan.V.rows(); ++v)
    ASSERT_GT((scan.V.row(v).transpose() - spot).norm(), 0.1) << "the drop-out was bridged";
  const auto loops = boundary_loops(scan);
  ASSERT_GE(loops.size(), 2u);

  const FillHolesResult result = fill_holes(scan);
  expect_original_kept(scan, result.mesh);
  ASSERT_GE(result.filled.size(), 1u);
  bool spot_covered = false;
  for (Eigen::Index v = scan.V.rows(); v < result.mesh.V.rows(); ++v)
    spot_covered = spot_covered || (result.mesh.V.row(v).transpose() - spot).norm() < 0.1;
  EXPECT_TRUE(spot_covered);
  EXPECT_EQ(boundary_loops(result.mesh).size(), 1u);  // only the rim
  EXPECT_EQ(Eigen::Index(result.filled.size()) + result.loops_left_open,
            Eigen::Index(loops.size()));
  const auto [worst, mean] = sphere_error(result.mesh.V, 1.0, scan.V.rows());
  EXPECT_LT(worst, 0.034);  // one finest Poisson cell
}
