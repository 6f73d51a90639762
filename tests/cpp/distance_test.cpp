#include "head_recon/distance.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

#include "head_recon/exceptions.h"
#include "helpers/meshes.h"

using namespace head_recon;

namespace {

const double kInf = std::numeric_limits<double>::infinity();

// The mesh moved by `offset` along its area-weighted vertex normals.
Mesh offset_along_normals(const Mesh& m, double offset) {
  Mesh out = m;
  out.V += offset * vertex_normals(m.V, m.F);
  return out;
}

}  // namespace

TEST(Distance, StatsOfOneToHundred) {
  std::vector<double> values(100);
  std::iota(values.begin(), values.end(), 1.0);
  std::shuffle(values.begin(), values.end(), std::mt19937(2));
  const Eigen::VectorXd d = Eigen::Map<Eigen::VectorXd>(values.data(), 100);
  const DistanceStats stats = distance_stats(d);
  EXPECT_EQ(stats.count, 100);
  EXPECT_DOUBLE_EQ(stats.mean, 50.5);
  EXPECT_DOUBLE_EQ(stats.rms, std::sqrt(338350.0 / 100.0));  // sum of k^2 for k = 1..100
  EXPECT_DOUBLE_EQ(stats.p95, 95.0);
  EXPECT_DOUBLE_EQ(stats.max, 100.0);
}

TEST(Distance, P95IsTheNearestRank) {
  for (const int n : {1, 2, 19, 20, 21, 40, 60, 1000}) {
    std::vector<double> values(static_cast<std::size_t>(n));
    std::iota(values.begin(), values.end(), 1.0);
    std::shuffle(values.begin(), values.end(), std::mt19937(n));
    const Eigen::VectorXd d = Eigen::Map<Eigen::VectorXd>(values.data(), n);
    // The value of rank ceil(0.95 n) among 1..n is that rank itself.
    EXPECT_EQ(distance_stats(d).p95, static_cast<double>((95 * n + 99) / 100)) << "n = " << n;
  }
  EXPECT_EQ(distance_stats(Eigen::VectorXd::LinSpaced(20, 1, 20)).p95, 19.0);
}

TEST(Distance, StatsLeaveOutUnmatchedAndRejectBadValues) {
  Eigen::VectorXd d(4);
  d << 2.0, kInf, 4.0, kInf;
  const DistanceStats stats = distance_stats(d);
  EXPECT_EQ(stats.count, 2);
  EXPECT_DOUBLE_EQ(stats.mean, 3.0);
  EXPECT_DOUBLE_EQ(stats.max, 4.0);
  EXPECT_DOUBLE_EQ(stats.p95, 4.0);

  const DistanceStats none = distance_stats(Eigen::VectorXd::Constant(3, kInf));
  EXPECT_EQ(none.count, 0);
  EXPECT_EQ(none.mean, kInf);
  EXPECT_EQ(none.max, kInf);

  EXPECT_THROW(distance_stats(Eigen::VectorXd()), InvalidInput);
  d[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(distance_stats(d), InvalidInput);
  d[1] = -1.0;
  EXPECT_THROW(distance_stats(d), InvalidInput);
}

TEST(Distance, SamplesLieOnTheSurfaceAndRepeatPerSeed) {
  const Mesh grid = test::make_grid(3, 3, /*quads=*/true);
  const Eigen::MatrixXd P = sample_surface(grid, 5000, 4);
  ASSERT_EQ(P.rows(), 5000);
  EXPECT_EQ(P.col(2).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_GE(P.leftCols(2).minCoeff(), 0.0);
  EXPECT_LE(P.leftCols(2).maxCoeff(), 1.0);
  EXPECT_EQ(sample_surface(grid, 5000, 4), P);
  EXPECT_NE(sample_surface(grid, 5000, 5), P);
  EXPECT_EQ(sample_surface(grid, 0).rows(), 0);
  EXPECT_THROW(sample_surface(grid, -1), InvalidInput);
  Mesh cloud = grid;
  cloud.F.resize(0, 3);
  EXPECT_THROW(sample_surface(cloud, 10), InvalidInput);
}

TEST(Distance, SamplesAreUniformByArea) {
  // Two triangles of areas 1 and 3.
  Mesh m;
  m.V.resize(6, 3);
  m.V << 0, 0, 0, 2, 0, 0, 0, 1, 0, 10, 0, 0, 12, 0, 0, 10, 3, 0;
  m.F.resize(2, 3);
  m.F << 0, 1, 2, 3, 4, 5;
  const int n = 40000;
  const Eigen::MatrixXd P = sample_surface(m, n, 9);
  const double small = static_cast<double>((P.col(0).array() < 5).count()) / n;
  EXPECT_NEAR(small, 0.25, 0.01);  // standard deviation 0.0022
  // Within the big triangle, uniform: half of its area lies below y = 3 (1 - 1/sqrt(2)).
  const Eigen::ArrayXd y = P.col(1).array();
  const double low =
      static_cast<double>(((P.col(0).array() > 5) && (y < 3 * (1 - std::sqrt(0.5)))).count()) / n;
  EXPECT_NEAR(low, 0.375, 0.01);
}

TEST(Distance, MeshToItselfIsZero) {
  const Mesh m = test::make_icosphere(3, 2.0);
  const ScanSurface surface(m.V, m.F);
  const DistanceStats vertices = one_way_distance(m, surface);
  EXPECT_EQ(vertices.count, m.V.rows());
  EXPECT_LT(vertices.max, 1e-12);
  DistanceOptions sampled;
  sampled.samples = 5000;
  const DistanceStats samples = one_way_distance(m, surface, sampled);
  EXPECT_EQ(samples.count, 5000);
  EXPECT_LT(samples.max, 1e-12);
}

TEST(Distance, OffsetCopyIsAtOffsetDistanceBothWays) {
  const Mesh sphere = test::make_icosphere(4, 10.0);
  const Mesh shell = offset_along_normals(sphere, 1.0);
  DistanceOptions options;
  options.samples = 20000;
  const TwoWayDistance d = two_way_distance(sphere, shell, options);
  // The faces of a level-4 icosphere of radius 10 sag at most 0.02 below the sphere.
  for (const DistanceStats& s : {d.a_to_b, d.b_to_a}) {
    EXPECT_EQ(s.count, 20000);
    EXPECT_NEAR(s.mean, 1.0, 0.02);
    EXPECT_NEAR(s.max, 1.0, 0.02);
    EXPECT_LE(s.p95, s.max);
    EXPECT_GE(s.rms, s.mean);
  }
  const DistanceStats vertices = one_way_distance(shell, ScanSurface(sphere.V, sphere.F));
  EXPECT_NEAR(vertices.mean, 1.0, 0.02);
  EXPECT_NEAR(vertices.max, 1.0, 0.02);
}

TEST(Distance, DifferentTessellationsOfConcentricSpheres) {
  const Mesh inner = test::make_ellipsoid(128, 64, 10.0, 10.0, 10.0);
  const Mesh outer = test::make_icosphere(5, 11.0);
  const TwoWayDistance d = two_way_distance(inner, outer);
  EXPECT_NEAR(d.a_to_b.mean, 1.0, 0.01);
  EXPECT_NEAR(d.a_to_b.max, 1.0, 0.01);
  EXPECT_NEAR(d.b_to_a.mean, 1.0, 0.01);
  EXPECT_NEAR(d.b_to_a.max, 1.0, 0.01);
}

TEST(Distance, MaxDistanceLeavesOutPointsWithNothingBehindThem) {
  const Mesh grid = test::make_grid(4, 4, /*quads=*/false);
  Mesh lifted = grid;
  lifted.V.col(2).head(10).setConstant(2.0);  // two rows of vertices pulled far away
  const ScanSurface surface(grid.V, grid.F);
  DistanceOptions options;
  options.max_distance = 1.0;
  const DistanceStats stats = one_way_distance(lifted, surface, options);
  EXPECT_EQ(stats.count, lifted.V.rows() - 10);
  EXPECT_EQ(stats.max, 0.0);
  options.max_distance = 0.5;
  Mesh all_far = grid;
  all_far.V.col(2).setConstant(1.0);
  EXPECT_EQ(one_way_distance(all_far, surface, options).count, 0);
}

TEST(Distance, PointCloudsAreMeasuredByTheirPoints) {
  const Mesh grid = test::make_grid(5, 5, /*quads=*/true);
  const ScanSurface surface(grid.V, grid.F);
  Mesh cloud;
  cloud.V.resize(3, 3);
  cloud.V << 0.5, 0.5, 0.25, 0.2, 0.9, -0.5, 2.0, 0.5, 0.0;
  const Eigen::VectorXd d = point_distances(cloud.V, surface);
  EXPECT_NEAR(d[0], 0.25, 1e-12);
  EXPECT_NEAR(d[1], 0.5, 1e-12);
  EXPECT_NEAR(d[2], 1.0, 1e-12);
  const DistanceStats stats = one_way_distance(cloud, surface);
  EXPECT_NEAR(stats.max, 1.0, 1e-12);
  DistanceOptions sampled;
  sampled.samples = 10;
  EXPECT_THROW(one_way_distance(cloud, surface, sampled), InvalidInput);
  EXPECT_THROW(two_way_distance(cloud, grid), InvalidInput);  // a cloud cannot be a target
}
