#include "head_recon/feature_points.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "head_recon/exceptions.h"
#include "head_recon/head_template.h"
#include "head_recon/landmarks.h"
#include "helpers/meshes.h"

namespace head_recon {
namespace {

const HeadTemplate& generic() {
  static const HeadTemplate t = load_template(HEAD_RECON_SOURCE_DIR "/blend_templates");
  return t;
}

// The template's key points moved by x -> scale * R x + shift.
Landmarks moved_keys(double scale, const Eigen::Matrix3d& R, const Eigen::Vector3d& shift) {
  Landmarks l;
  for (const FeaturePoint& p : generic().points) {
    if (p.key) l.points[p.name] = scale * R * p.position + shift;
  }
  return l;
}

Eigen::MatrixXd moved_template(double scale, const Eigen::Matrix3d& R,
                               const Eigen::Vector3d& shift) {
  const Eigen::MatrixXd P = generic().positions();
  return ((scale * P * R.transpose()).rowwise() + shift.transpose()).eval();
}

TEST(TwoPointAffine, RecoversAKnownSimilarityExactly) {
  const double s = 1.7, angle = 0.6;
  const double a = s * std::cos(angle), b = s * std::sin(angle), c = 0.25, f = -1.5;
  auto map = [&](const Eigen::Vector2d& p) {
    return Eigen::Vector2d(a * p.x() + b * p.y() + c, -b * p.x() + a * p.y() + f);
  };
  const Eigen::Vector2d p1(0.3, -0.2), p2(-1.1, 0.9), p3(2.0, 5.0);
  const Eigen::Vector4d m = two_point_affine(p1, p2, map(p1), map(p2));
  EXPECT_NEAR(m[0], a, 1e-14);
  EXPECT_NEAR(m[1], b, 1e-14);
  EXPECT_NEAR(m[2], c, 1e-14);
  EXPECT_NEAR(m[3], f, 1e-14);
  EXPECT_LE((apply_two_point_affine(m, p3) - map(p3)).norm(), 1e-13);
  EXPECT_LE((apply_two_point_affine(m, p1) - map(p1)).norm(), 1e-14);
  EXPECT_LE((apply_two_point_affine(m, p2) - map(p2)).norm(), 1e-14);
  // Distances scale by s and angles are kept: a similarity, not a general affine map.
  EXPECT_NEAR((apply_two_point_affine(m, p3) - apply_two_point_affine(m, p1)).norm(),
              s * (p3 - p1).norm(), 1e-12);
}

TEST(TwoPointAffine, RejectsCoincidentOrNonFiniteControlPoints) {
  const Eigen::Vector2d p(1, 2);
  EXPECT_THROW(two_point_affine(p, p, Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 1)), InvalidInput);
  EXPECT_THROW(two_point_affine(p, Eigen::Vector2d(NAN, 0), p, p), InvalidInput);
}

TEST(DeriveFeaturePoints, TemplateKeyPointsGiveTheTemplate) {
  const Eigen::MatrixXd P = derive_feature_points(
      generic(), moved_keys(1.0, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero()));
  ASSERT_EQ(P.rows(), static_cast<Eigen::Index>(generic().points.size()));
  EXPECT_LE((P - generic().positions()).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(DeriveFeaturePoints, UniformScaleAndTranslationAreFollowedExactly) {
  const Eigen::Vector3d shift(0.02, -0.01, 0.035);
  const Eigen::MatrixXd P =
      derive_feature_points(generic(), moved_keys(1.15, Eigen::Matrix3d::Identity(), shift));
  EXPECT_LE((P - moved_template(1.15, Eigen::Matrix3d::Identity(), shift)).cwiseAbs().maxCoeff(),
            1e-14);
}

TEST(DeriveFeaturePoints, RotationInAViewIsFollowedInThatView) {
  const Eigen::Vector3d shift(0.01, 0.02, -0.03);
  // A roll (about z) is a similarity of the front view: x follows exactly.
  const Eigen::Matrix3d roll = Eigen::AngleAxisd(0.15, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::MatrixXd rolled = derive_feature_points(generic(), moved_keys(0.9, roll, shift));
  const Eigen::MatrixXd rolled_truth = moved_template(0.9, roll, shift);
  EXPECT_LE((rolled.col(0) - rolled_truth.col(0)).cwiseAbs().maxCoeff(), 1e-14);
  // A pitch (about x) is a similarity of the side view: z follows exactly.
  const Eigen::Matrix3d pitch =
      Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::MatrixXd pitched = derive_feature_points(generic(), moved_keys(1.1, pitch, shift));
  const Eigen::MatrixXd pitched_truth = moved_template(1.1, pitch, shift);
  EXPECT_LE((pitched.col(2) - pitched_truth.col(2)).cwiseAbs().maxCoeff(), 1e-14);
  // Key points are returned as given.
  const Landmarks given = moved_keys(1.1, pitch, shift);
  for (const int k : generic().key_indices()) {
    EXPECT_EQ(pitched.row(k).transpose(), given.points.at(generic().points[k].name));
  }
}

TEST(DeriveFeaturePoints, MovingADriverMovesOnlyThePointsItDrives) {
  const HeadTemplate& t = generic();
  Landmarks keys = moved_keys(1.0, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  keys.points["chin"] += Eigen::Vector3d(0.0, -0.01, 0.0);
  const Eigen::MatrixXd P = derive_feature_points(t, keys);
  const Eigen::MatrixXd T = t.positions();
  int driven = 0;
  for (const FeaturePoint& p : t.points) {
    if (p.key) continue;
    const bool by_chin = p.front_drivers[0] == "chin" || p.front_drivers[1] == "chin" ||
                         p.side_drivers[0] == "chin" || p.side_drivers[1] == "chin";
    const double moved = (P.row(p.index) - T.row(p.index)).norm();
    if (by_chin) {
      ++driven;
      EXPECT_GT(moved, 1e-4) << p.name;
    } else {
      EXPECT_LE(moved, 1e-15) << p.name;
    }
  }
  EXPECT_GT(driven, 0);
}

TEST(DeriveFeaturePoints, MissingKeyPointsAreNamed) {
  Landmarks keys = moved_keys(1.0, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  keys.points.erase("nasion");
  try {
    derive_feature_points(generic(), keys);
    FAIL() << "missing key point accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("nasion"), std::string::npos) << e.what();
  }
  keys = moved_keys(1.0, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  keys.points["chin"] = keys.points["mouth_corner_left"];  // drivers of some points coincide
  EXPECT_THROW(derive_feature_points(generic(), keys), InvalidInput);
}

TEST(Backproject, LandsOnAPlaneAndFlagsMisses) {
  const Mesh grid = test::make_grid(8, 8, true);  // z = 0 over [0, 1]^2
  const ScanSurface scan(grid.V, grid.F);
  Eigen::MatrixXd points(4, 3);
  points << 0.3, 0.4, 0.7,  //
      0.9, 0.1, -2.0,       // behind the plane: still the plane seen from the front
      1.5, 0.5, 0.1,        // off the plane: a miss
      0.5, 0.5, 0.3;
  Backprojection r = backproject(points, scan);
  EXPECT_TRUE(r.hit[0] && r.hit[1] && !r.hit[2] && r.hit[3]);
  EXPECT_LE((r.points.row(0) - Eigen::RowVector3d(0.3, 0.4, 0.0)).norm(), 1e-12);
  EXPECT_LE((r.points.row(1) - Eigen::RowVector3d(0.9, 0.1, 0.0)).norm(), 1e-12);
  EXPECT_EQ(r.points.row(2), points.row(2));  // a miss keeps its position

  BackprojectOptions near;
  near.max_distance = 0.5;
  r = backproject(points, scan, near);
  EXPECT_TRUE(!r.hit[0] && !r.hit[1] && !r.hit[2] && r.hit[3]);
  EXPECT_EQ(r.points.row(0), points.row(0));
}

TEST(Backproject, LandsOnTheVisibleSideOfASphere) {
  const Mesh sphere = test::make_icosphere(3, 0.1);
  const ScanSurface scan(sphere.V, sphere.F);
  Eigen::MatrixXd points(30, 3);
  for (int i = 0; i < 30; ++i) {
    const double angle = 0.7 * i, r = 0.08 * (i % 10) / 10.0;
    points.row(i) << r * std::cos(angle), r * std::sin(angle), 0.5 - 0.05 * (i % 7);
  }
  const Backprojection front = backproject(points, scan);
  ASSERT_TRUE(front.hit.all());
  const ClosestPoints on = scan.closest_points(front.points);
  for (int i = 0; i < 30; ++i) {
    EXPECT_LE(on.distances[i], 1e-12) << i;                // on the surface
    EXPECT_GT(front.points(i, 2), 0.0) << i;               // the half facing the viewer
    EXPECT_NEAR(front.points(i, 0), points(i, 0), 1e-12);  // moved along the view only
    EXPECT_NEAR(front.points(i, 1), points(i, 1), 1e-12);
  }
  BackprojectOptions from_left;
  from_left.view_direction = Eigen::Vector3d(-1, 0, 0);  // a side view from +x
  Eigen::MatrixXd side_points(1, 3);
  side_points << -3.0, 0.01, 0.02;
  const Backprojection side = backproject(side_points, scan, from_left);
  ASSERT_TRUE(side.hit[0]);
  EXPECT_GT(side.points(0, 0), 0.09);

  Eigen::MatrixXd bad = points;
  bad(3, 1) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(backproject(bad, scan), InvalidInput);
  BackprojectOptions zero;
  zero.view_direction.setZero();
  EXPECT_THROW(backproject(points, scan, zero), InvalidInput);
}

TEST(BackOfHead, TemplatePointsGiveTheTemplateBack) {
  const HeadTemplate& t = generic();
  ASSERT_FALSE(t.back_points.empty());
  const Eigen::MatrixXd B = back_of_head_points(t, t.positions());
  for (std::size_t i = 0; i < t.back_points.size(); ++i) {
    EXPECT_LE((B.row(static_cast<Eigen::Index>(i)).transpose() - t.back_points[i].position).norm(),
              1e-15);
  }
}

TEST(BackOfHead, ScaleWithTheSideViewProportion) {
  const HeadTemplate& t = generic();
  const Eigen::Vector3d shift(0.004, -0.006, 0.01);
  const double s = 1.2;
  const Eigen::MatrixXd given = moved_template(s, Eigen::Matrix3d::Identity(), shift);
  for (const double proportion : {1.0, 0.0, 0.5}) {
    const double applied = 1.0 + proportion * (s - 1.0);
    const Eigen::MatrixXd B = back_of_head_points(t, given, proportion);
    for (std::size_t i = 0; i < t.back_points.size(); ++i) {
      const BackPoint& b = t.back_points[i];
      const Eigen::Vector3d R = t.points[t.index_of(b.reference)].position;
      const Eigen::Vector3d R_given = given.row(t.index_of(b.reference)).transpose();
      Eigen::Vector3d expected = R_given + applied * (b.position - R);
      expected.x() = R_given.x();
      EXPECT_LE((B.row(static_cast<Eigen::Index>(i)).transpose() - expected).norm(), 1e-14)
          << "proportion " << proportion << ", " << b.name;
    }
  }
  EXPECT_THROW(back_of_head_points(t, given, -1.0), InvalidInput);
  EXPECT_THROW(back_of_head_points(t, given.topRows(5)), InvalidInput);
}

TEST(MirrorEdit, ReflectsTheEditedSideOntoTheOther) {
  const HeadTemplate& t = generic();
  Eigen::MatrixXd P = t.positions();
  const int left = t.index_of("eye_outer_corner_left"),
            right = t.index_of("eye_outer_corner_right");
  P.row(left) += Eigen::RowVector3d(0.003, -0.002, 0.001);
  const Eigen::MatrixXd M = mirror_edit(t, P, {"eye_outer_corner_left"});
  EXPECT_EQ(M.row(left), P.row(left));
  EXPECT_EQ(M.row(right), Eigen::RowVector3d(-P(left, 0), P(left, 1), P(left, 2)));
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    if (i != right) {
      EXPECT_EQ(M.row(i), P.row(i)) << t.points[i].name;
    }
  }
  const Eigen::MatrixXd shifted = mirror_edit(t, P, {"eye_outer_corner_left"}, 0.01);
  EXPECT_DOUBLE_EQ(shifted(right, 0), 0.02 - P(left, 0));
}

TEST(MirrorEdit, MirroringASymmetricTemplateChangesNothing) {
  const HeadTemplate& t = generic();
  std::vector<std::string> left;
  for (const FeaturePoint& p : t.points) {
    if (p.side == "left" || p.side == "mid") left.push_back(p.name);
  }
  const Eigen::MatrixXd M = mirror_edit(t, t.positions(), left);
  EXPECT_LE((M - t.positions()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_THROW(mirror_edit(t, t.positions(), {"eye_outer_corner_left", "eye_outer_corner_right"}),
               InvalidInput);
  EXPECT_THROW(mirror_edit(t, t.positions(), {"no_such_point"}), InvalidInput);
  EXPECT_THROW(mirror_edit(t, t.positions().topRows(3), {}), InvalidInput);
}

}  // namespace
}  // namespace head_recon
