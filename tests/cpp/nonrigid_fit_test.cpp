#include "head_recon/nonrigid_fit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "head_recon/exceptions.h"
#include "head_recon/topology.h"
#include "helpers/meshes.h"

using namespace head_recon;

namespace {

constexpr double kA = 0.11, kB = 0.09, kC = 0.105;  // the scanned ellipsoid (metres)
constexpr double kR = 0.1;                          // the sphere fitted to it

// The front (z > z_min) of an icosphere stretched to the ellipsoid, without the triangles
// whose centroid lies within hole_radius of the front pole (0 for no hole): an open scan
// whose tessellation the lat-long sphere never shares.
Mesh front_scan(double z_min, double hole_radius) {
  Mesh sphere = test::make_icosphere(5, 1.0);
  sphere.V.col(0) *= kA;
  sphere.V.col(1) *= kB;
  sphere.V.col(2) *= kC;
  std::vector<int> kept;
  for (Eigen::Index f = 0; f < sphere.F.rows(); ++f) {
    Eigen::RowVector3d centroid = Eigen::RowVector3d::Zero();
    bool front = true;
    for (int k = 0; k < 3; ++k) {
      centroid += sphere.V.row(sphere.F(f, k)) / 3.0;
      front = front && sphere.V(sphere.F(f, k), 2) > z_min;
    }
    const bool in_hole = (centroid - Eigen::RowVector3d(0, 0, kC)).norm() < hole_radius;
    if (front && !in_hole) kept.push_back(static_cast<int>(f));
  }
  Mesh scan;
  scan.V = sphere.V;
  scan.F.resize(static_cast<Eigen::Index>(kept.size()), 3);
  for (std::size_t i = 0; i < kept.size(); ++i) scan.F.row(static_cast<Eigen::Index>(i)) = sphere.F.row(kept[i]);
  return scan;
}

// The closed ellipsoid, finely tessellated, to measure distances against.
const ScanSurface& truth() {
  static const ScanSurface surface = [] {
    Mesh m = test::make_icosphere(6, 1.0);
    m.V.col(0) *= kA;
    m.V.col(1) *= kB;
    m.V.col(2) *= kC;
    return ScanSurface(m.V, m.F);
  }();
  return surface;
}

Eigen::VectorXi front_region(const Mesh& mesh, double z_min) {
  Eigen::VectorXi region = Eigen::VectorXi::Zero(mesh.V.rows());
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) region(v) = mesh.V(v, 2) > z_min ? 1 : 0;
  return region;
}

}  // namespace

TEST(NonrigidFit, BoundaryOfAGridIsItsBorder) {
  const Mesh grid = test::make_grid(6, 4, false);
  const ScanSurface scan(grid.V, grid.F);
  const ScanBoundary b = find_scan_boundary(scan);
  EXPECT_EQ(b.edges, 2 * (6 + 4));
  EXPECT_EQ(b.vertices.sum(), 2 * (6 + 4));
  for (Eigen::Index v = 0; v < grid.V.rows(); ++v) {
    const double x = grid.V(v, 0), y = grid.V(v, 1);
    const bool border = x < 1e-9 || y < 1e-9 || x > 1 - 1e-9 || y > 1 - 1e-9;
    EXPECT_EQ(b.vertices(v), border ? 1 : 0) << v;
  }
  // A point on the border edge y = 0 and one just inside.
  const ClosestPoints on = scan.closest_points((Eigen::MatrixXd(2, 3) << 0.5, -0.1, 0.0, 0.5, 0.1, 0.0).finished());
  EXPECT_TRUE(on_scan_boundary(scan, b, on.triangles(0), on.barycentric.row(0).transpose()));
  EXPECT_FALSE(on_scan_boundary(scan, b, on.triangles(1), on.barycentric.row(1).transpose()));
  // A closed surface has none.
  const Mesh sphere = test::make_icosphere(2);
  const ScanSurface closed(sphere.V, sphere.F);
  EXPECT_EQ(find_scan_boundary(closed).edges, 0);
  // Nor with a triangle that repeats a corner: its side from the vertex to itself is no edge.
  Eigen::MatrixXi F(sphere.F.rows() + 1, 3);
  F << sphere.F, Eigen::RowVector3i(sphere.F(0, 0), sphere.F(0, 0), sphere.F(0, 1));
  const ScanSurface degenerate(sphere.V, F);
  const ScanBoundary none = find_scan_boundary(degenerate);
  EXPECT_EQ(none.edges, 0);
  EXPECT_EQ(none.vertices.sum(), 0);
}

TEST(NonrigidFit, SphereFitsTheEllipsoidScan) {
  const Mesh sphere = test::make_ellipsoid(96, 48, kR, kR, kR);
  const Mesh scan_mesh = front_scan(-0.01, 0.0);
  const ScanSurface scan(scan_mesh.V, scan_mesh.F);
  const ScanBoundary boundary = find_scan_boundary(scan);
  const Eigen::VectorXi region = front_region(sphere, 0.0);
  const NonrigidFitResult fit = nonrigid_fit(sphere, region, scan, boundary, {}, {});
  double before = 0, after = 0, worst = 0;
  int count = 0;
  for (Eigen::Index v = 0; v < sphere.V.rows(); ++v) {
    // Away from the region's border (z = 0), where the anchored back holds the front
    // back by a few tenths of a millimetre over the first centimetres.
    if (sphere.V(v, 2) < 0.05) continue;
    before += truth().closest_points(sphere.V.row(v)).distances(0);
    const double d = truth().closest_points(fit.V.row(v)).distances(0);
    after += d;
    worst = std::max(worst, d);
    ++count;
  }
  before /= count;
  after /= count;
  EXPECT_GT(before, 0.003);   // the sphere starts millimetres off
  EXPECT_LT(after, 0.0002);   // and ends within a fifth of a millimetre on average
  EXPECT_LT(worst, 0.001);
  EXPECT_GT(fit.n_matched, region.sum() * 8 / 10);
  EXPECT_EQ(fit.rounds, 12);
  // The back (no data, no scan behind it) moves, but stays a smooth closed surface: no
  // vertex of it moves farther than the front's largest displacement.
  double front_max = 0, back_max = 0;
  for (Eigen::Index v = 0; v < sphere.V.rows(); ++v) {
    const double d = (fit.V.row(v) - sphere.V.row(v)).norm();
    (region(v) ? front_max : back_max) = std::max(region(v) ? front_max : back_max, d);
  }
  EXPECT_LE(back_max, front_max);
}

TEST(NonrigidFit, VerticesOverAHoleStaySmoothInsteadOfJoiningItsBorder) {
  const Mesh sphere = test::make_ellipsoid(96, 48, kR, kR, kR);
  constexpr double kHole = 0.025;
  const Mesh scan_mesh = front_scan(-0.01, kHole);
  const ScanSurface scan(scan_mesh.V, scan_mesh.F);
  const ScanBoundary boundary = find_scan_boundary(scan);
  ASSERT_GT(boundary.edges, 0);
  const NonrigidFitResult fit = nonrigid_fit(sphere, front_region(sphere, 0.0), scan, boundary, {}, {});
  EXPECT_GT(fit.n_rejected_boundary, 0);
  int over_hole = 0;
  for (Eigen::Index v = 0; v < sphere.V.rows(); ++v) {
    const Eigen::RowVector3d p = fit.V.row(v);
    const double from_pole = (p - Eigen::RowVector3d(0, 0, kC)).norm();
    if (from_pole > 0.6 * kHole) continue;
    ++over_hole;
    // Near the ellipsoid the hole was cut from (the smooth continuation), not on the
    // border of the hole: at least a third of the hole's radius from any scan point.
    EXPECT_LT(truth().closest_points(p).distances(0), 0.002) << v;
    EXPECT_GT(scan.closest_points(p).distances(0), kHole / 3) << v;
  }
  EXPECT_GT(over_hole, 10);
}

TEST(NonrigidFit, ConstraintsHoldTheirTargets) {
  const Mesh sphere = test::make_ellipsoid(48, 24, kR, kR, kR);
  const Mesh scan_mesh = front_scan(-0.01, 0.0);
  const ScanSurface scan(scan_mesh.V, scan_mesh.F);
  // The front pole held 3 mm in front of the scan and a back vertex (no data) held 5 mm
  // out of the sphere.
  Eigen::Index front = 0, back = 0;
  for (Eigen::Index v = 0; v < sphere.V.rows(); ++v) {
    if (sphere.V(v, 2) > sphere.V(front, 2)) front = v;
    if (sphere.V(v, 2) < sphere.V(back, 2)) back = v;
  }
  Eigen::VectorXi ids(2);
  ids << static_cast<int>(front), static_cast<int>(back);
  Eigen::MatrixXd targets(2, 3);
  targets << 0, 0, kC + 0.003, 0, 0, -kR - 0.005;
  NonrigidFitOptions options;
  options.constraint_weight = 1000;
  const NonrigidFitResult fit =
      nonrigid_fit(sphere, front_region(sphere, 0.0), scan, find_scan_boundary(scan), ids, targets, options);
  EXPECT_LT((fit.V.row(front) - targets.row(0)).norm(), 0.0005);
  EXPECT_LT((fit.V.row(back) - targets.row(1)).norm(), 0.0005);
}

TEST(NonrigidFit, AConstraintAtLowStiffnessIsNoStrongerThanItsRatioAllows) {
  const Mesh sphere = test::make_ellipsoid(48, 24, kR, kR, kR);
  const Mesh scan_mesh = front_scan(-0.01, 0.0);
  const ScanSurface scan(scan_mesh.V, scan_mesh.F);
  Eigen::Index front = 0;
  for (Eigen::Index v = 0; v < sphere.V.rows(); ++v)
    if (sphere.V(v, 2) > sphere.V(front, 2)) front = v;
  // The front pole held 6 mm sideways, at the last and softest stiffness.
  Eigen::VectorXi ids(1);
  ids << static_cast<int>(front);
  Eigen::MatrixXd targets = sphere.V.row(front);
  targets(0, 0) += 0.006;
  NonrigidFitOptions options;
  options.stiffness = {20.0, 1.0};
  const auto spike = [&](double ratio) {
    options.constraint_stiffness_ratio = ratio;
    const NonrigidFitResult fit =
        nonrigid_fit(sphere, front_region(sphere, 0.0), scan, find_scan_boundary(scan), ids, targets, options);
    // How far the pole moved beyond its neighbours' mean.
    const auto rings = face_side_neighbours(sphere.F, sphere.V.rows());
    Eigen::RowVector3d mean = Eigen::RowVector3d::Zero();
    for (const Eigen::Index u : rings[static_cast<size_t>(front)]) mean += fit.V.row(u) - sphere.V.row(u);
    mean /= static_cast<double>(rings[static_cast<size_t>(front)].size());
    return (fit.V.row(front) - sphere.V.row(front) - mean).norm();
  };
  const double held_hard = spike(std::numeric_limits<double>::infinity());
  const double held_by_ratio = spike(0.5);
  EXPECT_LT(held_by_ratio, 0.5 * held_hard) << held_hard << " " << held_by_ratio;
  options.constraint_stiffness_ratio = -1;
  EXPECT_THROW(nonrigid_fit(sphere, front_region(sphere, 0.0), scan, find_scan_boundary(scan), ids, targets, options),
               InvalidInput);
}

TEST(NonrigidFit, BadInputIsRejected) {
  const Mesh sphere = test::make_ellipsoid(24, 12, kR, kR, kR);
  const Mesh scan_mesh = front_scan(-0.01, 0.0);
  const ScanSurface scan(scan_mesh.V, scan_mesh.F);
  const ScanBoundary boundary = find_scan_boundary(scan);
  const Eigen::VectorXi region = front_region(sphere, 0.0);
  EXPECT_THROW(nonrigid_fit(sphere, Eigen::VectorXi::Ones(3), scan, boundary, {}, {}), InvalidInput);
  EXPECT_THROW(nonrigid_fit(sphere, Eigen::VectorXi::Constant(sphere.V.rows(), 2), scan, boundary, {}, {}),
               InvalidInput);
  EXPECT_THROW(nonrigid_fit(sphere, region, scan, boundary, Eigen::VectorXi::Constant(1, -1), Eigen::MatrixXd::Zero(1, 3)),
               InvalidInput);
  EXPECT_THROW(nonrigid_fit(sphere, region, scan, boundary, Eigen::VectorXi::Zero(1), Eigen::MatrixXd::Zero(2, 3)),
               InvalidInput);
  Eigen::MatrixXd nan_target = Eigen::MatrixXd::Zero(1, 3);
  nan_target(0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(nonrigid_fit(sphere, region, scan, boundary, Eigen::VectorXi::Zero(1), nan_target), InvalidInput);
  NonrigidFitOptions o;
  o.stiffness = {};
  EXPECT_THROW(nonrigid_fit(sphere, region, scan, boundary, {}, {}, o), InvalidInput);
  o = {};
  o.stiffness = {1.0, -1.0};
  EXPECT_THROW(nonrigid_fit(sphere, region, scan, boundary, {}, {}, o), InvalidInput);
  o = {};
  o.max_distance_end = 0.02;  // above the start
  EXPECT_THROW(nonrigid_fit(sphere, region, scan, boundary, {}, {}, o), InvalidInput);
  o = {};
  o.iterations_per_step = 0;
  EXPECT_THROW(nonrigid_fit(sphere, region, scan, boundary, {}, {}, o), InvalidInput);
  o = {};
  o.max_normal_angle_deg = 200;
  EXPECT_THROW(nonrigid_fit(sphere, region, scan, boundary, {}, {}, o), InvalidInput);
  Mesh cloud = sphere;
  cloud.F.resize(0, 3);
  EXPECT_THROW(nonrigid_fit(cloud, region, scan, boundary, {}, {}), InvalidInput);
  const Mesh other = test::make_icosphere(1);
  const ScanSurface other_scan(other.V, other.F);
  EXPECT_THROW(nonrigid_fit(sphere, region, scan, find_scan_boundary(other_scan), {}, {}), InvalidInput);
  o = {};
  o.reverse_weight = -1;
  EXPECT_THROW(nonrigid_fit(sphere, region, scan, boundary, {}, {}, o), InvalidInput);
  o = {};
  o.reverse_samples = 0;
  EXPECT_THROW(nonrigid_fit(sphere, region, scan, boundary, {}, {}, o), InvalidInput);
  // Sliding entries are rows of the constraints, each once.
  const Eigen::VectorXi ids = Eigen::VectorXi::Zero(1);
  const Eigen::MatrixXd targets = sphere.V.topRows(1);
  EXPECT_THROW(nonrigid_fit(sphere, region, scan, boundary, ids, targets, {}, {1}), InvalidInput);
  EXPECT_THROW(nonrigid_fit(sphere, region, scan, boundary, ids, targets, {}, {0, 0}), InvalidInput);
  // A rest shape has the mesh's vertices, three columns and finite values.
  EXPECT_THROW(nonrigid_fit(sphere, region, scan, boundary, {}, {}, {}, {}, sphere.V.topRows(3)), InvalidInput);
  Eigen::MatrixXd bad_rest = sphere.V;
  bad_rest(0, 0) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(nonrigid_fit(sphere, region, scan, boundary, {}, {}, {}, {}, bad_rest), InvalidInput);
}

TEST(NonrigidFit, TheStiffnessTermKeepsTheRestShapesEdges) {
  // No pair is accepted (the scan is 10 cm away): every vertex follows the stiffness term
  // alone, which keeps the rest shape's edges, a sphere 10 % larger about the same centre.
  const Mesh sphere = test::make_ellipsoid(48, 24, kR, kR, kR);
  Mesh far_scan = front_scan(-0.01, 0.0);
  far_scan.V.col(2).array() += 0.3;
  const ScanSurface scan(far_scan.V, far_scan.F);
  const Eigen::VectorXi region = Eigen::VectorXi::Ones(sphere.V.rows());
  const Eigen::MatrixXd rest = 1.1 * sphere.V;
  const NonrigidFitResult own = nonrigid_fit(sphere, region, scan, find_scan_boundary(scan), {}, {});
  const NonrigidFitResult larger = nonrigid_fit(sphere, region, scan, find_scan_boundary(scan), {}, {}, {}, {}, rest);
  EXPECT_EQ(larger.n_matched, 0);
  EXPECT_LT((own.V - sphere.V).rowwise().norm().maxCoeff(), 1e-6);
  EXPECT_LT((larger.V - rest).rowwise().norm().maxCoeff(), 1e-4);
}

TEST(NonrigidFit, RebasingLetsStiffStepsAddUp) {
  // Steps far too stiff to reach the ellipsoid from the sphere at once: each one held to
  // the sphere's edges stops at the same place, each one held to the last step's goes on.
  const Mesh sphere = test::make_ellipsoid(48, 24, kR, kR, kR);
  const Mesh scan_mesh = front_scan(-0.01, 0.0);
  const ScanSurface scan(scan_mesh.V, scan_mesh.F);
  const Eigen::VectorXi region = front_region(sphere, 0.0);
  NonrigidFitOptions o;
  o.stiffness = std::vector<double>(6, 50.0);
  o.max_distance_start = o.max_distance_end = 0.02;
  const NonrigidFitResult held = nonrigid_fit(sphere, region, scan, find_scan_boundary(scan), {}, {}, o);
  o.rebase_from_step = 1;
  const NonrigidFitResult rebased = nonrigid_fit(sphere, region, scan, find_scan_boundary(scan), {}, {}, o);
  const auto mean_distance = [&](const Eigen::MatrixXd& V) {
    double sum = 0;
    int count = 0;
    for (Eigen::Index v = 0; v < V.rows(); ++v)
      if (sphere.V(v, 2) > 0.05) sum += truth().closest_points(V.row(v)).distances(0), ++count;
    return sum / count;
  };
  // Measured: 2.6 mm held, 1.1 mm rebased, from 3.7 mm.
  EXPECT_LT(mean_distance(rebased.V), 0.5 * mean_distance(held.V));
}

TEST(NonrigidFit, WithReversePairsTheSphereStillFitsTheEllipsoid) {
  const Mesh sphere = test::make_ellipsoid(96, 48, kR, kR, kR);
  const Mesh scan_mesh = front_scan(-0.01, 0.0);
  const ScanSurface scan(scan_mesh.V, scan_mesh.F);
  NonrigidFitOptions o;
  o.reverse_weight = 1.0;
  const NonrigidFitResult fit = nonrigid_fit(sphere, front_region(sphere, 0.0), scan, find_scan_boundary(scan), {}, {}, o);
  EXPECT_GT(fit.n_reverse_matched, 1000);
  double after = 0;
  int count = 0;
  for (Eigen::Index v = 0; v < sphere.V.rows(); ++v) {
    if (sphere.V(v, 2) < 0.05) continue;
    after += truth().closest_points(fit.V.row(v)).distances(0);
    ++count;
  }
  EXPECT_LT(after / count, 0.0002);
  o.reverse_weight = 0;
  EXPECT_EQ(nonrigid_fit(sphere, front_region(sphere, 0.0), scan, find_scan_boundary(scan), {}, {}, o).n_reverse_matched,
            0);
}

TEST(NonrigidFit, SignedNormalsKeepTheBackOfAShellOffItsFront) {
  // The scan of the front wound inward: compared with their signs, its normals face away
  // from the mesh's, so no pair is kept; without the signs most are.
  const Mesh sphere = test::make_ellipsoid(48, 24, kR, kR, kR);
  Mesh inward = front_scan(-0.01, 0.0);
  for (Eigen::Index f = 0; f < inward.F.rows(); ++f) std::swap(inward.F(f, 1), inward.F(f, 2));
  const ScanSurface scan(inward.V, inward.F);
  const Eigen::VectorXi region = front_region(sphere, 0.0);
  NonrigidFitOptions o;
  o.signed_normals = true;
  o.reverse_weight = 0;
  const NonrigidFitResult signed_fit = nonrigid_fit(sphere, region, scan, find_scan_boundary(scan), {}, {}, o);
  o.signed_normals = false;
  const NonrigidFitResult unsigned_fit = nonrigid_fit(sphere, region, scan, find_scan_boundary(scan), {}, {}, o);
  EXPECT_EQ(signed_fit.n_matched, 0);
  EXPECT_GT(signed_fit.n_rejected_normal, 0);
  EXPECT_GT(unsigned_fit.n_matched, region.sum() / 2);
}

TEST(NonrigidFit, OutlinePointsSlideAlongTheirPolyline) {
  // Three constraints on a chain along x; the middle one's vertex lies 4 mm along the
  // chain from its target: held, it is pulled back along the chain; sliding, it is held
  // only off the polyline, so it stays where it is along it.
  Eigen::MatrixXd V(3, 3);
  V << -0.01, 0, 0, 0.004, 0.002, 0, 0.01, 0, 0;
  Eigen::VectorXi vertices(3);
  vertices << 0, 1, 2;
  Eigen::MatrixXd given(3, 3);
  given << -0.01, 0, 0, 0, 0, 0, 0.01, 0, 0;
  const Eigen::MatrixXd slid = sliding_targets(V, vertices, given, {0, 1, 2});
  EXPECT_NEAR(slid(1, 0), 0.004, 1e-12);  // along the chain: where the vertex is
  EXPECT_NEAR(slid(1, 1), 0.0, 1e-12);    // off it: onto the polyline
  EXPECT_EQ(slid.row(0), given.row(0));   // the ends' vertices are on their targets
  // Between the midpoints of its segments: a vertex past the next midpoint stops there.
  V(1, 0) = 0.008;
  EXPECT_NEAR(sliding_targets(V, vertices, given, {0, 1, 2})(1, 0), 0.005, 1e-12);
  // No chain: every target as given.
  EXPECT_EQ(sliding_targets(V, vertices, given, {}), given);
}
