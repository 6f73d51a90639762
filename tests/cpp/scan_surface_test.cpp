#include "head_recon/scan_surface.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <utility>

#include "head_recon/exceptions.h"
#include "helpers/meshes.h"

using namespace head_recon;

namespace {

const double kInf = std::numeric_limits<double>::infinity();

Mesh single_triangle() {
  Mesh m;
  m.V.resize(3, 3);
  m.V << 0, 0, 0, 2, 0, 0, 0, 2, 0;
  m.F.resize(1, 3);
  m.F << 0, 1, 2;
  return m;
}

// An ellipsoid with a smooth bump field: no two triangles alike, closed.
Mesh bumpy_ellipsoid() {
  Mesh m = test::make_ellipsoid(48, 24, 1.0, 1.4, 0.8);
  for (Eigen::Index v = 0; v < m.V.rows(); ++v) {
    const Eigen::RowVector3d p = m.V.row(v);
    m.V.row(v) *= 1.0 + 0.08 * std::sin(5 * p.x()) * std::cos(4 * p.y() + 1.3 * p.z());
  }
  return m;
}

// Reference distance from p to a triangle without Voronoi regions: the projection onto the
// plane if it falls inside, otherwise the nearest of the three edges.
double brute_triangle_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                               const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  auto segment = [&](const Eigen::Vector3d& s, const Eigen::Vector3d& e) {
    const Eigen::Vector3d d = e - s;
    const double t = std::clamp((p - s).dot(d) / d.squaredNorm(), 0.0, 1.0);
    return (s + t * d - p).norm();
  };
  const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
  const Eigen::Vector3d q = p - n * n.dot(p - a);
  const bool inside = n.dot((b - a).cross(q - a)) >= 0 && n.dot((c - b).cross(q - b)) >= 0 &&
                      n.dot((a - c).cross(q - c)) >= 0;
  if (inside) return (q - p).norm();
  return std::min({segment(a, b), segment(b, c), segment(c, a)});
}

double brute_distance(const Mesh& m, const Eigen::Vector3d& p) {
  double best = kInf;
  for (Eigen::Index t = 0; t < m.F.rows(); ++t) {
    best = std::min(best, brute_triangle_distance(p, m.V.row(m.F(t, 0)), m.V.row(m.F(t, 1)),
                                                  m.V.row(m.F(t, 2))));
  }
  return best;
}

Eigen::Vector3d corner(const ScanSurface& s, int triangle, int k) {
  return s.vertices().row(s.triangles()(triangle, k)).transpose();
}

// The point given by (u, v) on the triangle.
Eigen::Vector3d from_barycentric(const ScanSurface& s, int triangle, const Eigen::Vector2d& uv) {
  return (1 - uv.x() - uv.y()) * corner(s, triangle, 0) + uv.x() * corner(s, triangle, 1) +
         uv.y() * corner(s, triangle, 2);
}

}  // namespace

TEST(ScanSurface, RayHitsTriangleAtKnownDistanceAndBarycentric) {
  const Mesh m = single_triangle();
  const ScanSurface surface(m.V, m.F);
  const RayHit hit = surface.cast_ray({0.5, 0.25, 1.0}, {0, 0, -3});  // direction not unit
  ASSERT_TRUE(hit.hit);
  EXPECT_EQ(hit.triangle, 0);
  EXPECT_NEAR(hit.distance, 1.0, 1e-12);
  EXPECT_NEAR((hit.point - Eigen::Vector3d(0.5, 0.25, 0)).norm(), 0, 1e-12);
  EXPECT_NEAR(hit.barycentric.x(), 0.25, 1e-12);
  EXPECT_NEAR(hit.barycentric.y(), 0.125, 1e-12);
  EXPECT_NEAR((hit.normal - Eigen::Vector3d(0, 0, 1)).norm(), 0, 1e-12);
}

TEST(ScanSurface, RaysFromSphereCentreHitAtRadius) {
  const Mesh m = test::make_icosphere(4, 1.0);
  const ScanSurface surface(m.V, m.F);
  std::mt19937 rng(7);
  std::normal_distribution<double> gauss;
  const int n = 3000;  // above the parallel threshold
  Eigen::MatrixXd origins = Eigen::MatrixXd::Zero(n, 3), directions(n, 3);
  for (int r = 0; r < n; ++r) directions.row(r) << gauss(rng), gauss(rng), gauss(rng);
  const RayHits hits = surface.cast_rays(origins, directions);
  for (int r = 0; r < n; ++r) {
    ASSERT_TRUE(hits.hit[r]);
    const Eigen::Vector3d dir = directions.row(r).normalized();
    // Level-4 icosphere: every face lies between radius 0.998 and 1.
    EXPECT_GT(hits.distances[r], 0.998);
    EXPECT_LE(hits.distances[r], 1.0 + 1e-12);
    EXPECT_NEAR((hits.points.row(r).transpose() - hits.distances[r] * dir).norm(), 0, 1e-12);
    const Eigen::Vector2d uv = hits.barycentric.row(r).transpose();
    EXPECT_GE(uv.minCoeff(), 0.0);
    EXPECT_LE(uv.sum(), 1.0);
    EXPECT_NEAR(
        (from_barycentric(surface, hits.triangles[r], uv) - hits.points.row(r).transpose()).norm(),
        0, 1e-9);
    EXPECT_GT(hits.normals.row(r).dot(dir.transpose()), 0.99);  // outward, ray goes outward
  }
}

TEST(ScanSurface, MissesAndRayIntervals) {
  const Mesh m = test::make_icosphere(4, 1.0);
  const ScanSurface surface(m.V, m.F);
  const RayHit away = surface.cast_ray({0, 0, 5}, {0, 0, 1});
  EXPECT_FALSE(away.hit);
  EXPECT_EQ(away.triangle, -1);
  EXPECT_EQ(away.distance, kInf);
  EXPECT_TRUE(away.point.array().isNaN().all());

  const Eigen::Vector3d origin(0, 0, -5), up(0, 0, 1);
  const RayHit near_side = surface.cast_ray(origin, up);
  ASSERT_TRUE(near_side.hit);
  EXPECT_NEAR(near_side.distance, 4.0, 0.003);
  const RayHit far_side = surface.cast_ray(origin, up, 5.0);  // starts past the centre
  ASSERT_TRUE(far_side.hit);
  EXPECT_NEAR(far_side.distance, 6.0, 0.003);
  EXPECT_FALSE(surface.cast_ray(origin, up, 0.0, 3.9).hit);  // stops short of the sphere
}

TEST(ScanSurface, QuadMeshKeepsSourceFaces) {
  const Mesh grid = test::make_grid(4, 5, /*quads=*/true);
  const ScanSurface surface(grid.V, grid.F);
  EXPECT_EQ(surface.n_vertices(), 30);
  EXPECT_EQ(surface.n_triangles(), 40);
  ASSERT_EQ(surface.face_of_triangle().size(), 40);
  EXPECT_EQ(surface.bounds().min(), Eigen::Vector3d(0, 0, 0));
  EXPECT_EQ(surface.bounds().max(), Eigen::Vector3d(1, 1, 0));
  const RayHit hit = surface.cast_ray({0.3, 0.62, 1.0}, {0, 0, -1});
  ASSERT_TRUE(hit.hit);
  EXPECT_NEAR(hit.distance, 1.0, 1e-12);
  // The quad hit is the grid cell containing (0.3, 0.62): column 1 of 4, row 3 of 5.
  EXPECT_EQ(surface.face_of_triangle()[hit.triangle], 3 * 4 + 1);
}

TEST(ScanSurface, ClosestPointsOnPlaneAreProjections) {
  const Mesh grid = test::make_grid(10, 10, /*quads=*/false);
  const ScanSurface surface(grid.V, grid.F);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> unit(0, 1), height(-1, 1);
  const int n = 4000;
  Eigen::MatrixXd Q(n + 1, 3);
  for (int q = 0; q < n; ++q) Q.row(q) << unit(rng), unit(rng), height(rng);
  Q.row(n) << 1.5, 0.5, 0.0;  // beyond the border: the closest point is on the edge x = 1
  const ClosestPoints closest = surface.closest_points(Q);
  for (int q = 0; q < n; ++q) {
    EXPECT_NEAR(closest.distances[q], std::abs(Q(q, 2)), 1e-12);
    EXPECT_NEAR((closest.points.row(q) - Eigen::RowVector3d(Q(q, 0), Q(q, 1), 0)).norm(), 0, 1e-12);
    EXPECT_NEAR(
        (from_barycentric(surface, closest.triangles[q], closest.barycentric.row(q).transpose()) -
         closest.points.row(q).transpose())
            .norm(),
        0, 1e-12);
  }
  EXPECT_NEAR(closest.distances[n], 0.5, 1e-12);
  EXPECT_NEAR((closest.points.row(n) - Eigen::RowVector3d(1, 0.5, 0)).norm(), 0, 1e-12);
}

TEST(ScanSurface, ClosestPointsOnSphereAreRadial) {
  const Mesh m = test::make_icosphere(5, 1.0);
  const ScanSurface surface(m.V, m.F);
  std::mt19937 rng(11);
  std::normal_distribution<double> gauss;
  std::uniform_real_distribution<double> radius(0.2, 3.0);
  const int n = 2000;
  Eigen::MatrixXd Q(n, 3);
  for (int q = 0; q < n; ++q) {
    Q.row(q) = Eigen::RowVector3d(gauss(rng), gauss(rng), gauss(rng)).normalized() * radius(rng);
  }
  const ClosestPoints closest = surface.closest_points(Q);
  for (int q = 0; q < n; ++q) {
    const double r = Q.row(q).norm();
    // Level-5 icosphere: faces lie between radius 0.9995 and 1.
    EXPECT_NEAR(closest.distances[q], std::abs(r - 1.0), 6e-4);
    EXPECT_NEAR(closest.points.row(q).norm(), 1.0, 6e-4);
    EXPECT_GT(closest.points.row(q).normalized().dot(Q.row(q) / r), 0.999);
  }
}

TEST(ScanSurface, ClosestPointsAgreeWithBruteForce) {
  for (const double offset : {0.0, 1e5}) {  // also far from the origin, where floats are coarse
    Mesh m = bumpy_ellipsoid();
    m.V.rowwise() += Eigen::RowVector3d::Constant(offset);
    const ScanSurface surface(m.V, m.F);
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> box(-2.5, 2.5);
    const int n = 2500;
    Eigen::MatrixXd Q(n, 3);
    for (int q = 0; q < n; ++q) Q.row(q) << box(rng), box(rng), box(rng);
    Q.array() += offset;
    const ClosestPoints closest = surface.closest_points(Q);
    for (int q = 0; q < n; ++q) {
      const Eigen::Vector3d p = Q.row(q).transpose();
      const double expected = brute_distance(m, p);
      ASSERT_NEAR(closest.distances[q], expected, 1e-11 * (1 + offset)) << "query " << q;
      EXPECT_NEAR((closest.points.row(q).transpose() - p).norm(), closest.distances[q],
                  1e-11 * (1 + offset));
      EXPECT_NEAR(brute_triangle_distance(p, corner(surface, closest.triangles[q], 0),
                                          corner(surface, closest.triangles[q], 1),
                                          corner(surface, closest.triangles[q], 2)),
                  expected, 1e-11 * (1 + offset));
    }
  }
}

TEST(ScanSurface, FewQueriesBuildGivesTheSameAnswers) {
  const Mesh m = bumpy_ellipsoid();
  const ScanSurface many(m.V, m.F);
  const ScanSurface few(m.V, m.F, SurfaceBuild::few_queries);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> box(-2.5, 2.5);
  const int n = 3000;
  Eigen::MatrixXd Q(n, 3), D(n, 3);
  for (int q = 0; q < n; ++q) {
    Q.row(q) << box(rng), box(rng), box(rng);
    D.row(q) = -Q.row(q);
  }
  const ClosestPoints a = many.closest_points(Q), b = few.closest_points(Q);
  for (int q = 0; q < n; ++q) {
    const double expected = brute_distance(m, Q.row(q).transpose());
    ASSERT_NEAR(b.distances[q], expected, 1e-11) << "query " << q;
    EXPECT_NEAR(a.distances[q], b.distances[q], 1e-11) << "query " << q;
  }
  // Rays towards the centre from inside and outside hit the same triangles at the same place.
  const RayHits ha = many.cast_rays(Q, D), hb = few.cast_rays(Q, D);
  ASSERT_EQ(ha.hit.count(), hb.hit.count());
  for (int q = 0; q < n; ++q) {
    if (!ha.hit[q]) continue;
    EXPECT_NEAR(ha.distances[q], hb.distances[q], 1e-9) << "ray " << q;
  }
}

TEST(ScanSurface, MaxDistanceLeavesFarQueriesUnmatched) {
  const Mesh grid = test::make_grid(4, 4, /*quads=*/false);
  const ScanSurface surface(grid.V, grid.F);
  Eigen::MatrixXd Q(2, 3);
  Q << 0.5, 0.5, 0.3, 0.5, 0.5, 0.7;
  const ClosestPoints closest = surface.closest_points(Q, 0.5);
  EXPECT_NEAR(closest.distances[0], 0.3, 1e-12);
  EXPECT_GE(closest.triangles[0], 0);
  EXPECT_EQ(closest.triangles[1], -1);
  EXPECT_EQ(closest.distances[1], kInf);
  EXPECT_TRUE(closest.points.row(1).array().isNaN().all());
  EXPECT_TRUE(closest.barycentric.row(1).array().isNaN().all());

  // Enough queries for the parallel, spatially ordered path: near and far ones interleaved.
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> unit(0, 1), height(-1, 1);
  Eigen::MatrixXd many(5000, 3);
  for (Eigen::Index q = 0; q < many.rows(); ++q) many.row(q) << unit(rng), unit(rng), height(rng);
  const ClosestPoints within = surface.closest_points(many, 0.5);
  for (Eigen::Index q = 0; q < many.rows(); ++q) {
    if (std::abs(many(q, 2)) <= 0.5) {
      EXPECT_NEAR(within.distances[q], std::abs(many(q, 2)), 1e-12);
    } else {
      EXPECT_EQ(within.triangles[q], -1);
      EXPECT_EQ(within.distances[q], kInf);
    }
  }
}

TEST(ScanSurface, EmptyQueryBatchesGiveEmptyResults) {
  const Mesh m = test::make_icosphere(1);
  const ScanSurface surface(m.V, m.F);
  const ClosestPoints closest = surface.closest_points(Eigen::MatrixXd(0, 3));
  EXPECT_EQ(closest.points.rows(), 0);
  EXPECT_EQ(closest.points.cols(), 3);
  EXPECT_EQ(closest.distances.size(), 0);
  const RayHits hits = surface.cast_rays(Eigen::MatrixXd(0, 3), Eigen::MatrixXd(0, 3));
  EXPECT_EQ(hits.hit.size(), 0);
  EXPECT_EQ(hits.normals.cols(), 3);
}

TEST(ScanSurface, RejectsBadInput) {
  const Mesh m = test::make_icosphere(1);
  EXPECT_THROW(ScanSurface(Eigen::MatrixXd(0, 3), Eigen::MatrixXi(0, 3)), InvalidInput);
  try {
    ScanSurface cloud(m.V, Eigen::MatrixXi(0, 3));
    FAIL() << "a point cloud was accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("reconstruct a surface first"), std::string::npos);
  }
  Eigen::MatrixXd nan = m.V;
  nan(3, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(ScanSurface(nan, m.F), InvalidInput);
  Eigen::MatrixXi out_of_range = m.F;
  out_of_range(2, 2) = static_cast<int>(m.V.rows());
  EXPECT_THROW(ScanSurface(m.V, out_of_range), InvalidInput);

  const ScanSurface surface(m.V, m.F);
  EXPECT_THROW(surface.cast_ray({0, 0, 0}, {0, 0, 0}), InvalidInput);
  EXPECT_THROW(surface.cast_ray({0, 0, 0}, {0, kInf, 0}), InvalidInput);
  EXPECT_THROW(surface.cast_ray({0, 0, 0}, {0, 0, 1}, 2.0, 1.0), InvalidInput);
  EXPECT_THROW(surface.cast_ray({0, 0, 0}, {0, 0, 1}, -1.0), InvalidInput);
  EXPECT_THROW(surface.cast_rays(Eigen::MatrixXd::Zero(2, 3), Eigen::MatrixXd::Ones(3, 3)),
               InvalidInput);
  Eigen::MatrixXd queries = Eigen::MatrixXd::Zero(4, 3);
  queries(2, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(surface.closest_points(queries), InvalidInput);
  EXPECT_THROW(surface.closest_points(Eigen::MatrixXd::Zero(4, 2)), InvalidInput);
  EXPECT_THROW(surface.closest_points(Eigen::MatrixXd::Zero(4, 3), -1.0), InvalidInput);
}

TEST(ScanSurface, MovedSurfaceAnswersAndMovedFromThrows) {
  const Mesh m = test::make_icosphere(2);
  ScanSurface first(m.V, m.F);
  ScanSurface second(std::move(first));
  EXPECT_TRUE(second.cast_ray({0, 0, 0}, {1, 0, 0}).hit);
  EXPECT_THROW(first.closest_points(Eigen::MatrixXd::Zero(1, 3)), InvalidInput);  // NOLINT
}

TEST(EmbreeDevice, SharedWhileHeldAndErrorsBecomeSolverError) {
  const auto device = EmbreeDevice::shared();
  EXPECT_EQ(EmbreeDevice::shared().get(), device.get());
  EXPECT_NO_THROW(device->check("nothing failed"));
  // An invalid geometry type makes Embree report an error instead of returning a geometry.
  RTCGeometry geometry = rtcNewGeometry(device->handle(), static_cast<RTCGeometryType>(9999));
  EXPECT_EQ(geometry, nullptr);
  try {
    device->check("creating a geometry");
    FAIL() << "the Embree error was not reported";
  } catch (const SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("creating a geometry: "), std::string::npos);
  }
  EXPECT_NO_THROW(device->check("the error was consumed"));
}
