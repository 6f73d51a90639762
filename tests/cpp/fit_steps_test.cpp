// Every step of the fit run alone, on a state the previous steps built from a synthetic
// scan: the template deformed into another person and scanned from the front as a range
// image (its own tessellation, a different pose, millimetres).
#include "head_recon/fit_steps.h"

#include <gtest/gtest.h>

#include <set>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "head_recon/decimate.h"
#include "head_recon/exceptions.h"
#include "head_recon/pipeline.h"
#include "head_recon/repair.h"
#include "head_recon/distance.h"
#include "head_recon/scan_surface.h"
#include "head_recon/self_intersections.h"
#include "helpers/synthetic_scan.h"

using namespace head_recon;

namespace {

struct Case {
  Mesh scan;            // in the scan frame (mm, rotated, moved)
  Landmarks landmarks;  // the key points visible in the scan, in the scan frame
  Similarity generic_to_scan;
};

Case make_case() {
  const HeadTemplate& t = test::generic();
  Case c;
  const Eigen::MatrixXd truth = test::another_person(t);
  const ScanSurface truth_surface(truth, t.mesh.F);
  c.scan = test::range_scan(truth_surface, 0.0015, true);
  c.generic_to_scan.scale = 1000.0;
  c.generic_to_scan.rotation =
      Eigen::AngleAxisd(-0.4, Eigen::Vector3d(0.1, 1, -0.2).normalized()).toRotationMatrix();
  c.generic_to_scan.translation = Eigen::Vector3d(-40, 120, 800);
  c.scan.V = c.generic_to_scan.apply(c.scan.V);
  for (const FeaturePoint& p : t.points)
    if (p.key && p.position.z() > 0.02)
      c.landmarks.points[p.name] = c.generic_to_scan.apply(truth.row(p.vertex)).transpose();
  return c;
}

/// The steps in fit_head's order; kSteps[k] runs step k.
enum Step {
  kRegister,
  kPrepare,
  kPlace,
  kFeaturePoints,
  kRough,
  kNonrigid,
  kSubdivide,
  kRefine,
  kFine,
  kPin,
  kSeam,
  kRigid,
  kRepair,
  kMeasure,
  kStepCount
};

void run_step(int step, FitState& s, const Case& c, const FitOptions& o) {
  const HeadTemplate& t = test::generic();
  switch (step) {
    case kRegister: return register_landmarks(s, c.scan, c.landmarks, t, o);
    case kPrepare: return prepare_surface(s, c.scan, t, o);
    case kPlace: return place_scan(s);
    case kFeaturePoints: return place_feature_points(s, t, o);
    case kRough: return fit_rough(s, t, o);
    case kNonrigid: return fit_nonrigid(s, t, o);
    case kSubdivide: return subdivide_fit(s, t, o);
    case kRefine: return refine_nonrigid(s, t, o);
    case kFine: return fit_fine(s, o);
    case kPin: return pin_key_points(s, t, o);
    case kSeam: return smooth_fit_seam(s, o);
    case kRigid: return carry_rigid_groups(s, t, o);
    case kRepair: return repair_fit(s, t, o);
    case kMeasure: return measure_fit(s, t, o);
  }
}

/// The case and the state before each step (before(kStepCount) is the finished fit),
/// built once for all tests.
class FitSteps : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    c_ = new Case(make_case());
    states_ = new std::vector<FitState>(1);
    for (int step = 0; step < kStepCount; ++step) {
      states_->push_back(states_->back());
      run_step(step, states_->back(), *c_, FitOptions{});
    }
  }
  static void TearDownTestSuite() {
    delete states_;
    delete c_;
  }
  static const Case& scan() { return *c_; }
  /// A copy of the state the steps before `step` left.
  static FitState before(int step) { return (*states_)[static_cast<size_t>(step)]; }

 private:
  static Case* c_;
  static std::vector<FitState>* states_;
};

Case* FitSteps::c_ = nullptr;
std::vector<FitState>* FitSteps::states_ = nullptr;

/// Distances of the rows `ids` of V to the surface.
Eigen::VectorXd distances(const ScanSurface& surface, const Eigen::MatrixXd& V, const std::vector<int>& ids) {
  Eigen::MatrixXd P(static_cast<Eigen::Index>(ids.size()), 3);
  for (size_t i = 0; i < ids.size(); ++i) P.row(static_cast<Eigen::Index>(i)) = V.row(ids[i]);
  return surface.closest_points(P).distances;
}

/// `s` after pin_key_points with options `o`.
FitState pinned_with(FitState s, const FitOptions& o) {
  pin_key_points(s, test::generic(), o);
  return s;
}

bool is_pinned(const FitState& s, Eigen::Index v) {
  return std::find(s.pinned_vertices.begin(), s.pinned_vertices.end(), v) != s.pinned_vertices.end();
}

double median(Eigen::VectorXd d) {
  std::sort(d.data(), d.data() + d.size());
  return d[d.size() / 2];
}

std::vector<int> ones(const Eigen::VectorXi& mask) {
  std::vector<int> ids;
  for (Eigen::Index v = 0; v < mask.size(); ++v)
    if (mask[v]) ids.push_back(static_cast<int>(v));
  return ids;
}

}  // namespace

TEST_F(FitSteps, RegisterPutsTheLandmarksOnTheTemplatesAndChecksThem) {
  const HeadTemplate& t = test::generic();
  FitState s = before(kRegister);
  register_landmarks(s, scan().scan, scan().landmarks, t, {});
  EXPECT_NEAR(s.registration.transform.scale, 0.001, 0.0001);  // mm -> m
  ASSERT_GE(s.registration_landmarks.size(), 3u);
  for (const std::string& name : s.registration_landmarks) {
    const Eigen::RowVector3d registered = s.registration.transform.apply(s.completed.points.at(name).transpose());
    // The person differs from the template by a few millimetres at the landmarks.
    EXPECT_LT((registered - t.points[static_cast<size_t>(t.index_of(name))].position.transpose()).norm(), 0.012)
        << name;
  }
  EXPECT_LT(s.report.registration_rms, 0.008);
  // Key points the scan does not show (behind the face) are estimated.
  EXPECT_FALSE(s.completed.estimated.empty());
  EXPECT_EQ(s.report.estimated_key_points, s.completed.estimated);

  FitOptions strict;
  strict.registration_checks.max_rms_fraction = 1e-4;
  EXPECT_THROW(register_landmarks(s, scan().scan, scan().landmarks, t, strict), InvalidInput);
  Landmarks in_metres = scan().landmarks;
  in_metres.units = "m";  // the data are millimetres
  EXPECT_THROW(register_landmarks(s, scan().scan, in_metres, t, {}), InvalidInput);
  FitOptions tolerant;
  tolerant.registration_checks.units_factor = 2000;
  EXPECT_NO_THROW(register_landmarks(s, scan().scan, in_metres, t, tolerant));
  Mesh huge = scan().scan;
  huge.V *= 100.0;  // the scan in other units than its landmarks
  EXPECT_THROW(register_landmarks(s, huge, scan().landmarks, t, {}), InvalidInput);
  EXPECT_THROW(register_landmarks(s, scan().scan, Landmarks{}, t, {}), InvalidInput);
}

TEST_F(FitSteps, PrepareFillsTheScansHoles) {
  const HeadTemplate& t = test::generic();
  // A hole of some 20 edges in the cheek, besides the holes the range scan has.
  Mesh punched = scan().scan;
  const Eigen::RowVector3d cheek = scan().generic_to_scan.apply(Eigen::RowVector3d(0.04, -0.01, 0.08));
  const ScanSurface surface(punched.V, punched.F);
  const Eigen::RowVector3d centre = surface.closest_points(cheek).points.row(0);
  std::vector<Eigen::Index> kept;
  for (Eigen::Index f = 0; f < punched.F.rows(); ++f) {
    Eigen::RowVector3d mid = Eigen::RowVector3d::Zero();
    for (int k = 0; k < 3; ++k) mid += punched.V.row(punched.F(f, k)) / 3.0;
    if ((mid - centre).norm() > 4.0) kept.push_back(f);  // mm
  }
  ASSERT_LT(kept.size(), static_cast<size_t>(punched.F.rows()));
  Eigen::MatrixXi F(static_cast<Eigen::Index>(kept.size()), 3);
  for (size_t i = 0; i < kept.size(); ++i) F.row(static_cast<Eigen::Index>(i)) = punched.F.row(kept[i]);
  punched.F = F;

  FitState plain = before(kPrepare);
  prepare_surface(plain, scan().scan, t, {});
  FitState s = before(kPrepare);
  prepare_surface(s, punched, t, {});
  EXPECT_FALSE(s.report.scan_was_point_cloud);
  EXPECT_EQ(s.report.holes_filled, plain.report.holes_filled + 1);
  EXPECT_GT(s.scan.F.rows(), punched.F.rows());
  EXPECT_EQ(s.report.scan_faces, s.scan.F.rows());
  // Still in the scan's frame: the original vertices are unchanged and first.
  EXPECT_EQ(s.scan.V.topRows(punched.V.rows()), punched.V);

  FitOptions small_holes;
  small_holes.fill_holes.max_hole_edges = 3;
  FitState open = before(kPrepare);
  prepare_surface(open, punched, t, small_holes);
  EXPECT_LT(open.report.holes_filled, s.report.holes_filled);
  FitState unregistered;
  EXPECT_THROW(prepare_surface(unregistered, punched, t, {}), InvalidInput);
}

TEST_F(FitSteps, PrepareDecimatesOnlyADenseScan) {
  const HeadTemplate& t = test::generic();
  FitState plain = before(kPrepare);
  prepare_surface(plain, scan().scan, t, {});
  EXPECT_EQ(plain.report.scan_decimated_from, 0);  // far below decimate_above: fitted as given
  EXPECT_EQ(plain.report.decimation_cell, 0.0);
  const Eigen::Index triangles = triangle_count(plain.scan.F);
  FitOptions dense;
  dense.decimate_above = triangles / 2;
  dense.decimate_to = triangles / 4;
  FitState s = before(kPrepare);
  prepare_surface(s, scan().scan, t, dense);
  EXPECT_EQ(s.report.scan_decimated_from, triangles);
  EXPECT_GT(s.report.decimation_cell, 0.0);
  EXPECT_EQ(s.report.scan_faces, s.scan.F.rows());
  EXPECT_NEAR(static_cast<double>(s.scan.F.rows()), static_cast<double>(triangles / 4), 0.15 * triangles / 4);
  EXPECT_EQ(s.scan.N.rows(), 0);  // what the fit never reads is dropped
  FitOptions bad;
  bad.decimate_to = 10;
  EXPECT_THROW(check_fit_options(bad), InvalidInput);
}

TEST_F(FitSteps, PrepareReconstructsACloudsHeadOnly) {
  const HeadTemplate& t = test::generic();
  // The scan's vertices as a cloud, with a far-off cluster the fit has no use for.
  Mesh cloud;
  const Eigen::Index n = scan().scan.V.rows();
  cloud.V.resize(n + 500, 3);
  cloud.V.topRows(n) = scan().scan.V;
  for (Eigen::Index i = 0; i < 500; ++i)
    cloud.V.row(n + i) = scan().scan.V.row(i * 7 % n) + Eigen::RowVector3d(1000.0, 0.0, 0.0);
  FitState s = before(kPrepare);
  prepare_surface(s, cloud, t, {});
  EXPECT_TRUE(s.report.scan_was_point_cloud);
  EXPECT_GT(s.report.cloud_points_used, n / 2);
  EXPECT_LE(s.report.cloud_points_used, n);
  EXPECT_GT(s.scan.F.rows(), 1000);
  EXPECT_EQ(s.facial.size(), t.mesh.V.rows());
  // Nothing of the surface is near the far cluster.
  EXPECT_LT(s.scan.V.col(0).maxCoeff(), scan().scan.V.col(0).maxCoeff() + 100.0);

  FitOptions too_many;
  too_many.cloud_crop.min_points = n + 1000;
  FitState again = before(kPrepare);
  EXPECT_THROW(prepare_surface(again, cloud, t, too_many), InvalidInput);
}

TEST_F(FitSteps, PlaceScanMovesTheScanIntoTheTemplatesFrame) {
  FitState s = before(kPlace);
  place_scan(s);
  ASSERT_NE(s.surface, nullptr);
  EXPECT_EQ(s.surface->n_vertices(), s.scan.V.rows());
  EXPECT_GT(s.boundary.edges, 100);  // the range scan's border
  EXPECT_EQ(s.boundary.triangles.size(), s.surface->n_triangles());
  // The registration landmarks lie on the moved scan (they were placed on the scan).
  for (const std::string& name : s.registration_landmarks)
    EXPECT_LT(s.surface->closest_points(s.key.points.at(name).transpose()).distances[0], 1e-3) << name;
  // In metres: about a face's size.
  const double diagonal = s.surface->bounds().diagonal().norm();
  EXPECT_GT(diagonal, 0.15);
  EXPECT_LT(diagonal, 0.5);
  FitState empty;
  EXPECT_THROW(place_scan(empty), InvalidInput);
}

TEST_F(FitSteps, FeaturePointsGoOntoTheScan) {
  const HeadTemplate& t = test::generic();
  FitState s = before(kFeaturePoints);
  place_feature_points(s, t, {});
  ASSERT_EQ(s.targets.rows(), static_cast<Eigen::Index>(t.points.size()));
  EXPECT_GT(s.report.feature_points_on_scan, 20);
  // The given key points first, then the back-projected hits, which are on the scan.
  size_t given = 0;
  for (const FeaturePoint& p : t.points) given += p.key && scan().landmarks.points.count(p.name);
  ASSERT_EQ(s.on_scan.size(), given + static_cast<size_t>(s.report.feature_points_on_scan));
  std::vector<int> hits(s.on_scan.begin() + static_cast<std::ptrdiff_t>(given), s.on_scan.end());
  EXPECT_LT(distances(*s.surface, s.targets, hits).maxCoeff(), 1e-9);
  for (int index : hits) EXPECT_FALSE(t.points[static_cast<size_t>(index)].key);

  FitOptions no_backprojection;
  no_backprojection.backproject.max_distance = 0;
  FitState none = before(kFeaturePoints);
  place_feature_points(none, t, no_backprojection);
  EXPECT_EQ(none.report.feature_points_on_scan, 0);
  EXPECT_EQ(none.on_scan.size(), given);

  // A registration landmark 3 cm in front of the face is named.
  FitState off = before(kFeaturePoints);
  const std::string name = off.registration_landmarks.front();
  off.key.points[name] += Eigen::Vector3d(0, 0, 0.03);
  try {
    place_feature_points(off, t, {});
    ADD_FAILURE() << "no InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
  }
  FitOptions lenient;
  lenient.registration_checks.max_landmark_distance = 0.05;
  EXPECT_NO_THROW(place_feature_points(off, t, lenient));
}

TEST_F(FitSteps, RoughFitPutsTheFeaturePointsAtTheirTargets) {
  const HeadTemplate& t = test::generic();
  FitState s = before(kRough);
  fit_rough(s, t, {});
  ASSERT_EQ(s.rough.V.rows(), t.mesh.V.rows());
  EXPECT_EQ(s.rough.F, t.mesh.F);
  double worst = 0, moved = 0;
  for (const FeaturePoint& p : t.points) {
    worst = std::max(worst, (s.rough.V.row(p.vertex) - s.targets.row(p.index)).norm());
    moved = std::max(moved, (s.rough.V.row(p.vertex) - t.mesh.V.row(p.vertex)).norm());
  }
  EXPECT_LT(worst, 1e-6);  // the RBF interpolates at its centres
  EXPECT_GT(moved, 1e-3);
  FitState empty;
  EXPECT_THROW(fit_rough(empty, t, {}), InvalidInput);
}

TEST_F(FitSteps, NonrigidFitBringsTheFaceCloserToTheScan) {
  const HeadTemplate& t = test::generic();
  FitState s = before(kNonrigid);
  const Eigen::MatrixXd rough = s.rough.V;
  fit_nonrigid(s, t, {});
  // Every vertex is fitted but the inner mouth's and the eye sockets'.
  ASSERT_EQ(s.fitted.size(), t.mesh.V.rows());
  std::set<int> inside;
  for (const char* group : {"mouth_bag", "eye_socket"}) {
    ASSERT_FALSE(t.vertex_groups.at(group).empty()) << group;
    inside.insert(t.vertex_groups.at(group).begin(), t.vertex_groups.at(group).end());
  }
  for (int v : inside) EXPECT_EQ(s.fitted[v], 0);
  EXPECT_EQ(s.fitted.sum(), t.mesh.V.rows() - static_cast<Eigen::Index>(inside.size()));
  std::vector<int> facial;
  for (int v : t.vertex_groups.at("face"))
    if (s.fitted[v]) facial.push_back(v);
  ASSERT_GT(facial.size(), 1000u);
  // Over the facial vertices the scan covers (half the facial region lies beyond the
  // range scan's border): the median distance.
  const double rough_median = median(distances(*s.surface, rough, facial));
  const double fitted_median = median(distances(*s.surface, s.rough.V, facial));
  std::printf("  facial vertices to the scan (median): rough %.3f mm, non-rigid %.3f mm\n", 1000 * rough_median,
              1000 * fitted_median);
  EXPECT_LT(fitted_median, 0.6 * rough_median);
  EXPECT_GT(s.report.nonrigid_matched, 1000);

  FitOptions off;
  off.nonrigid = false;
  FitState skipped = before(kNonrigid);
  fit_nonrigid(skipped, t, off);
  EXPECT_EQ(skipped.rough.V, rough);
  EXPECT_EQ(skipped.fitted, s.fitted);  // found anyway: the subdivision carries it

  // Groups the user keeps as the generic are not fitted; a name the template lacks is an error.
  FitOptions keep;
  keep.inherit_groups = {"scalp"};
  FitState kept = before(kNonrigid);
  fit_nonrigid(kept, t, keep);
  for (int v : t.vertex_groups.at("scalp")) EXPECT_EQ(kept.fitted[v], 0);
  FitOptions wrong;
  wrong.inherit_groups = {"hair"};
  FitState bad = before(kNonrigid);
  EXPECT_THROW(fit_nonrigid(bad, t, wrong), InvalidInput);
}

TEST_F(FitSteps, SubdivideCarriesTheFittedMaskWithoutTheCoarseGroups) {
  const HeadTemplate& t = test::generic();
  FitState s = before(kSubdivide);
  subdivide_fit(s, t, {});
  const Mesh& m = s.subdivided.mesh;
  Eigen::Index corners = 0;
  for (Eigen::Index f = 0; f < t.mesh.F.rows(); ++f) corners += face_size(t.mesh.F, f);
  EXPECT_EQ(m.F.rows(), corners);  // one Catmull-Clark level: n quads per n-gon
  ASSERT_EQ(s.subdivided.labels.size(), m.V.rows());
  // Labels on every fitted vertex but the ears' (fitted by the first non-rigid fit only).
  ASSERT_EQ(s.fitted.size(), t.mesh.V.rows());
  std::vector<int> ear(static_cast<size_t>(t.mesh.V.rows()), 0);
  for (int v : t.vertex_groups.at("ears")) ear[static_cast<size_t>(v)] = 1;
  for (Eigen::Index v = 0; v < t.mesh.V.rows(); ++v)
    ASSERT_EQ(s.subdivided.labels[v], ear[static_cast<size_t>(v)] ? 0 : s.fitted[v]) << v;
  FitOptions two;
  two.subdivide.levels = 2;
  FitState finer = before(kSubdivide);
  subdivide_fit(finer, t, two);
  EXPECT_EQ(finer.subdivided.mesh.F.rows(), 4 * corners);
}

TEST_F(FitSteps, FineFitPutsMovedVerticesOnTheScan) {
  FitState s = before(kFine);
  fit_fine(s, {});
  const Eigen::MatrixXd& start = s.subdivided.mesh.V;
  const std::vector<int> moved = ones(s.moved);
  EXPECT_GT(moved.size(), 1000u);
  EXPECT_EQ(s.report.fine_fit_moved, static_cast<Eigen::Index>(moved.size()));
  EXPECT_LT(distances(*s.surface, s.V, moved).maxCoeff(), 1e-9);
  for (Eigen::Index v = 0; v < s.V.rows(); ++v) {
    const double step = (s.V.row(v) - start.row(v)).norm();
    if (s.moved[v]) {
      ASSERT_EQ(s.subdivided.labels[v], 1) << v;
      ASSERT_LT(step, FitOptions{}.fine_fit.max_distance) << v;
    } else {
      ASSERT_EQ(step, 0.0) << v;
    }
  }
  FitOptions tight;
  tight.fine_fit.max_distance = 1e-4;
  FitState fewer = before(kFine);
  fit_fine(fewer, tight);
  EXPECT_LT(fewer.report.fine_fit_moved, s.report.fine_fit_moved);
}

TEST_F(FitSteps, PinPutsTheGivenPointsOnTheScan) {
  const HeadTemplate& t = test::generic();
  FitState s = before(kPin);
  const Eigen::Index moved_before = s.report.fine_fit_moved;
  pin_key_points(s, t, {});
  EXPECT_GT(s.report.key_points_pinned, 8);
  ASSERT_EQ(static_cast<Eigen::Index>(s.pinned_vertices.size()), s.report.key_points_pinned);
  EXPECT_LT(distances(*s.surface, s.V, s.pinned_vertices).maxCoeff(), 1e-9);
  for (const FeaturePoint& p : t.points) {
    if (std::find(s.pinned_vertices.begin(), s.pinned_vertices.end(), p.vertex) == s.pinned_vertices.end()) continue;
    EXPECT_TRUE(scan().landmarks.points.count(p.name)) << p.name;
    EXPECT_EQ(s.moved[p.vertex], 1);
    // At the landmark's closest scan point; the face outline's (iBUG 0 to 16) slide along
    // the outline, and are on the scan.
    if (p.ibug68 >= 0 && p.ibug68 <= 16) continue;
    const Eigen::RowVector3d closest = s.surface->closest_points(s.targets.row(p.index)).points.row(0);
    EXPECT_LT((s.V.row(p.vertex) - closest).norm(), 1e-12) << p.name;
  }
  EXPECT_EQ(s.report.fine_fit_moved, (s.moved.array() == 1).count());
  EXPECT_GE(s.report.fine_fit_moved, moved_before);

  FitOptions near_only;
  near_only.pin.max_distance = 0;
  FitState none = before(kPin);
  pin_key_points(none, t, near_only);
  EXPECT_EQ(none.report.key_points_pinned, 0);
  FitOptions off;
  off.pin_key_points = false;
  FitState skipped = before(kPin);
  pin_key_points(skipped, t, off);
  EXPECT_EQ(skipped.V, before(kPin).V);
}

TEST_F(FitSteps, ThePinsSpreadTurnsNoFaceOver) {
  // A landmark placed 2 cm off along the face (the mouth corner towards the cheek) and let
  // pin that far: a long move whose spread would fold the skin it carries.
  FitState start = before(kPin);
  const HeadTemplate& t = test::generic();
  const int corner = t.index_of("mouth_corner_left");
  ASSERT_GE(corner, 0);
  start.targets.row(corner) += Eigen::RowVector3d(0.02, 0.0, 0.0);
  for (double spread : {3.0, 6.0, 20.0}) {
    FitOptions wide;
    wide.pin.spread = spread;
    wide.pin.max_distance = 0.05;
    const FitState s = pinned_with(start, wide);
    ASSERT_EQ(s.generic.mesh.V.rows(), s.V.rows());
    const Eigen::MatrixXi& F = s.subdivided.mesh.F;
    const Eigen::VectorXi was = flipped_faces(start.V, s.generic.mesh.V, F, wide.repair.min_cos);
    const Eigen::VectorXi now = flipped_faces(s.V, s.generic.mesh.V, F, wide.repair.min_cos);
    const std::set<int> before_set(was.data(), was.data() + was.size());
    // A face around a pinned vertex may turn with the pin itself; none other may.
    std::set<int> pinned(s.pinned_vertices.begin(), s.pinned_vertices.end());
    for (Eigen::Index k = 0; k < now.size(); ++k) {
      if (before_set.count(now[k])) continue;
      bool by_pin = false;
      for (int c = 0; c < face_size(F, now[k]); ++c) by_pin = by_pin || pinned.count(F(now[k], c)) > 0;
      EXPECT_TRUE(by_pin) << "spread " << spread << ": face " << now[k] << " turned over";
    }
    EXPECT_GT((s.V - start.V).rowwise().norm().maxCoeff(), 0.0);
  }
}

TEST_F(FitSteps, WithoutOutlinePinsTheOutlineIsLeftToTheNonrigidFits) {
  const HeadTemplate& t = test::generic();
  const FitState start = before(kPin);
  const FitState all = pinned_with(start, {});
  FitOptions inner_only;
  inner_only.pin.outline = false;
  const FitState s = pinned_with(start, inner_only);
  int outline_given = 0, inner_pinned = 0;
  for (const FeaturePoint& p : t.points) {
    const bool outline = p.ibug68 >= 0 && p.ibug68 <= 16;
    if (outline && is_pinned(all, p.vertex)) {
      ++outline_given;
      EXPECT_FALSE(is_pinned(s, p.vertex)) << p.name;
    }
    if (!outline && is_pinned(all, p.vertex)) {
      ++inner_pinned;
      EXPECT_TRUE(is_pinned(s, p.vertex)) << p.name;
      EXPECT_EQ(s.V.row(p.vertex), all.V.row(p.vertex)) << p.name;
    }
  }
  EXPECT_GE(outline_given, 1);  // the sample scan gives the chin (iBUG 8) at least
  EXPECT_GT(inner_pinned, 8);
  EXPECT_EQ(s.report.key_points_pinned, all.report.key_points_pinned - outline_given);
}

TEST_F(FitSteps, APinnedVertexCarriesItsSurroundingsAlongTheScan) {
  const FitState start = before(kPin);
  FitOptions alone;
  alone.pin.spread = 0;
  const FitState one = pinned_with(start, alone);
  const FitState s = pinned_with(start, {});
  ASSERT_EQ(s.pinned_vertices, one.pinned_vertices);
  std::vector<int> carried_on_scan;
  Eigen::Index carried = 0, carried_alone = 0;
  for (Eigen::Index v = 0; v < s.V.rows(); ++v) {
    if (is_pinned(s, v)) {
      ASSERT_EQ(s.V.row(v), one.V.row(v)) << v;  // the pinned vertices end where they did alone
      continue;
    }
    carried_alone += one.V.row(v) != start.V.row(v);
    if (s.V.row(v) == start.V.row(v)) continue;
    ++carried;
    ASSERT_EQ(start.subdivided.labels[v], 1) << v;  // only the fitted region is carried
    if (start.moved[v]) carried_on_scan.push_back(static_cast<int>(v));
  }
  EXPECT_EQ(carried_alone, 0);
  EXPECT_GT(carried, 2 * static_cast<Eigen::Index>(s.pinned_vertices.size()));
  ASSERT_FALSE(carried_on_scan.empty());
  // The carried vertices that were on the scan are on it again.
  EXPECT_LT(distances(*s.surface, s.V, carried_on_scan).maxCoeff(), 1e-9);
}

TEST_F(FitSteps, PairsThatMeetArePinnedApartInTheGenericsOrder) {
  const HeadTemplate& t = test::generic();
  // Every meeting pair given, both targets where the fit put the lower one: a shut eye's
  // or a closed mouth's two points at one place (or, with noise, crossed).
  FitState start = before(kPin);
  std::vector<std::pair<int, int>> pairs;  // (vertex of a, vertex of b), a above b on the generic
  for (const auto& [a, b] : meeting_pairs(t)) {
    if (!(a < b)) continue;
    const int ia = t.index_of(a), ib = t.index_of(b);
    const int va = t.points[static_cast<size_t>(ia)].vertex, vb = t.points[static_cast<size_t>(ib)].vertex;
    for (const int index : {ia, ib}) {
      start.given.points[t.points[static_cast<size_t>(index)].name] = Eigen::Vector3d::Zero();  // given; the targets count
      if (std::find(start.on_scan.begin(), start.on_scan.end(), index) == start.on_scan.end())
        start.on_scan.push_back(index);
      start.targets.row(index) = start.V.row(vb);
    }
    pairs.emplace_back(va, vb);
  }
  ASSERT_GE(pairs.size(), 4u);
  FitOptions together;
  together.pin.min_separation = 0;
  const FitState met = pinned_with(start, together);
  const FitState s = pinned_with(start, {});
  const double gap = FitOptions{}.pin.min_separation;
  Eigen::Index checked = 0;
  for (const auto& [va, vb] : pairs) {
    if (!is_pinned(s, va) || !is_pinned(s, vb)) continue;
    ++checked;
    const Eigen::RowVector3d u = (t.mesh.V.row(va) - t.mesh.V.row(vb)).normalized();
    EXPECT_LT((met.V.row(va) - met.V.row(vb)).norm(), 1e-9);  // without the separation, at one point
    EXPECT_NEAR((s.V.row(va) - s.V.row(vb)).dot(u), gap, 1e-9);
    EXPECT_NEAR((s.V.row(va) + s.V.row(vb) - met.V.row(va) - met.V.row(vb)).norm(), 0.0, 1e-9);  // about their point
  }
  EXPECT_GE(checked, 4);
}

TEST_F(FitSteps, SeamSmoothingKeepsTheFittedVerticesAndAddsMore) {
  // A tight threshold leaves unmoved vertices between fitted ones for the later passes.
  FitOptions tight;
  tight.fine_fit.max_distance = 0.0004;
  FitState s = before(kFine);
  fit_fine(s, tight);
  const FitState first = s;
  smooth_fit_seam(s, tight);
  Eigen::Index added = 0, smoothed = 0;
  for (Eigen::Index v = 0; v < s.V.rows(); ++v) {
    if (first.moved[v]) {
      ASSERT_EQ(s.moved[v], 1) << v;
      ASSERT_EQ(s.V.row(v), first.V.row(v)) << v;  // fitted vertices stay exactly
    } else {
      added += s.moved[v];
      smoothed += !s.moved[v] && s.V.row(v) != first.V.row(v);
    }
  }
  EXPECT_GT(added, 10);
  EXPECT_GT(smoothed, 100);  // the seam's field moves the rest
  EXPECT_EQ(s.report.fine_fit_moved, (s.moved.array() == 1).count());

  FitOptions one_pass = tight;
  one_pass.fine_fit_passes = 1;
  FitState only_smoothed = first;
  smooth_fit_seam(only_smoothed, one_pass);
  EXPECT_EQ(only_smoothed.moved, first.moved);
}

TEST_F(FitSteps, RigidGroupsKeepTheGenericsShapeWhereTheFitPutsThem) {
  const HeadTemplate& t = test::generic();
  FitState s = before(kRigid);
  s.generic = subdivide_generic(t, FitOptions{}.subdivide);
  const Mesh& m = s.subdivided.mesh;
  Eigen::VectorXi ears = Eigen::VectorXi::Zero(t.mesh.V.rows());
  for (int v : t.vertex_groups.at("ears")) ears[v] = 1;
  const Eigen::VectorXi in_ears = subdivide(t.mesh, FitOptions{}.subdivide, {}, ears).labels;
  // A crumpled ear: every ear vertex pushed 4 mm along a pseudo-random direction.
  for (Eigen::Index v = 0; v < s.V.rows(); ++v)
    if (in_ears[v]) s.V.row(v) += 0.004 * Eigen::RowVector3d(std::sin(v * 1.3), std::cos(v * 2.1), std::sin(v * 0.7));
  const Eigen::MatrixXd crumpled = s.V;
  ASSERT_FALSE(self_intersections(s.V, m.F).empty());
  carry_rigid_groups(s, t, {});
  // Outside the ears nothing moves.
  for (Eigen::Index v = 0; v < s.V.rows(); ++v)
    if (!in_ears[v]) ASSERT_EQ(s.V.row(v), crumpled.row(v)) << v;
  // Inside each ear (x > 0 and x < 0 are the two ears) the result is the generic under the
  // similarity that best maps the generic's ear onto the crumpled one; the blend rings by
  // the ear's border are between the two.
  for (const double side : {1.0, -1.0}) {
    std::vector<int> ear;
    for (Eigen::Index v = 0; v < s.V.rows(); ++v)
      if (in_ears[v] && side * s.generic.mesh.V(v, 0) > 0) ear.push_back(static_cast<int>(v));
    ASSERT_GT(ear.size(), 100u);
    Eigen::Matrix3Xd from(3, static_cast<Eigen::Index>(ear.size())), to(3, from.cols());
    for (size_t i = 0; i < ear.size(); ++i) {
      from.col(static_cast<Eigen::Index>(i)) = s.generic.mesh.V.row(ear[i]).transpose();
      to.col(static_cast<Eigen::Index>(i)) = crumpled.row(ear[i]).transpose();
    }
    const Eigen::Matrix4d sim = Eigen::umeyama(from, to, true);
    Eigen::Index exact = 0;
    for (size_t i = 0; i < ear.size(); ++i) {
      const Eigen::Vector3d carried =
          sim.topLeftCorner<3, 3>() * from.col(static_cast<Eigen::Index>(i)) + sim.topRightCorner<3, 1>();
      exact += (carried - s.V.row(ear[i]).transpose()).norm() < 1e-9;
    }
    EXPECT_GT(exact, from.cols() / 3);
  }
  // The ears cut through themselves far less (what is left is in the blend rings).
  const auto ear_pairs = [&](const Eigen::MatrixXd& V) {
    size_t n = 0;
    for (const auto& [a, b] : self_intersections(V, m.F)) {
      bool ear_a = true, ear_b = true;
      for (int k = 0; k < m.F.cols(); ++k) {
        if (m.F(a, k) >= 0) ear_a = ear_a && in_ears[m.F(a, k)];
        if (m.F(b, k) >= 0) ear_b = ear_b && in_ears[m.F(b, k)];
      }
      n += ear_a && ear_b;
    }
    return n;
  };
  EXPECT_LT(4 * ear_pairs(s.V), ear_pairs(crumpled));
  // The repair's references hold the carried ears, or it would pull them back to the fold.
  for (Eigen::Index v = 0; v < s.V.rows(); ++v)
    if (in_ears[v]) {
      ASSERT_EQ(s.subdivided.mesh.V.row(v), s.V.row(v)) << v;
      if (s.unrefined.rows() == s.V.rows()) ASSERT_EQ(s.unrefined.row(v), s.V.row(v)) << v;
    }
  // With no rigid groups the step does nothing.
  FitOptions none;
  none.rigid_groups.clear();
  FitState unchanged = before(kRigid);
  unchanged.V = crumpled;
  carry_rigid_groups(unchanged, t, none);
  EXPECT_EQ(unchanged.V, crumpled);
}

TEST_F(FitSteps, RepairUndoesAFoldAndKeepsThePins) {
  const HeadTemplate& t = test::generic();
  FitState s = before(kRepair);
  // A fold: a facial vertex off the pins and lips pushed across its neighbours, along the
  // surface, by three edges.
  const Mesh& m = s.subdivided.mesh;
  Eigen::Index fold = -1;
  for (Eigen::Index v = 0; v < s.V.rows() && fold < 0; ++v)
    if (s.moved[v] && m.V(v, 0) > 0.03 && m.V(v, 1) > -0.02 && m.V(v, 1) < 0.0 &&
        std::find(s.pinned_vertices.begin(), s.pinned_vertices.end(), v) == s.pinned_vertices.end())
      fold = v;
  ASSERT_GE(fold, 0);
  s.V.row(fold) += Eigen::RowVector3d(0.0, 0.008, 0.001);
  const Eigen::MatrixXd folded = s.V;
  ASSERT_GT(self_intersections(s.V, m.F).size() + static_cast<size_t>(flipped_faces(s.V, m.V, m.F).size()), 0u);
  repair_fit(s, t, {});
  EXPECT_GT(s.report.intersections_before_repair + s.report.flipped_before_repair, 0);
  EXPECT_EQ(s.report.intersections, 0);
  EXPECT_EQ(s.report.flipped, 0);
  EXPECT_TRUE(self_intersections(s.V, m.F).empty());
  EXPECT_EQ(flipped_faces(s.V, s.generic.mesh.V, m.F).size(), 0);
  EXPECT_NE(s.V.row(fold), folded.row(fold));
  for (int v : s.pinned_vertices) EXPECT_EQ(s.V.row(v), folded.row(v)) << v;
  for (int v : t.lips.contour_upper) EXPECT_EQ(s.V.row(v), folded.row(v)) << v;
  // repair_fit builds the subdivided generic itself when the state has none.
  FitState built = before(kRepair);
  built.generic = SubdivisionResult{};
  repair_fit(built, t, {});
  EXPECT_EQ(built.generic.mesh.F, m.F);
}

// A fold the locks hold: an upper-lip contour vertex (locked, so the mouth stays open)
// pushed along the contour past its locked neighbour. The locked passes cannot undo it.
// Released against the fit before the refinement the fold stays (on this fixture that fit
// has self-intersections of its own at the lips, so the release leaves more faults and is
// not kept); released against the generic, the locks near it give way and it comes out,
// while the locks far from it stay.
TEST_F(FitSteps, RepairReleasesTheLocksThatHoldAFold) {
  const HeadTemplate& t = test::generic();
  const Mesh& m = before(kRepair).subdivided.mesh;
  const std::vector<int>& contour = t.lips.contour_upper;
  ASSERT_GE(contour.size(), 5u);
  const size_t i = contour.size() / 2 - 1;
  const int pushed = contour[i];
  const Eigen::RowVector3d along = before(kRepair).V.row(contour[i + 1]) - before(kRepair).V.row(pushed);
  const auto faults = [&](const FitState& s) {
    return self_intersections(s.V, m.F).size() + static_cast<size_t>(flipped_faces(s.V, s.generic.mesh.V, m.F).size());
  };
  FitOptions kept;
  kept.repair_release.rounds = 0;
  FitState held = before(kRepair);
  held.V.row(pushed) += 1.6 * along;
  const Eigen::MatrixXd folded = held.V;
  repair_fit(held, t, kept);
  ASSERT_GT(faults(held), 0u) << "the locked repair undid the fold: the test needs a fold it cannot";
  EXPECT_EQ(held.V.row(pushed), folded.row(pushed));

  FitState freed = before(kRepair);
  freed.V = folded;
  repair_fit(freed, t, {});
  std::printf("fold held by the lip contour: %zu faults with the locks kept, %zu released\n", faults(held),
              faults(freed));
  EXPECT_LT(faults(freed), faults(held));
  EXPECT_EQ(static_cast<size_t>(freed.report.intersections + freed.report.flipped), faults(freed));
  EXPECT_NE(freed.V.row(pushed), folded.row(pushed));
  for (int v : t.lips.contour_upper)
    if ((folded.row(v) - folded.row(pushed)).norm() > 0.03) {
      EXPECT_EQ(freed.V.row(v), folded.row(v)) << v;
    }

  FitOptions bad;
  bad.repair_release.rings = 0;
  EXPECT_THROW(check_fit_options(bad), InvalidInput);
  bad = {};
  bad.repair_release.pin_rings = -1;
  EXPECT_THROW(check_fit_options(bad), InvalidInput);
}

TEST_F(FitSteps, RepairPullsReleasedPinsBack) {
  // A lower-lid landmark that placement noise put across the upper lid: its pin and the lid
  // margins hold a fold that only releasing the pin undoes. The pin then goes back as far
  // as a clean lid lets it, further than the patch blend alone takes it.
  const HeadTemplate& t = test::generic();
  const Mesh& m = before(kRepair).subdivided.mesh;
  const auto faults = [&](const FitState& s) {
    return self_intersections(s.V, m.F).size() + static_cast<size_t>(flipped_faces(s.V, s.generic.mesh.V, m.F).size());
  };
  const EyeLids& eye = t.lids.left;
  ASSERT_GE(eye.margin_lower.size(), 5u);
  const size_t i = eye.margin_lower.size() / 2;
  const int lower = eye.margin_lower[i], upper = eye.margin_upper[i];
  FitState folded = before(kRepair);
  folded.pinned_vertices.push_back(lower);
  folded.V.row(lower) += 1.6 * (folded.V.row(upper) - folded.V.row(lower));
  const Eigen::MatrixXd placed = folded.V;
  const auto offset = [&](const FitState& s, int v) { return (s.V.row(v) - placed.row(v)).norm(); };
  const auto offsets = [&](const FitState& s) {
    double sum = 0;
    for (int v : folded.pinned_vertices) sum += offset(s, v);
    return sum;
  };
  FitOptions unpulled;
  unpulled.repair_release.pin_rings = 0;
  FitState patch_only = folded, pulled = folded;
  repair_fit(patch_only, t, unpulled);
  repair_fit(pulled, t, {});
  std::printf("lid pin across the other lid: pins %.4g from their places after the patch blend, %.4g pulled back "
              "(the pushed one %.4g / %.4g); faults %zu / %zu\n", offsets(patch_only), offsets(pulled),
              offset(patch_only, lower), offset(pulled, lower), faults(patch_only), faults(pulled));
  EXPECT_LE(faults(pulled), faults(patch_only));
  EXPECT_LT(offsets(pulled), 0.9 * offsets(patch_only));
  EXPECT_LT(offset(pulled, lower), offset(patch_only, lower));
  EXPECT_GT(offset(pulled, lower), 0.0);  // all the way back is the fold again
}

TEST_F(FitSteps, MeasureTakesTheResultIntoTheScansFrame) {
  const HeadTemplate& t = test::generic();
  FitState s = before(kMeasure);
  measure_fit(s, t, {});
  EXPECT_TRUE(s.report.topology_identical);
  const Eigen::MatrixXd expected = s.registration.transform.inverse().apply(s.V);
  EXPECT_LT((s.output.V - expected).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT(s.report.result_to_scan_mean, 0.1);  // mm: the fitted vertices are on the scan
  EXPECT_LT(s.report.scan_to_result_mean, 1.0);
  EXPECT_EQ(s.report.landmark_residuals.size(), scan().landmarks.points.size());
  FitOptions generic_frame;
  generic_frame.output_in_scan_frame = false;
  FitState g = before(kMeasure);
  measure_fit(g, t, generic_frame);
  EXPECT_EQ(g.output.V, g.V);
  EXPECT_NEAR(g.report.scan_to_result_mean / g.registration.transform.scale, s.report.scan_to_result_mean,
              1e-9 * s.report.scan_to_result_mean);
  // The scan's points the result does not follow: counted beyond unfollowed_distance,
  // which the report gives in the output's units.
  EXPECT_EQ(s.report.scan_points_measured, s.scan.V.rows());
  EXPECT_NEAR(s.report.unfollowed_distance, 0.005 * s.registration.transform.inverse().scale, 1e-9);
  EXPECT_LT(s.report.scan_unfollowed, s.report.scan_points_measured / 20);
  const ScanSurface result(s.V, s.subdivided.mesh.F);
  const Eigen::VectorXd d = point_distances(s.scan.V, result);
  for (double limit : {0.0002, 0.001, 0.003}) {
    FitOptions o;
    o.unfollowed_distance = limit;
    FitState m = before(kMeasure);
    measure_fit(m, t, o);
    EXPECT_EQ(m.report.scan_unfollowed, (d.array() > limit).count()) << limit;
  }
  FitOptions bad;
  bad.unfollowed_distance = 0;
  EXPECT_THROW(check_fit_options(bad), InvalidInput);
}

TEST_F(FitSteps, TheStepsInOrderAreFitHead) {
  const FitResult fit = fit_head(scan().scan, scan().landmarks, test::generic());
  const FitState done = before(kStepCount);
  EXPECT_EQ(fit.mesh.V, done.output.V);
  EXPECT_EQ(fit.mesh.F, done.output.F);
  EXPECT_EQ(fit.fitted, done.moved);
  // The same report, but for the seconds.
  FitReport timed = fit.report, untimed = done.report;
  timed.seconds.clear();
  timed.total_seconds = 0;
  EXPECT_EQ(report_json(timed), report_json(untimed));
  EXPECT_EQ(fit.report.seconds.size(), 10u);
}

TEST(FitOptions, OutOfRangeOptionsAreNamed) {
  EXPECT_NO_THROW(check_fit_options({}));
  FitOptions o;
  o.subdivide.levels = 4;
  EXPECT_THROW(check_fit_options(o), InvalidInput);
  o = {};
  o.fine_fit_passes = 0;
  EXPECT_THROW(check_fit_options(o), InvalidInput);
  o = {};
  o.rigid_blend_rings = 0;
  EXPECT_THROW(check_fit_options(o), InvalidInput);
  o = {};
  o.nonrigid_rest_rough = 1.5;
  EXPECT_THROW(check_fit_options(o), InvalidInput);
  o.nonrigid_rest_rough = -0.1;
  EXPECT_THROW(check_fit_options(o), InvalidInput);
  o = {};
  o.cloud_cell_edges = 0;
  EXPECT_THROW(check_fit_options(o), InvalidInput);
  o = {};
  o.pin.min_separation = -1;
  EXPECT_THROW(check_fit_options(o), InvalidInput);
  o = {};
  o.pin.spread = -1;
  EXPECT_THROW(check_fit_options(o), InvalidInput);
  o = {};
  o.pin.spread_min_radius = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(check_fit_options(o), InvalidInput);
  o = {};
  o.pin.max_distance = -1;
  try {
    check_fit_options(o);
    ADD_FAILURE() << "no InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("pin"), std::string::npos) << e.what();
  }
  // The defaults the fit has always used.
  const FitOptions d;
  EXPECT_EQ(d.fine_fit.max_distance, 0.002);
  EXPECT_EQ(d.backproject.max_distance, 0.02);
  EXPECT_EQ(d.reconstruct.threads, 1);
  EXPECT_EQ(d.seam_carry.max_centres, 400);
  EXPECT_EQ(d.seam_carry.rings, 0);
  EXPECT_EQ(d.pin.max_distance, 0.005);
  EXPECT_EQ(d.pin.on_border_distance, 0.001);
  EXPECT_EQ(d.pin.spread, 6.0);
  EXPECT_TRUE(d.pin.outline);
  EXPECT_EQ(d.pin.min_separation, 0.0002);
  EXPECT_EQ(d.repair.rings, 2);
  EXPECT_EQ(d.repair_retry_rings, 4);
  EXPECT_EQ(d.repair_fallback_rings, 50);
  EXPECT_EQ(d.nonrigid_fit.constraint_stiffness_ratio, 0.5);
  EXPECT_EQ(d.nonrigid_refine.constraint_stiffness_ratio, 0.5);
  EXPECT_EQ(d.subdivide.levels, 1);
}
