// The whole fit on a synthetic scan with ground truth: the template, deformed into
// "another person", scanned from the front as a range image (its own tessellation, only
// the front, a different pose and millimetres).
#include "head_recon/pipeline.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <vector>

#include "head_recon/distance.h"
#include "head_recon/exceptions.h"
#include "head_recon/head_template.h"
#include "head_recon/scan_surface.h"

using namespace head_recon;

namespace {

const HeadTemplate& generic() {
  static const HeadTemplate t = load_template(HEAD_RECON_SOURCE_DIR "/blend_templates");
  return t;
}

/// The template deformed smoothly: wider, shorter, a fuller nose.
Eigen::MatrixXd another_person(const HeadTemplate& t) {
  Eigen::MatrixXd V = t.mesh.V;
  const Eigen::Vector3d nose = t.points[static_cast<size_t>(t.index_of("nose_tip"))].position;
  for (Eigen::Index v = 0; v < V.rows(); ++v) {
    Eigen::Vector3d p = V.row(v).transpose();
    const double bump = 0.004 * std::exp(-(p - nose).squaredNorm() / (2 * 0.012 * 0.012));
    p = Eigen::Vector3d(1.05 * p.x(), 0.97 * p.y(), 1.02 * p.z()) + Eigen::Vector3d(0, -0.3 * bump, bump);
    V.row(v) = p.transpose();
  }
  return V;
}

/// A front range scan of (V, F): rays along -z on a grid with `step` spacing, triangulated
/// where neighbouring hits are within `max_jump` in depth.
Mesh range_scan(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, double step, double max_jump) {
  const ScanSurface surface(V, F);
  const double x0 = -0.085, x1 = 0.085, y0 = -0.13, y1 = 0.11;
  const int nx = static_cast<int>((x1 - x0) / step) + 1, ny = static_cast<int>((y1 - y0) / step) + 1;
  Eigen::MatrixXd origins(nx * ny, 3), dirs(nx * ny, 3);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      origins.row(j * nx + i) << x0 + i * step, y0 + j * step, 1.0;
      dirs.row(j * nx + i) << 0, 0, -1;
    }
  const RayHits hits = surface.cast_rays(origins, dirs);
  std::vector<int> id(static_cast<size_t>(nx * ny), -1);
  std::vector<Eigen::RowVector3d> points;
  for (int k = 0; k < nx * ny; ++k)
    if (hits.hit[k] && hits.normals(k, 2) * 1.0 != 0) {
      id[static_cast<size_t>(k)] = static_cast<int>(points.size());
      points.push_back(hits.points.row(k));
    }
  std::vector<Eigen::RowVector3i> tris;
  auto ok = [&](int a, int b, int c) {
    if (a < 0 || b < 0 || c < 0) return false;
    const double za = points[a].z(), zb = points[b].z(), zc = points[c].z();
    return std::max({za, zb, zc}) - std::min({za, zb, zc}) < max_jump;
  };
  for (int j = 0; j + 1 < ny; ++j)
    for (int i = 0; i + 1 < nx; ++i) {
      const int a = id[j * nx + i], b = id[j * nx + i + 1], c = id[(j + 1) * nx + i + 1], d = id[(j + 1) * nx + i];
      if (ok(a, b, c)) tris.push_back({a, b, c});
      if (ok(a, c, d)) tris.push_back({a, c, d});
    }
  Mesh scan;
  scan.V.resize(static_cast<Eigen::Index>(points.size()), 3);
  for (size_t k = 0; k < points.size(); ++k) scan.V.row(static_cast<Eigen::Index>(k)) = points[k];
  scan.F.resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (size_t k = 0; k < tris.size(); ++k) scan.F.row(static_cast<Eigen::Index>(k)) = tris[k];
  // Keep only referenced vertices.
  return scan;
}

struct Case {
  Mesh scan;            // in the scan frame (mm, rotated, moved)
  Landmarks landmarks;  // key points in the scan frame
  Eigen::MatrixXd truth;  // the person, in generic space
  Similarity generic_to_scan;
};

Case make_case() {
  const HeadTemplate& t = generic();
  Case c;
  c.truth = another_person(t);
  Mesh scan = range_scan(c.truth, t.mesh.F, 0.0015, 0.004);
  c.generic_to_scan.scale = 1000.0;
  c.generic_to_scan.rotation = Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
  c.generic_to_scan.translation = Eigen::Vector3d(12, -300, 450);
  scan.V = c.generic_to_scan.apply(scan.V);
  c.scan = scan;
  for (const FeaturePoint& p : t.points)
    if (p.key && p.position.z() > 0.02)  // the user places the key points visible in the scan
      c.landmarks.points[p.name] = c.generic_to_scan.apply(c.truth.row(p.vertex)).transpose();
  return c;
}

}  // namespace

TEST(Pipeline, FitsASyntheticScanWithTheTemplatesTopology) {
  const HeadTemplate& t = generic();
  const Case c = make_case();
  ASSERT_GT(c.scan.F.rows(), 10000);
  const FitResult fit = fit_head(c.scan, c.landmarks, t);
  const FitReport& r = fit.report;
  EXPECT_TRUE(r.topology_identical);
  EXPECT_EQ(fit.mesh.F.cols(), 4);
  EXPECT_GT(r.fine_fit_moved, 1000);
  // Distances are in the scan's units (mm here).
  EXPECT_LT(r.scan_to_result_mean, 1.0) << "p95 " << r.scan_to_result_p95;
  EXPECT_LT(r.result_to_scan_mean, 0.2);
  EXPECT_EQ(r.intersections, 0);
  // The result, taken back to generic space, is close to the truth on the fitted face.
  const Eigen::MatrixXd back = c.generic_to_scan.inverse().apply(fit.mesh.V);
  const ScanSurface truth(c.truth, t.mesh.F);
  std::vector<double> d;
  for (Eigen::Index v = 0; v < back.rows(); ++v)
    if (fit.fitted[v]) d.push_back(truth.closest_points(back.row(v)).distances[0]);
  Eigen::VectorXd dv = Eigen::Map<Eigen::VectorXd>(d.data(), static_cast<Eigen::Index>(d.size()));
  EXPECT_LT(distance_stats(dv).mean, 0.0005);
  for (const StageTime& s : r.seconds) std::printf("  %-16s %.3f s\n", s.stage.c_str(), s.seconds);
}

TEST(Pipeline, BadLandmarksAreClearErrors) {
  const HeadTemplate& t = generic();
  const Case c = make_case();
  Landmarks none;
  EXPECT_THROW(fit_head(c.scan, none, t), InvalidInput);
  Landmarks far = c.landmarks;
  far.points["nose_tip"] += Eigen::Vector3d(0, 0, 80);  // 8 cm in front of the face
  try {
    fit_head(c.scan, far, t);
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("nose_tip"), std::string::npos) << e.what();
  }
  EXPECT_THROW(fit_head(Mesh{}, c.landmarks, t), InvalidInput);
}
