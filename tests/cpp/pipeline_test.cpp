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
#include "helpers/synthetic_scan.h"

using namespace head_recon;

using test::another_person;
using test::generic;
using test::range_scan;

namespace {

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
  const ScanSurface truth_surface(c.truth, t.mesh.F);
  Mesh scan = range_scan(truth_surface, 0.0015, true);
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
