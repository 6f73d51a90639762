#include "head_recon/reconstruct.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "head_recon/exceptions.h"
#include "head_recon/fill_holes.h"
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

TEST(Reconstruct, CellFactorCoarsensTheAutomaticDepthOnly) {
  Eigen::MatrixXd N;
  const Eigen::MatrixXd P = sphere_points(3000, 1.0, -1.0, &N);  // extent 2: Poisson's cube 2.2
  ReconstructOptions options;
  options.target_resolution = 0.04;  // 2.2 / 2^6 = 0.034
  options.threads = 1;
  EXPECT_EQ(reconstruct_surface(P, N, options).depth, 6);
  options.cell_factor = 2.0;  // cells up to 0.08: 2.2 / 2^5 = 0.069
  EXPECT_EQ(reconstruct_surface(P, N, options).depth, 5);
  options.depth = 7;  // a given depth stays
  EXPECT_EQ(reconstruct_surface(P, N, options).depth, 7);
  for (const double bad : {0.0, -1.0, std::numeric_limits<double>::infinity()}) {
    options.cell_factor = bad;
    EXPECT_THROW(reconstruct_surface(P, N, options), InvalidInput) << bad;
  }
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
