#include "head_recon/fine_fit.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include "head_recon/exceptions.h"
#include "helpers/meshes.h"

using namespace head_recon;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Icosphere scan stretched to an ellipsoid with semi-axes (a, b, c): a tessellation the
// lat-long generics below never share.
Mesh make_scan_ellipsoid(int levels, double a, double b, double c) {
  Mesh scan = test::make_icosphere(levels, 1.0);
  scan.V.col(0) *= a;
  scan.V.col(1) *= b;
  scan.V.col(2) *= c;
  return scan;
}

// First-order distance of p from the ellipsoid (x/a)^2 + (y/b)^2 + (z/c)^2 = 1.
double ellipsoid_distance(const Eigen::RowVector3d& p, double a, double b, double c) {
  const Eigen::Vector3d s(p.x() / a, p.y() / b, p.z() / c);
  const Eigen::Vector3d gradient(2 * p.x() / (a * a), 2 * p.y() / (b * b), 2 * p.z() / (c * c));
  return std::abs(s.squaredNorm() - 1.0) / gradient.norm();
}

// Open tube of radius r around the y axis over y in [y0, y1]: nu quads around, nv rows.
Mesh make_tube_quads(int nu, int nv, double r, double y0, double y1) {
  Mesh m;
  m.V.resize(nu * (nv + 1), 3);
  for (int j = 0; j <= nv; ++j)
    for (int i = 0; i < nu; ++i) {
      const double phi = 2 * M_PI * i / nu;
      m.V.row(j * nu + i) << r * std::cos(phi), y0 + (y1 - y0) * j / nv, r * std::sin(phi);
    }
  m.F.resize(nu * nv, 4);
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      const int i1 = (i + 1) % nu;
      m.F.row(j * nu + i) << j * nu + i, (j + 1) * nu + i, (j + 1) * nu + i1, j * nu + i1;
    }
  return m;
}

// Vertical sheet-metal sawtooth over x, y in [-0.1, 1.1]: ridges alternate between z = lo
// and z = hi, every facet steep at `tilt_deg` from the horizontal.
Mesh make_sawtooth(double lo, double hi, double tilt_deg) {
  const double run = (hi - lo) / std::tan(tilt_deg * M_PI / 180.0);
  const int ridges = static_cast<int>(std::ceil(1.2 / run)) + 1;
  Mesh m;
  m.V.resize(2 * ridges, 3);
  for (int i = 0; i < ridges; ++i) {
    const double x = -0.1037 + i * run, z = (i % 2 == 0) ? lo : hi;
    m.V.row(2 * i) << x, -0.1, z;
    m.V.row(2 * i + 1) << x, 1.1, z;
  }
  m.F.resize(2 * (ridges - 1), 3);
  for (int i = 0; i + 1 < ridges; ++i) {
    m.F.row(2 * i) << 2 * i, 2 * i + 2, 2 * i + 3;
    m.F.row(2 * i + 1) << 2 * i, 2 * i + 3, 2 * i + 1;
  }
  return m;
}

// Horizontal square at height z over [-1, 2]^2, wound facing +z or -z.
Mesh make_plane(double z, bool facing_up) {
  Mesh m;
  m.V.resize(4, 3);
  m.V << -1, -1, z, 2, -1, z, 2, 2, z, -1, 2, z;
  m.F.resize(2, 3);
  if (facing_up)
    m.F << 0, 1, 2, 0, 2, 3;
  else
    m.F << 0, 2, 1, 0, 3, 2;
  return m;
}

Mesh concatenate(const Mesh& a, const Mesh& b) {
  Mesh m;
  m.V.resize(a.V.rows() + b.V.rows(), 3);
  m.V << a.V, b.V;
  m.F.resize(a.F.rows() + b.F.rows(), 3);
  m.F << a.F, (b.F.array() + static_cast<int>(a.V.rows())).matrix();
  return m;
}

Eigen::VectorXi all_of(const Mesh& mesh) { return Eigen::VectorXi::Ones(mesh.V.rows()); }

void expect_counts_add_up(const FineFitResult& r, const Eigen::VectorXi& region) {
  EXPECT_EQ(r.n_moved + r.n_no_hit + r.n_too_far + r.n_rejected_normal, region.sum());
  EXPECT_EQ(r.moved.sum(), r.n_moved);
}

// Every vertex outside the region, or not moved, is exactly where it was; a moved one has
// its distance reported.
void expect_unmoved_stay(const Mesh& generic, const Eigen::VectorXi& region,
                         const FineFitResult& r) {
  ASSERT_EQ(r.V.rows(), generic.V.rows());
  for (Eigen::Index v = 0; v < generic.V.rows(); ++v) {
    if (region(v) == 0) {
      EXPECT_EQ(r.moved(v), 0) << v;
    }
    if (r.moved(v) == 0) {
      EXPECT_EQ(r.V.row(v), generic.V.row(v)) << v;
      EXPECT_EQ(r.distance(v), 0.0) << v;
    } else {
      EXPECT_NEAR(r.distance(v), (r.V.row(v) - generic.V.row(v)).norm(), 1e-12) << v;
    }
  }
}

const ProjectionMode kModes[] = {ProjectionMode::normal, ProjectionMode::cylindrical};

const char* name(ProjectionMode mode) {
  return mode == ProjectionMode::normal ? "normal" : "cylindrical";
}

}  // namespace

TEST(FineFit, RegionVerticesLandOnADifferentEllipsoidInBothModes) {
  const double a = 1.0, b = 1.2, c = 0.9;
  const ScanSurface scan(make_scan_ellipsoid(5, a, b, c).V, make_scan_ellipsoid(5, a, b, c).F);
  const Mesh generic = test::make_ellipsoid(96, 48, 0.97, 1.16, 0.88);
  Eigen::VectorXi region = Eigen::VectorXi::Zero(generic.V.rows());
  for (Eigen::Index v = 0; v < generic.V.rows(); ++v)
    region(v) = (generic.V(v, 2) > 0.1 && std::abs(generic.V(v, 1)) < 0.9) ? 1 : 0;
  ASSERT_GT(region.sum(), 500);
  for (const ProjectionMode mode : kModes) {
    SCOPED_TRACE(name(mode));
    FineFitOptions options;
    options.mode = mode;
    options.max_distance = 0.1;
    const FineFitResult r = fine_fit(generic, region, scan, options);
    expect_counts_add_up(r, region);
    expect_unmoved_stay(generic, region, r);
    EXPECT_EQ(r.n_moved, region.sum());
    Eigen::MatrixXd moved_points(r.n_moved, 3);
    for (Eigen::Index v = 0, k = 0; v < generic.V.rows(); ++v)
      if (r.moved(v)) moved_points.row(k++) = r.V.row(v);
    const ClosestPoints on_scan = scan.closest_points(moved_points);
    EXPECT_LT(on_scan.distances.maxCoeff(), 1e-9);
    double worst = 0.0;
    for (Eigen::Index k = 0; k < moved_points.rows(); ++k)
      worst = std::max(worst, ellipsoid_distance(moved_points.row(k), a, b, c));
    EXPECT_LT(worst, 1e-3 * a);
    EXPECT_LT(r.distance.maxCoeff(), options.max_distance);
    EXPECT_GT(r.distance.maxCoeff(), 0.01);  // the generic really was off the scan
  }
}

TEST(FineFit, EmptyRegionMovesNothing) {
  const Mesh sphere = test::make_icosphere(3, 1.0);
  const ScanSurface scan(sphere.V, sphere.F);
  const Mesh generic = test::make_ellipsoid(32, 16, 0.98, 0.98, 0.98);
  const Eigen::VectorXi region = Eigen::VectorXi::Zero(generic.V.rows());
  const FineFitResult r = fine_fit(generic, region, scan, {});
  EXPECT_EQ(r.V, generic.V);
  EXPECT_EQ(r.n_moved + r.n_no_hit + r.n_too_far + r.n_rejected_normal, 0);
  EXPECT_EQ(r.moved.sum(), 0);
}

TEST(FineFit, FrontOnlyScanLeavesTheBackAlone) {
  const Mesh sphere = test::make_icosphere(5, 1.0);
  std::vector<int> front;
  for (Eigen::Index t = 0; t < sphere.F.rows(); ++t) {
    bool keep = true;
    for (int k = 0; k < 3; ++k) keep = keep && sphere.V(sphere.F(t, k), 2) > 0.2;
    if (keep) front.push_back(static_cast<int>(t));
  }
  Eigen::MatrixXi F(static_cast<Eigen::Index>(front.size()), 3);
  for (std::size_t k = 0; k < front.size(); ++k)
    F.row(static_cast<Eigen::Index>(k)) = sphere.F.row(front[k]);
  const ScanSurface scan(sphere.V, F);
  const Mesh generic = test::make_ellipsoid(64, 32, 0.97, 0.97, 0.97);
  const Eigen::VectorXi region = all_of(generic);
  Eigen::Index back = 0;
  for (Eigen::Index v = 0; v < generic.V.rows(); ++v) back += generic.V(v, 2) < 0 ? 1 : 0;
  ASSERT_GT(back, 100);
  for (const ProjectionMode mode : kModes) {
    SCOPED_TRACE(name(mode));
    FineFitOptions options;
    options.mode = mode;
    options.max_distance = 0.1;
    const FineFitResult r = fine_fit(generic, region, scan, options);
    expect_counts_add_up(r, region);
    expect_unmoved_stay(generic, region, r);
    for (Eigen::Index v = 0; v < generic.V.rows(); ++v) {
      if (generic.V(v, 2) < 0) {
        EXPECT_EQ(r.moved(v), 0) << v;
      }
      if (generic.V(v, 2) > 0.4) {
        EXPECT_EQ(r.moved(v), 1) << v;
      }
    }
    if (mode == ProjectionMode::cylindrical) {
      // Rays from the centre line through a back vertex never reach the front; the poles
      // lie on the centre line and have no ray at all.
      EXPECT_GE(r.n_no_hit, back + 2);
    } else {
      // Along the normal, a back vertex either misses or sees the front from behind.
      EXPECT_GE(r.n_no_hit + r.n_too_far, back);
      EXPECT_GT(r.n_no_hit, 0);
    }
  }
}

TEST(FineFit, MaxDistanceIsRespected) {
  const Mesh sphere = test::make_icosphere(5, 1.0);
  const ScanSurface scan(sphere.V, sphere.F);
  const Mesh generic = test::make_ellipsoid(64, 32, 0.95, 0.95, 0.95);
  const Eigen::VectorXi region = all_of(generic);
  FineFitOptions options;
  options.max_distance = 0.045;  // the scan is 0.05 away along every normal
  FineFitResult r = fine_fit(generic, region, scan, options);
  expect_counts_add_up(r, region);
  EXPECT_EQ(r.n_moved, 0);
  EXPECT_EQ(r.n_too_far, region.sum());
  EXPECT_EQ(r.V, generic.V);
  options.max_distance = 0.055;
  r = fine_fit(generic, region, scan, options);
  expect_counts_add_up(r, region);
  EXPECT_EQ(r.n_moved, region.sum());
  EXPECT_LT(r.distance.maxCoeff(), 0.055);
  EXPECT_GT(r.distance.minCoeff(), 0.045);
}

TEST(FineFit, FarScanMovesNothing) {
  const Mesh far = make_scan_ellipsoid(4, 1.5, 1.8, 1.35);
  const ScanSurface scan(far.V, far.F);
  const Mesh generic = test::make_ellipsoid(48, 24, 0.97, 1.16, 0.88);
  const Eigen::VectorXi region = all_of(generic);
  for (const ProjectionMode mode : kModes) {
    SCOPED_TRACE(name(mode));
    FineFitOptions options;
    options.mode = mode;
    options.max_distance = 0.1;
    const FineFitResult r = fine_fit(generic, region, scan, options);
    expect_counts_add_up(r, region);
    EXPECT_EQ(r.n_moved, 0);
    EXPECT_EQ(r.V, generic.V);
    // Every line with a direction meets the enclosing scan, too far away.
    EXPECT_EQ(r.n_too_far, region.sum() - (mode == ProjectionMode::cylindrical ? 2 : 0));
  }
}

TEST(FineFit, HitsOnSteepScanTrianglesAreRejected) {
  const Mesh generic = test::make_grid(20, 20, false);  // z = 0, normals along z
  const Eigen::VectorXi region = all_of(generic);
  const Mesh sawtooth = make_sawtooth(0.01, 0.03, 80.0);
  FineFitOptions options;
  options.max_distance = 0.1;

  {
    const ScanSurface scan(sawtooth.V, sawtooth.F);
    const FineFitResult r = fine_fit(generic, region, scan, options);
    expect_counts_add_up(r, region);
    EXPECT_EQ(r.n_rejected_normal, region.sum());
    EXPECT_EQ(r.V, generic.V);

    FineFitOptions lenient = options;
    lenient.max_normal_angle_deg = 85.0;
    const FineFitResult accepted = fine_fit(generic, region, scan, lenient);
    EXPECT_EQ(accepted.n_moved, region.sum());
    EXPECT_GE(accepted.V.col(2).minCoeff(), 0.01 - 1e-12);
    EXPECT_LE(accepted.V.col(2).maxCoeff(), 0.03 + 1e-12);
  }
  {
    // A rejected nearer hit does not hide an acceptable one the other way.
    const Mesh both = concatenate(sawtooth, make_plane(-0.05, true));
    const ScanSurface scan(both.V, both.F);
    const FineFitResult r = fine_fit(generic, region, scan, options);
    expect_counts_add_up(r, region);
    EXPECT_EQ(r.n_moved, region.sum());
    EXPECT_NEAR(r.V.col(2).minCoeff(), -0.05, 1e-12);
    EXPECT_NEAR(r.V.col(2).maxCoeff(), -0.05, 1e-12);
    EXPECT_LT((r.V.leftCols(2) - generic.V.leftCols(2)).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(FineFit, ScanOrientationDoesNotMatter) {
  const Mesh generic = test::make_grid(10, 10, true);
  const Eigen::VectorXi region = all_of(generic);
  for (const bool facing_up : {true, false}) {
    const Mesh plane = make_plane(0.004, facing_up);
    const ScanSurface scan(plane.V, plane.F);
    const FineFitResult r = fine_fit(generic, region, scan, {});
    EXPECT_EQ(r.n_moved, region.sum()) << facing_up;
    EXPECT_NEAR((r.V.col(2).array() - 0.004).abs().maxCoeff(), 0.0, 1e-12);
  }
}

TEST(FineFit, ModesAgreeOnCoaxialCylinders) {
  // Quad generic tube inside a triangle scan tube with another tessellation: every interior
  // vertex normal is radial, so both lines are the same ray.
  const Mesh generic = make_tube_quads(48, 10, 0.97, -0.5, 0.5);
  Mesh scan_tube = test::make_ellipsoid(101, 37, 1.0, 1.0, 1.0);
  for (Eigen::Index v = 0; v < scan_tube.V.rows(); ++v) {
    const double r = std::hypot(scan_tube.V(v, 0), scan_tube.V(v, 2));
    if (r > 0) {
      scan_tube.V(v, 0) /= r;
      scan_tube.V(v, 2) /= r;
    }
  }
  const ScanSurface scan(scan_tube.V, scan_tube.F);
  Eigen::VectorXi region = all_of(generic);
  region.head(48).setZero();
  region.tail(48).setZero();
  FineFitOptions options;
  options.max_distance = 0.1;
  options.mode = ProjectionMode::normal;
  const FineFitResult along_normal = fine_fit(generic, region, scan, options);
  options.mode = ProjectionMode::cylindrical;
  options.axis_origin = Eigen::Vector3d(0, 0.3, 0);  // any point on the y axis
  const FineFitResult cylindrical = fine_fit(generic, region, scan, options);
  EXPECT_EQ(along_normal.n_moved, region.sum());
  EXPECT_EQ(cylindrical.n_moved, region.sum());
  EXPECT_LT((along_normal.V - cylindrical.V).cwiseAbs().maxCoeff(), 1e-9);
  expect_unmoved_stay(generic, region, cylindrical);
}

TEST(FineFit, ModesAgreeOnTheEquatorOfASphereCentredOnTheAxis) {
  const Mesh sphere = test::make_icosphere(5, 1.0);
  const ScanSurface scan(sphere.V, sphere.F);
  const int nu = 64, nv = 32;
  const Mesh generic = test::make_ellipsoid(nu, nv, 0.97, 0.97, 0.97);
  // A band around the equator: nearer the poles the horizontal ray meets the scan ever
  // farther away and ever more obliquely, which is cylindrical projection's weakness.
  Eigen::VectorXi region = (generic.V.col(1).array().abs() < 0.6).cast<int>();
  FineFitOptions options;
  options.max_distance = 0.1;
  options.mode = ProjectionMode::normal;
  const FineFitResult along_normal = fine_fit(generic, region, scan, options);
  options.mode = ProjectionMode::cylindrical;
  const FineFitResult cylindrical = fine_fit(generic, region, scan, options);
  for (const FineFitResult* r : {&along_normal, &cylindrical}) {
    EXPECT_EQ(r->n_moved, region.sum());
    for (Eigen::Index v = 0; v < generic.V.rows(); ++v)
      if (r->moved(v)) {
        EXPECT_NEAR(r->V.row(v).norm(), 1.0, 1e-3) << v;
      }
  }
  const int equator = (nv / 2 - 1) * nu;  // ring nv/2 - 1 lies at y = 0
  for (int i = 0; i < nu; ++i) {
    ASSERT_NEAR(generic.V(equator + i, 1), 0.0, 1e-12);
    EXPECT_LT((along_normal.V.row(equator + i) - cylindrical.V.row(equator + i)).norm(), 1e-9) << i;
  }
}

TEST(FineFit, SmoothingDampsScanNoise) {
  Mesh noisy = test::make_icosphere(4, 1.0);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> noise(-0.004, 0.004);
  for (Eigen::Index v = 0; v < noisy.V.rows(); ++v) noisy.V.row(v) *= 1.0 + noise(rng);
  const ScanSurface scan(noisy.V, noisy.F);
  const Mesh generic = test::make_ellipsoid(64, 32, 0.97, 0.97, 0.97);
  const Eigen::VectorXi region = all_of(generic);

  // Mean deviation of a moved vertex's displacement from its moved neighbours' mean.
  auto roughness = [&](const FineFitResult& r) {
    std::vector<std::vector<Eigen::Index>> neighbours(generic.V.rows());
    for (Eigen::Index f = 0; f < generic.F.rows(); ++f)
      for (int k = 0; k < 3; ++k) neighbours[generic.F(f, k)].push_back(generic.F(f, (k + 1) % 3));
    double total = 0.0;
    Eigen::Index count = 0;
    for (Eigen::Index v = 0; v < generic.V.rows(); ++v) {
      if (!r.moved(v)) continue;
      Eigen::RowVector3d mean = Eigen::RowVector3d::Zero();
      int n = 0;
      for (const Eigen::Index u : neighbours[v])
        if (r.moved(u)) {
          mean += r.V.row(u) - generic.V.row(u);
          ++n;
        }
      if (n == 0) continue;
      total += ((r.V.row(v) - generic.V.row(v)) - mean / n).norm();
      ++count;
    }
    return total / static_cast<double>(count);
  };

  FineFitOptions options;
  options.max_distance = 0.1;
  const FineFitResult raw = fine_fit(generic, region, scan, options);
  options.smoothing_iterations = 5;
  const FineFitResult smooth = fine_fit(generic, region, scan, options);
  EXPECT_EQ(raw.moved, smooth.moved);
  EXPECT_EQ(raw.n_moved, smooth.n_moved);
  EXPECT_GT(raw.n_moved, region.sum() - 10);
  expect_unmoved_stay(generic, region, smooth);
  EXPECT_LT(roughness(smooth), 0.5 * roughness(raw));
  // Smoothing moves vertices off the noisy scan, but stays within the noise band.
  for (Eigen::Index v = 0; v < generic.V.rows(); ++v)
    if (smooth.moved(v)) {
      EXPECT_NEAR(smooth.V.row(v).norm(), 1.0, 0.005) << v;
    }
}

TEST(FineFit, RejectsBadInput) {
  const Mesh sphere = test::make_icosphere(2, 1.0);
  const ScanSurface scan(sphere.V, sphere.F);
  const Mesh generic = test::make_ellipsoid(16, 8, 0.9, 0.9, 0.9);
  const Eigen::VectorXi region = all_of(generic);
  EXPECT_THROW(fine_fit(generic, Eigen::VectorXi::Ones(generic.V.rows() - 1), scan, {}),
               InvalidInput);
  Eigen::VectorXi two = region;
  two(3) = 2;
  EXPECT_THROW(fine_fit(generic, two, scan, {}), InvalidInput);
  EXPECT_THROW(fine_fit(Mesh{}, Eigen::VectorXi(), scan, {}), InvalidInput);
  Mesh cloud;
  cloud.V = generic.V;
  EXPECT_THROW(fine_fit(cloud, region, scan, {}), InvalidInput);
  Mesh bad_index = generic;
  bad_index.F(0, 0) = static_cast<int>(generic.V.rows());
  EXPECT_THROW(fine_fit(bad_index, region, scan, {}), InvalidInput);
  Mesh nan_vertex = generic;
  nan_vertex.V(2, 1) = kNaN;
  EXPECT_THROW(fine_fit(nan_vertex, region, scan, {}), InvalidInput);

  auto with = [](auto change) {
    FineFitOptions options;
    change(options);
    return options;
  };
  for (const double d : {0.0, -1.0, kNaN})
    EXPECT_THROW(
        fine_fit(generic, region, scan, with([&](FineFitOptions& o) { o.max_distance = d; })),
        InvalidInput)
        << d;
  for (const double angle : {-1.0, 181.0, kNaN})
    EXPECT_THROW(fine_fit(generic, region, scan,
                          with([&](FineFitOptions& o) { o.max_normal_angle_deg = angle; })),
                 InvalidInput)
        << angle;
  EXPECT_THROW(
      fine_fit(generic, region, scan, with([](FineFitOptions& o) { o.smoothing_iterations = -1; })),
      InvalidInput);
  EXPECT_THROW(fine_fit(generic, region, scan, with([](FineFitOptions& o) {
                          o.axis_origin = Eigen::Vector3d(0, kNaN, 0);
                        })),
               InvalidInput);
  // Infinite reach is valid: every vertex with a hit moves.
  const FineFitResult r = fine_fit(generic, region, scan, with([](FineFitOptions& o) {
                                     o.max_distance = std::numeric_limits<double>::infinity();
                                   }));
  EXPECT_EQ(r.n_moved, region.sum());
}

TEST(FineFit, SpeedOfAHundredThousandVertices) {
  const Mesh generic = test::make_ellipsoid(400, 251, 0.97, 1.16, 0.88);  // 100,002 vertices
  const Mesh scan_mesh = test::make_ellipsoid(450, 223, 1.0, 1.2, 0.9);   // 199,800 triangles
  const auto t0 = std::chrono::steady_clock::now();
  const ScanSurface scan(scan_mesh.V, scan_mesh.F);
  const auto t1 = std::chrono::steady_clock::now();
  const Eigen::VectorXi region = all_of(generic);
  std::printf("[fine_fit] BVH over %ld triangles: %.3f s\n", static_cast<long>(scan.n_triangles()),
              std::chrono::duration<double>(t1 - t0).count());
  for (const ProjectionMode mode : kModes) {
    FineFitOptions options;
    options.mode = mode;
    options.max_distance = 0.1;
    const auto start = std::chrono::steady_clock::now();
    const FineFitResult r = fine_fit(generic, region, scan, options);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf(
        "[fine_fit] %s: %ld vertices in %.3f s: %ld moved, %ld no hit, %ld too far, %ld "
        "rejected by normal\n",
        name(mode), static_cast<long>(generic.V.rows()), seconds, static_cast<long>(r.n_moved),
        static_cast<long>(r.n_no_hit), static_cast<long>(r.n_too_far),
        static_cast<long>(r.n_rejected_normal));
    expect_counts_add_up(r, region);
    // Along the normal every vertex reaches the nearby scan; the horizontal rays near the
    // poles meet it too far away or too obliquely.
    if (mode == ProjectionMode::normal) {
      EXPECT_EQ(r.n_moved, region.sum());
    }
  }
}
