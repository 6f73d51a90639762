#include "head_recon/seam_smoothing.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "head_recon/exceptions.h"
#include "helpers/meshes.h"

using namespace head_recon;

namespace {

// A smooth displacement field standing in for the fine fit's motion of the face.
Eigen::RowVector3d fit_motion(const Eigen::RowVector3d& p) {
  return 0.05 * Eigen::RowVector3d(std::sin(3 * p.y()) + 0.5, std::cos(2 * p.x()),
                                   std::sin(2 * p.x() + p.y()) + 0.3);
}

// A grid bent into a paraboloid, so no border on it is planar.
Mesh make_bent_grid(int n, bool quads) {
  Mesh grid = test::make_grid(n, n, quads);
  for (Eigen::Index v = 0; v < grid.V.rows(); ++v)
    grid.V(v, 2) = grid.V(v, 0) * grid.V(v, 0) + grid.V(v, 1) * grid.V(v, 1);
  return grid;
}

struct Seam {
  Eigen::MatrixXd before, after;
  Eigen::VectorXi refined;
};

// Refines the vertices selected by `inside`, moving them by fit_motion.
template <typename Inside>
Seam make_seam(const Eigen::MatrixXd& V, Inside&& inside) {
  Seam seam{V, V, Eigen::VectorXi::Zero(V.rows())};
  for (Eigen::Index v = 0; v < V.rows(); ++v)
    if (inside(V.row(v))) {
      seam.refined(v) = 1;
      seam.after.row(v) += fit_motion(V.row(v));
    }
  return seam;
}

// Largest difference of displacement (from `before`) across an edge between a refined and
// an un-refined vertex: the step the seam shows.
double seam_jump(const Eigen::MatrixXi& F, const Seam& seam, const Eigen::MatrixXd& V) {
  double jump = 0.0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const int n = face_size(F, f);
    for (int k = 0; k < n; ++k) {
      const Eigen::Index a = F(f, k), b = F(f, (k + 1) % n);
      if (seam.refined(a) == seam.refined(b)) continue;
      jump = std::max(jump,
                      ((V.row(a) - seam.before.row(a)) - (V.row(b) - seam.before.row(b))).norm());
    }
  }
  return jump;
}

// The same measure for the ideal result, where every vertex moves by fit_motion.
double ideal_jump(const Eigen::MatrixXi& F, const Seam& seam) {
  Eigen::MatrixXd ideal = seam.before;
  for (Eigen::Index v = 0; v < ideal.rows(); ++v) ideal.row(v) += fit_motion(seam.before.row(v));
  return seam_jump(F, seam, ideal);
}

template <typename Call>
void expect_invalid(Call&& call, const std::string& part) {
  try {
    call();
    ADD_FAILURE() << "no InvalidInput thrown";
  } catch (const InvalidInput& error) {
    EXPECT_NE(std::string(error.what()).find(part), std::string::npos) << error.what();
  }
}

}  // namespace

TEST(SeamSmoothing, RingsFollowQuadSidesOnAGrid) {
  // Refined: the 4 by 4 corner block i, j <= 3 of an 11 by 11 vertex grid.
  const int n = 10, block = 3, rings = 3;
  for (const bool quads : {true, false}) {
    SCOPED_TRACE(quads ? "quads" : "triangles");
    const Mesh grid = make_bent_grid(n, quads);
    const auto id = [&](int i, int j) { return j * (n + 1) + i; };
    const Seam seam = make_seam(grid.V, [&](const Eigen::RowVector3d& p) {
      return p.x() <= block / double(n) + 1e-9 && p.y() <= block / double(n) + 1e-9;
    });
    SeamSmoothingOptions options;
    options.rings = rings;
    const SeamSmoothingResult result =
        smooth_seam(grid.F, seam.before, seam.after, seam.refined, options);

    std::vector<int> expected_border;
    for (int j = 0; j <= block; ++j)
      for (int i = 0; i <= block; ++i)
        if (i == block || j == block) expected_border.push_back(id(i, j));
    std::sort(expected_border.begin(), expected_border.end());
    ASSERT_EQ(result.border.size(), static_cast<Eigen::Index>(expected_border.size()));
    for (std::size_t k = 0; k < expected_border.size(); ++k)
      EXPECT_EQ(result.border(static_cast<Eigen::Index>(k)), expected_border[k]);

    // Quads: steps along sides only (Manhattan distance to the block). Triangles: the
    // diagonal (i, j)-(i+1, j+1) also counts, so the distance is the larger of the two.
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) {
        const int di = std::max(i - block, 0), dj = std::max(j - block, 0);
        int expected = quads ? di + dj : std::max(di, dj);
        if (di == 0 && dj == 0) expected = (i == block || j == block) ? 0 : -1;
        if (expected > rings) expected = -1;
        EXPECT_EQ(result.ring(id(i, j)), expected) << "vertex (" << i << ", " << j << ")";
      }

    for (Eigen::Index v = 0; v < grid.V.rows(); ++v)
      if (seam.refined(v)) {
        EXPECT_EQ(result.V.row(v), seam.after.row(v)) << "refined vertex " << v << " moved";
      }
  }
}

TEST(SeamSmoothing, UnrefinedPartFollowsTheFaceContinuously) {
  const Mesh sphere = test::make_icosphere(4);
  // A face-like cap whose border is not planar.
  const Seam seam = make_seam(
      sphere.V, [](const Eigen::RowVector3d& p) { return p.z() + 0.6 * p.x() * p.x() > 0.3; });
  const Eigen::Index refined_count = seam.refined.sum();
  ASSERT_GT(refined_count, 300);
  ASSERT_LT(refined_count, sphere.V.rows() - 300);

  const double unsmoothed = seam_jump(sphere.F, seam, seam.after);
  const double ideal = ideal_jump(sphere.F, seam);
  ASSERT_GT(unsmoothed, 5.0 * ideal);  // the fine fit leaves a real step

  SeamSmoothingOptions rbf_only;
  rbf_only.rings = 0;
  const SeamSmoothingResult field =
      smooth_seam(sphere.F, seam.before, seam.after, seam.refined, rbf_only);
  const SeamSmoothingResult full = smooth_seam(sphere.F, seam.before, seam.after, seam.refined);
  EXPECT_TRUE(full.V.allFinite());

  // The RBF step alone leaves a step no larger than the field's own variation across an
  // edge (plus a little interpolation error), far below the unsmoothed step.
  const double field_jump = seam_jump(sphere.F, seam, field.V);
  const double full_jump = seam_jump(sphere.F, seam, full.V);
  RecordProperty("unsmoothed_jump", std::to_string(unsmoothed));
  RecordProperty("ideal_jump", std::to_string(ideal));
  RecordProperty("rbf_jump", std::to_string(field_jump));
  RecordProperty("smoothed_jump", std::to_string(full_jump));
  EXPECT_LT(field_jump, 1.5 * ideal);
  EXPECT_LT(field_jump, 0.2 * unsmoothed);
  EXPECT_LT(full_jump, 0.5 * unsmoothed);

  // Near the border the un-refined vertices move as the face did.
  double near_error = 0.0, motion = 0.0;
  for (Eigen::Index v = 0; v < sphere.V.rows(); ++v) {
    if (full.ring(v) != 1) continue;
    const Eigen::RowVector3d expected = fit_motion(seam.before.row(v));
    near_error = std::max(near_error, (field.V.row(v) - seam.before.row(v) - expected).norm());
    motion = std::max(motion, expected.norm());
  }
  EXPECT_LT(near_error, 0.1 * motion);

  for (Eigen::Index v = 0; v < sphere.V.rows(); ++v)
    if (seam.refined(v)) {
      ASSERT_EQ(full.V.row(v), seam.after.row(v)) << "refined vertex " << v << " moved";
    }
  // Only ring vertices differ between the two runs.
  for (Eigen::Index v = 0; v < sphere.V.rows(); ++v)
    if (full.ring(v) < 1) {
      ASSERT_EQ(full.V.row(v), field.V.row(v)) << "vertex " << v;
    }
}

TEST(SeamSmoothing, RbfOnlyMatchesAFieldFittedOnTheBorder) {
  const Mesh sphere = test::make_icosphere(3);
  const Seam seam = make_seam(
      sphere.V, [](const Eigen::RowVector3d& p) { return p.z() + 0.6 * p.x() * p.x() > 0.3; });
  SeamSmoothingOptions options;
  options.rings = 0;
  const SeamSmoothingResult result =
      smooth_seam(sphere.F, seam.before, seam.after, seam.refined, options);
  Eigen::MatrixXd centres(result.border.size(), 3), displacements(result.border.size(), 3);
  for (Eigen::Index k = 0; k < result.border.size(); ++k) {
    centres.row(k) = seam.before.row(result.border(k));
    displacements.row(k) = seam.after.row(result.border(k)) - seam.before.row(result.border(k));
  }
  RbfDeformer field;
  field.fit(centres, displacements);
  const Eigen::MatrixXd expected = seam.before + field.evaluate(seam.before);
  for (Eigen::Index v = 0; v < sphere.V.rows(); ++v) {
    if (seam.refined(v)) continue;
    EXPECT_LT((result.V.row(v) - expected.row(v)).norm(), 1e-9) << "vertex " << v;
  }
}

TEST(SeamSmoothing, OnlyFollowersMoveAndTheyMoveAsInTheWholeSmoothing) {
  const Mesh sphere = test::make_icosphere(3);
  const Seam seam = make_seam(
      sphere.V, [](const Eigen::RowVector3d& p) { return p.z() + 0.6 * p.x() * p.x() > 0.3; });
  SeamSmoothingOptions all;
  all.rings = 2;
  const SeamSmoothingResult whole = smooth_seam(sphere.F, seam.before, seam.after, seam.refined, all);
  SeamSmoothingOptions some = all;
  some.followers = Eigen::VectorXi::Zero(sphere.V.rows());
  for (Eigen::Index v = 0; v < sphere.V.rows(); ++v)
    if (sphere.V(v, 1) > 0) some.followers(v) = 1;
  some.rings = 0;
  all.rings = 0;
  const SeamSmoothingResult field_only = smooth_seam(sphere.F, seam.before, seam.after, seam.refined, all);
  const SeamSmoothingResult part = smooth_seam(sphere.F, seam.before, seam.after, seam.refined, some);
  Eigen::Index followed = 0, kept = 0;
  for (Eigen::Index v = 0; v < sphere.V.rows(); ++v) {
    if (seam.refined(v) || some.followers(v) == 0) {
      ASSERT_EQ(part.V.row(v), seam.after.row(v)) << "vertex " << v;
      kept += seam.refined(v) == 0;
    } else {
      EXPECT_LT((part.V.row(v) - field_only.V.row(v)).norm(), 1e-12) << "vertex " << v;
      EXPECT_GT((part.V.row(v) - seam.after.row(v)).norm(), 0.0) << "vertex " << v;
      ++followed;
    }
  }
  EXPECT_GT(followed, 0);
  EXPECT_GT(kept, 0);
  // The border and rings do not depend on who follows.
  SeamSmoothingOptions ringed = some;
  ringed.rings = 2;
  const SeamSmoothingResult part_ringed = smooth_seam(sphere.F, seam.before, seam.after, seam.refined, ringed);
  EXPECT_EQ(part_ringed.border, whole.border);
  EXPECT_EQ(part_ringed.ring, whole.ring);
  for (Eigen::Index v = 0; v < sphere.V.rows(); ++v) {
    if (!seam.refined(v) && some.followers(v) == 0) {
      ASSERT_EQ(part_ringed.V.row(v), seam.after.row(v));
    }
  }
}

TEST(SeamSmoothing, LongBorderIsSubsampledAndStillFollows) {
  const Mesh sphere = test::make_icosphere(4);
  const Seam seam = make_seam(
      sphere.V, [](const Eigen::RowVector3d& p) { return p.z() + 0.6 * p.x() * p.x() > 0.3; });
  SeamSmoothingOptions few;
  few.max_centres = 24;
  few.rings = 0;
  const SeamSmoothingResult result =
      smooth_seam(sphere.F, seam.before, seam.after, seam.refined, few);
  ASSERT_GT(result.border.size(), 4 * few.max_centres);
  const double unsmoothed = seam_jump(sphere.F, seam, seam.after);
  EXPECT_LT(seam_jump(sphere.F, seam, result.V), 0.2 * unsmoothed);
  for (Eigen::Index v = 0; v < sphere.V.rows(); ++v)
    if (seam.refined(v)) {
      ASSERT_EQ(result.V.row(v), seam.after.row(v));
    }
}

TEST(SeamSmoothing, RejectsBadInput) {
  const Mesh grid = make_bent_grid(6, true);
  const Seam seam =
      make_seam(grid.V, [](const Eigen::RowVector3d& p) { return p.x() < 0.5 && p.y() < 0.5; });
  const auto call = [&](const Eigen::MatrixXi& F, const Eigen::MatrixXd& before,
                        const Eigen::MatrixXd& after, const Eigen::VectorXi& refined,
                        const SeamSmoothingOptions& options = {}) {
    return smooth_seam(F, before, after, refined, options);
  };
  EXPECT_NO_THROW(call(grid.F, seam.before, seam.after, seam.refined));

  expect_invalid([&] { call(grid.F, seam.before, seam.after.topRows(5), seam.refined); },
                 "V_after");
  expect_invalid([&] { call(grid.F, seam.before, seam.after, seam.refined.head(5)); },
                 "refined has 5");
  Eigen::VectorXi two = seam.refined;
  two(0) = 2;
  expect_invalid([&] { call(grid.F, seam.before, seam.after, two); }, "use 0");
  expect_invalid(
      [&] { call(grid.F, seam.before, seam.after, Eigen::VectorXi::Zero(seam.refined.size())); },
      "no vertex is marked refined");
  expect_invalid(
      [&] { call(grid.F, seam.before, seam.after, Eigen::VectorXi::Ones(seam.refined.size())); },
      "no border");
  Eigen::MatrixXi bad_faces = grid.F;
  bad_faces(2, 1) = static_cast<int>(grid.V.rows());
  expect_invalid([&] { call(bad_faces, seam.before, seam.after, seam.refined); }, "face 2");
  expect_invalid([&] { call(Eigen::MatrixXi::Zero(3, 5), seam.before, seam.after, seam.refined); },
                 "columns");
  Eigen::MatrixXd nan_after = seam.after;
  nan_after(4, 1) = std::numeric_limits<double>::quiet_NaN();
  expect_invalid([&] { call(grid.F, seam.before, nan_after, seam.refined); }, "NaN");
  SeamSmoothingOptions negative;
  negative.rings = -1;
  expect_invalid([&] { call(grid.F, seam.before, seam.after, seam.refined, negative); }, "rings");
  SeamSmoothingOptions short_followers;
  short_followers.followers = Eigen::VectorXi::Ones(3);
  expect_invalid([&] { call(grid.F, seam.before, seam.after, seam.refined, short_followers); },
                 "followers has 3");
  SeamSmoothingOptions bad_followers;
  bad_followers.followers = Eigen::VectorXi::Ones(seam.refined.size());
  bad_followers.followers(1) = -1;
  expect_invalid([&] { call(grid.F, seam.before, seam.after, seam.refined, bad_followers); },
                 "followers(1) is -1");
  SeamSmoothingOptions too_few;
  too_few.max_centres = 3;
  expect_invalid([&] { call(grid.F, seam.before, seam.after, seam.refined, too_few); },
                 "max_centres");

  // The border of a block on a flat grid lies in one plane, a straight border on one
  // line: the RBF's linear polynomial is undetermined on either.
  const Mesh flat = test::make_grid(6, 6, false);
  const Seam corner =
      make_seam(flat.V, [](const Eigen::RowVector3d& p) { return p.x() < 0.5 && p.y() < 0.5; });
  expect_invalid([&] { call(flat.F, corner.before, corner.after, corner.refined); }, "coplanar");
  const Seam half = make_seam(flat.V, [](const Eigen::RowVector3d& p) { return p.x() < 0.5; });
  expect_invalid([&] { call(flat.F, half.before, half.after, half.refined); }, "collinear");
}
