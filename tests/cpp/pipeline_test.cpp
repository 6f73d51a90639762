// The whole fit on a synthetic scan with ground truth: the template, deformed into
// "another person", scanned from the front as a range image (its own tessellation, only
// the front, a different pose and millimetres).
#include "head_recon/pipeline.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "head_recon/distance.h"
#include "head_recon/exceptions.h"
#include "head_recon/head_template.h"
#include "head_recon/scan_surface.h"
#include "helpers/meshes.h"
#include "helpers/synthetic_scan.h"

using namespace head_recon;

using test::another_person;
using test::generic;
using test::make_grid;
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
  EXPECT_EQ(r.flipped, 0);  // faces turned over from the subdivided generic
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

TEST(Pipeline, LaterFineFitPassesReachVerticesTheFirstLeft) {
  const HeadTemplate& t = generic();
  const Case c = make_case();
  // A threshold tight for the synthetic scan (the non-rigid fit leaves much of the face
  // 0.3-1 mm off) leaves unmoved vertices between fitted ones, as the 2 mm threshold does
  // under the nose and chin of real scans.
  FitOptions one;
  one.fine_fit.max_distance = 0.0004;
  one.fine_fit_passes = 1;
  const FitResult first = fit_head(c.scan, c.landmarks, t, one);
  FitOptions four = one;
  four.fine_fit_passes = 4;
  const FitResult more = fit_head(c.scan, c.landmarks, t, four);
  // Every vertex the first pass fitted stays fitted; the later passes add vertices the
  // seam smoothing carried to within the threshold, and those end closer to the scan.
  std::vector<Eigen::Index> added;
  for (Eigen::Index v = 0; v < first.fitted.size(); ++v) {
    if (first.fitted[v]) {
      ASSERT_EQ(more.fitted[v], 1) << "vertex " << v;
    } else if (more.fitted[v]) {
      added.push_back(v);
    }
  }
  EXPECT_EQ(more.report.fine_fit_moved, (more.fitted.array() == 1).count());
  EXPECT_EQ(more.report.fine_fit_moved, first.report.fine_fit_moved + static_cast<Eigen::Index>(added.size()));
  std::printf("  first pass %ld, later passes %zu\n", static_cast<long>(first.report.fine_fit_moved), added.size());
  ASSERT_GT(added.size(), 10u);
  const ScanSurface scan(c.scan.V, c.scan.F);
  Eigen::MatrixXd before(static_cast<Eigen::Index>(added.size()), 3), after(before.rows(), 3);
  for (size_t i = 0; i < added.size(); ++i) {
    before.row(static_cast<Eigen::Index>(i)) = first.mesh.V.row(added[i]);
    after.row(static_cast<Eigen::Index>(i)) = more.mesh.V.row(added[i]);
  }
  const double mean_before = scan.closest_points(before).distances.mean();
  const double mean_after = scan.closest_points(after).distances.mean();
  EXPECT_LT(mean_after, 0.5 * mean_before) << "mm, " << added.size() << " vertices";
  EXPECT_EQ(more.report.intersections, 0);
  EXPECT_EQ(more.report.flipped, 0);
  EXPECT_TRUE(more.report.topology_identical);
  FitOptions none;
  none.fine_fit_passes = 0;
  EXPECT_THROW(fit_head(c.scan, c.landmarks, t, none), InvalidInput);
}

TEST(Pipeline, GivenFacialKeyPointsEndAtTheirClosestScanPoint) {
  const HeadTemplate& t = generic();
  Case c = make_case();
  // Placement noise: 0.5 mm off in a different direction for every landmark.
  int k = 0;
  for (auto& [name, p] : c.landmarks.points) {
    const Eigen::Vector3d direction(std::sin(1.3 * k), std::cos(2.1 * k), std::sin(0.7 * k + 1));
    p += 0.5 * direction.normalized();
    ++k;
  }
  const FitResult pinned = fit_head(c.scan, c.landmarks, t);
  FitOptions off;
  off.pin_key_points = false;
  const FitResult free = fit_head(c.scan, c.landmarks, t, off);
  EXPECT_EQ(free.report.key_points_pinned, 0);
  EXPECT_GT(pinned.report.key_points_pinned, 8);
  const ScanSurface scan(c.scan.V, c.scan.F);
  double sum_pinned = 0, sum_free = 0;
  int on_scan = 0;
  for (const FeaturePoint& p : t.points) {
    if (!p.key || !c.landmarks.points.count(p.name) || (p.region != "face" && p.region != "upper_lip" &&
                                                        p.region != "lower_lip" && p.region != "eyelids"))
      continue;
    const Eigen::RowVector3d given = c.landmarks.points.at(p.name).transpose();
    const ClosestPoints near = scan.closest_points(given);
    if (near.distances[0] > 1.0) continue;  // mm: farther ones may be left to the fit
    // The vertex is the landmark's closest scan point (the pin is kept through the repair);
    // the face outline's points (iBUG 0 to 16) slide along the outline, on the scan.
    if (p.ibug68 >= 0 && p.ibug68 <= 16)
      EXPECT_LT(scan.closest_points(pinned.mesh.V.row(p.vertex)).distances[0], 1e-6) << p.name;
    else
      EXPECT_LT((pinned.mesh.V.row(p.vertex) - near.points.row(0)).norm(), 1e-6) << p.name;
    sum_pinned += (pinned.mesh.V.row(p.vertex) - given).norm();
    sum_free += (free.mesh.V.row(p.vertex) - given).norm();
    ++on_scan;
  }
  ASSERT_GT(on_scan, 8);
  EXPECT_LT(sum_pinned, sum_free);
  std::printf("  mean landmark residual: pinned %.3f mm, free %.3f mm (%d points)\n", sum_pinned / on_scan,
              sum_free / on_scan, on_scan);
  EXPECT_EQ(pinned.report.intersections, 0);
  EXPECT_EQ(pinned.report.flipped, 0);
  EXPECT_TRUE(pinned.report.topology_identical);
}

TEST(Pipeline, PointCloudIsReconstructedAtTheHeadOnly) {
  const HeadTemplate& t = generic();
  const Case c = make_case();
  // The range scan's vertices as a cloud, with a far-off cluster (a second person in the
  // frame, 1 m away) that the fit has no use for.
  Mesh cloud;
  const Eigen::Index n = c.scan.V.rows();
  cloud.V.resize(n + 500, 3);
  cloud.V.topRows(n) = c.scan.V;
  for (Eigen::Index i = 0; i < 500; ++i)
    cloud.V.row(n + i) = c.scan.V.row(i * 7 % n) + Eigen::RowVector3d(1000.0, 0.0, 0.0);
  const FitResult fit = fit_head(cloud, c.landmarks, t);
  EXPECT_TRUE(fit.report.scan_was_point_cloud);
  EXPECT_GT(fit.report.cloud_points_used, n / 2);
  EXPECT_LE(fit.report.cloud_points_used, n);
  EXPECT_TRUE(fit.report.topology_identical);
  EXPECT_LT(fit.report.scan_to_result_mean, 1.0);  // mm

  // A cloud with nothing at the face the landmarks describe: one line that says so.
  Mesh away = cloud;
  away.V.rowwise() += Eigen::RowVector3d(0.0, 800.0, 0.0);
  try {
    fit_head(away, c.landmarks, t);
    ADD_FAILURE() << "no InvalidInput";
  } catch (const InvalidInput& error) {
    EXPECT_NE(std::string(error.what()).find("lie at the head"), std::string::npos) << error.what();
  }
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

TEST(Pipeline, ReportsProgressAfterEveryStageAndStopsWhenAsked) {
  const HeadTemplate& t = generic();
  const Case c = make_case();
  FitOptions options;
  std::vector<std::pair<std::string, double>> calls;
  options.progress = [&calls](const std::string& stage, double fraction) {
    calls.emplace_back(stage, fraction);
    return true;
  };
  const FitResult fit = fit_head(c.scan, c.landmarks, t, options);
  ASSERT_EQ(calls.size(), fit.report.seconds.size());
  for (size_t i = 0; i < calls.size(); ++i) {
    EXPECT_EQ(calls[i].first, fit.report.seconds[i].stage);
    if (i > 0) {
      EXPECT_GT(calls[i].second, calls[i - 1].second);
    }
  }
  EXPECT_DOUBLE_EQ(calls.back().second, 1.0);

  // Returning false after the registration stops the fit there.
  int after_stop = 0;
  options.progress = [&after_stop](const std::string& stage, double) {
    if (after_stop > 0) ++after_stop;
    if (stage == "register") after_stop = 1;
    return stage != "register";
  };
  EXPECT_THROW(fit_head(c.scan, c.landmarks, t, options), Cancelled);
  EXPECT_EQ(after_stop, 1);
}

TEST(Pipeline, ReportJsonHoldsTheMeasures) {
  FitReport r;
  r.seconds = {{"register", 0.25}};
  r.scan_to_result_p95 = 1.5;
  r.flipped_before_repair = 3;
  r.landmark_residuals = {{"nose_tip", 0.5}};
  r.topology_identical = true;
  const std::string json = report_json(r);
  EXPECT_NE(json.find("\"register\":0.25"), std::string::npos) << json;
  EXPECT_NE(json.find("\"p95\":1.5"), std::string::npos) << json;
  EXPECT_NE(json.find("\"flipped_triangles\":{\"before_repair\":3,\"after\":0}"), std::string::npos) << json;
  EXPECT_NE(json.find("\"nose_tip\":0.5"), std::string::npos) << json;
  EXPECT_NE(json.find("\"topology_identical\":true"), std::string::npos) << json;
  EXPECT_EQ(json.find('\n'), std::string::npos);
  EXPECT_NE(report_json(r, 2).find('\n'), std::string::npos);
}

TEST(Pipeline, UsesNonKeyPointsPlacedByHand) {
  const HeadTemplate& t = generic();
  Case c = make_case();
  // A non-key point on the cheek, placed by hand 6 mm below where its drivers put it: the
  // result's vertex of that point follows the hand, not the derivation.
  const FeaturePoint* cheek = nullptr;
  for (const FeaturePoint& p : t.points)
    if (!p.key && p.position.z() > 0.05 && std::abs(p.position.x()) > 0.03 && std::abs(p.position.x()) < 0.05 &&
        p.position.y() < 0.0 && p.position.y() > -0.04) {
      cheek = &p;
      break;
    }
  ASSERT_NE(cheek, nullptr);
  const FitResult plain = fit_head(c.scan, c.landmarks, t);
  // The truth surface 6 mm below the plain fit's vertex, in the scan frame.
  const ScanSurface truth(c.truth, t.mesh.F);
  const Eigen::RowVector3d plain_generic =
      c.generic_to_scan.inverse().apply(plain.mesh.V.row(cheek->vertex)) - Eigen::RowVector3d(0, 0.006, 0);
  const Eigen::RowVector3d placed_generic = truth.closest_points(plain_generic).points.row(0);
  const Eigen::Vector3d placed = c.generic_to_scan.apply(placed_generic).transpose();
  c.landmarks.points[cheek->name] = placed;
  const FitResult moved = fit_head(c.scan, c.landmarks, t);
  const double to_placed = (moved.mesh.V.row(cheek->vertex).transpose() - placed).norm();
  const double plain_to_placed = (plain.mesh.V.row(cheek->vertex).transpose() - placed).norm();
  EXPECT_GT(plain_to_placed, 4.0);  // mm: the derivation alone does not put it there
  EXPECT_LT(to_placed, 2.0) << cheek->name;  // the pipeline's landmark target
}

TEST(Pipeline, EarPointsStayOffASurfaceInFrontOfThem) {
  // Something in front of each ear (a hand, hair, the cheek of a turned head): the front
  // view's ray through an ear point hits it first. The ear points are no facial points and
  // are not back-projected, so the ear is not pulled forward onto it.
  const HeadTemplate& t = generic();
  Case c = make_case();
  std::vector<const FeaturePoint*> ear;
  for (const FeaturePoint& p : t.points)
    if (!p.key && (p.region == "ears" || p.region == "scalp") && std::abs(p.position.x()) > 0.06) ear.push_back(&p);
  ASSERT_GE(ear.size(), 4u);
  // One wall per side, 8 mm in front of the person's ear points, in generic space; 60 by 60
  // cells, so its border is no hole the fit fills.
  Mesh scan = c.scan;
  const Mesh grid = make_grid(60, 60, false);
  std::vector<double> wall_z;
  for (double side : {-1.0, 1.0}) {
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
    for (const FeaturePoint* p : ear)
      if (p->position.x() * side > 0) {
        lo = lo.cwiseMin(c.truth.row(p->vertex).transpose());
        hi = hi.cwiseMax(c.truth.row(p->vertex).transpose());
      }
    const double z = hi.z() + 0.008;
    wall_z.push_back(z);
    Eigen::MatrixXd W(grid.V.rows(), 3);
    for (Eigen::Index v = 0; v < W.rows(); ++v)
      W.row(v) << lo.x() - 0.005 + grid.V(v, 0) * (hi.x() - lo.x() + 0.01),
          lo.y() - 0.005 + grid.V(v, 1) * (hi.y() - lo.y() + 0.01), z;
    W = c.generic_to_scan.apply(W);
    const Eigen::Index n = scan.V.rows(), m = scan.F.rows();
    const Eigen::MatrixXi F = triangulate(scan.F);
    scan.V.conservativeResize(n + W.rows(), 3);
    scan.V.bottomRows(W.rows()) = W;
    scan.F.resize(m + grid.F.rows(), 3);
    scan.F.topRows(m) = F;
    scan.F.bottomRows(grid.F.rows()) = grid.F.array() + static_cast<int>(n);
  }
  scan.N.resize(0, 3);
  const FitResult fit = fit_head(scan, c.landmarks, t);
  const Eigen::MatrixXd back = c.generic_to_scan.inverse().apply(fit.mesh.V);
  for (const FeaturePoint* p : ear) {
    const double wall = wall_z[p->position.x() > 0 ? 1 : 0];
    EXPECT_GT(wall - back(p->vertex, 2), 0.004) << p->name << " was pulled onto the surface in front of it";
  }
}
