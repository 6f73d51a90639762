#include "head_recon/rbf.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "head_recon/exceptions.h"

using namespace head_recon;

namespace {

Eigen::MatrixXd random_points(std::mt19937& rng, int count, double half_width = 1.0) {
  std::uniform_real_distribution<double> coordinate(-half_width, half_width);
  Eigen::MatrixXd points(count, 3);
  for (int i = 0; i < count; ++i)
    for (int k = 0; k < 3; ++k) points(i, k) = coordinate(rng);
  return points;
}

// A smooth, non-polynomial displacement field.
Eigen::MatrixXd smooth_field(const Eigen::MatrixXd& points) {
  Eigen::MatrixXd d(points.rows(), 3);
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    const double x = points(i, 0), y = points(i, 1), z = points(i, 2);
    d.row(i) << 0.1 * std::sin(2 * x) * std::cos(y), 0.1 * std::cos(x + z),
        0.1 * std::sin(y * z + x);
  }
  return d;
}

double rms(const Eigen::MatrixXd& a) { return std::sqrt(a.rowwise().squaredNorm().mean()); }

// Expects InvalidInput whose message contains every one of `parts`.
template <typename Call>
void expect_invalid(Call&& call, std::initializer_list<std::string> parts) {
  try {
    call();
    ADD_FAILURE() << "no InvalidInput thrown";
  } catch (const InvalidInput& error) {
    const std::string message = error.what();
    for (const auto& part : parts)
      EXPECT_NE(message.find(part), std::string::npos) << "message: " << message;
  }
}

// The point at cylindrical (u, v) on a cylinder of the given radius around the y axis.
Eigen::RowVector3d cylindrical_point(double u, double v, double radius) {
  return Eigen::RowVector3d(radius * std::sin(u), v, radius * std::cos(u));
}

Eigen::MatrixXd cylindrical_polygon(const std::vector<Eigen::Vector2d>& uv, double radius) {
  Eigen::MatrixXd polygon(static_cast<Eigen::Index>(uv.size()), 3);
  for (std::size_t k = 0; k < uv.size(); ++k)
    polygon.row(static_cast<Eigen::Index>(k)) = cylindrical_point(uv[k].x(), uv[k].y(), radius);
  return polygon;
}

}  // namespace

TEST(Rbf, InterpolatesExactlyAtCentres) {
  std::mt19937 rng(1);
  const Eigen::MatrixXd centres = random_points(rng, 60);
  const Eigen::MatrixXd displacements = random_points(rng, 60, 0.5);
  for (const double k2 : {1.0, 2.0}) {
    RbfOptions options;
    options.k2 = k2;
    RbfDeformer deformer;
    EXPECT_FALSE(deformer.fitted());
    deformer.fit(centres, displacements, options);
    ASSERT_TRUE(deformer.fitted());
    EXPECT_EQ(deformer.kernel_weights().rows(), 60);
    EXPECT_EQ(deformer.polynomial_weights().rows(), 4);
    const Eigen::MatrixXd at_centres = deformer.evaluate(centres);
    EXPECT_LT((at_centres - displacements).cwiseAbs().maxCoeff(), 1e-9) << "k2 " << k2;
    // Side condition of the system: the kernel weights are orthogonal to the polynomials.
    EXPECT_LT(deformer.kernel_weights().colwise().sum().cwiseAbs().maxCoeff(), 1e-9);
  }
}

TEST(Rbf, FlatKernelFailsWithSolverErrorNotNaN) {
  // With a huge shift the kernel is nearly constant over the centres and G nearly singular.
  std::mt19937 rng(11);
  const Eigen::MatrixXd centres = random_points(rng, 60);
  RbfOptions flat;
  flat.k2 = 1e6;
  RbfDeformer deformer;
  EXPECT_THROW(deformer.fit(centres, random_points(rng, 60, 0.5), flat), SolverError);
  EXPECT_FALSE(deformer.fitted());
}

TEST(Rbf, ReproducesAffineFieldEverywhere) {
  std::mt19937 rng(2);
  const Eigen::MatrixXd centres = random_points(rng, 30);
  Eigen::Matrix3d linear;
  linear << 0.3, -0.2, 0.1, 0.05, 0.4, -0.3, -0.1, 0.2, 0.25;
  const Eigen::RowVector3d shift(0.5, -1.0, 2.0);
  const auto affine = [&](const Eigen::MatrixXd& p) -> Eigen::MatrixXd {
    return (p * linear.transpose()).rowwise() + shift;
  };
  RbfDeformer deformer;
  deformer.fit(centres, affine(centres));
  // Far outside the centres too: the polynomial carries the whole field.
  const Eigen::MatrixXd points = random_points(rng, 500, 5.0);
  EXPECT_LT((deformer.evaluate(points) - affine(points)).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT(deformer.kernel_weights().cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Rbf, MoreCentresApproximateSmoothFieldBetter) {
  std::mt19937 rng(3);
  const Eigen::MatrixXd probes = random_points(rng, 2000, 0.8);
  const Eigen::MatrixXd truth = smooth_field(probes);
  double previous = std::numeric_limits<double>::infinity();
  for (const int count : {16, 64, 256, 1024}) {
    const Eigen::MatrixXd centres = random_points(rng, count);
    RbfDeformer deformer;
    deformer.fit(centres, smooth_field(centres));
    const double error = rms(deformer.evaluate(probes) - truth);
    SCOPED_TRACE("centres " + std::to_string(count) + ", rms error " + std::to_string(error));
    EXPECT_LT(error, 0.5 * previous);
    EXPECT_LT(error, rms(truth));
    previous = error;
  }
}

TEST(Rbf, SameFieldInMetresAndMillimetres) {
  std::mt19937 rng(4);
  const Eigen::MatrixXd centres = random_points(rng, 40, 0.1);  // a face, in metres
  const Eigen::MatrixXd displacements = 0.1 * smooth_field(10.0 * centres);
  const Eigen::MatrixXd probes = random_points(rng, 300, 0.15);
  RbfDeformer metres, millimetres;
  metres.fit(centres, displacements);
  millimetres.fit(1000.0 * centres, 1000.0 * displacements);
  const Eigen::MatrixXd in_metres = metres.evaluate(probes);
  const Eigen::MatrixXd in_millimetres = millimetres.evaluate(1000.0 * probes);
  EXPECT_LT((in_millimetres / 1000.0 - in_metres).cwiseAbs().maxCoeff(),
            1e-9 * in_metres.cwiseAbs().maxCoeff());
  EXPECT_NEAR(millimetres.scale() / metres.scale(), 1000.0, 1e-9);
  EXPECT_LT((millimetres.evaluate(1000.0 * centres) - 1000.0 * displacements).cwiseAbs().maxCoeff(),
            1e-9 * 1000.0);
}

TEST(Rbf, RejectsBadCentresWithClearMessages) {
  std::mt19937 rng(5);
  Eigen::MatrixXd centres = random_points(rng, 12);
  const Eigen::MatrixXd displacements = random_points(rng, 12, 0.1);
  RbfDeformer deformer;

  Eigen::MatrixXd duplicate = centres;
  duplicate.row(7) = duplicate.row(3) + Eigen::RowVector3d::Constant(1e-13);
  expect_invalid([&] { deformer.fit(duplicate, displacements); },
                 {"centres 3 and 7", "remove one of them"});

  Eigen::MatrixXd coplanar = centres;
  coplanar.col(2) = 0.3 * coplanar.col(0) - 0.2 * coplanar.col(1);  // the plane z = 0.3x - 0.2y
  expect_invalid([&] { deformer.fit(coplanar, displacements); },
                 {"coplanar", "add a point off the plane"});

  Eigen::MatrixXd collinear(6, 3);
  for (int i = 0; i < 6; ++i) collinear.row(i) << i, 2.0 * i, -i;
  expect_invalid([&] { deformer.fit(collinear, displacements.topRows(6)); }, {"collinear"});

  expect_invalid([&] { deformer.fit(centres.topRows(3), displacements.topRows(3)); },
                 {"at least 4 centres"});
  expect_invalid([&] { deformer.fit(centres, displacements.topRows(11)); }, {"displacement"});
  expect_invalid([&] { deformer.fit(centres.leftCols(2), displacements.leftCols(2)); },
                 {"#n by 3"});

  Eigen::MatrixXd with_nan = centres;
  with_nan(5, 1) = std::numeric_limits<double>::quiet_NaN();
  expect_invalid([&] { deformer.fit(with_nan, displacements); }, {"centre 5", "NaN"});
  Eigen::MatrixXd displacement_inf = displacements;
  displacement_inf(2, 0) = std::numeric_limits<double>::infinity();
  expect_invalid([&] { deformer.fit(centres, displacement_inf); }, {"NaN or Inf"});

  RbfOptions small_shift;
  small_shift.k2 = 0.5;
  expect_invalid([&] { deformer.fit(centres, displacements, small_shift); }, {"k2"});

  EXPECT_FALSE(deformer.fitted());
  expect_invalid([&] { deformer.evaluate(centres); }, {"not fitted"});
}

TEST(Rbf, FailedFitKeepsPreviousFieldAndEvaluateChecksPoints) {
  std::mt19937 rng(6);
  const Eigen::MatrixXd centres = random_points(rng, 10);
  const Eigen::MatrixXd displacements = random_points(rng, 10, 0.1);
  RbfDeformer deformer;
  deformer.fit(centres, displacements);
  const Eigen::MatrixXd before = deformer.evaluate(centres);
  Eigen::MatrixXd duplicate = centres;
  duplicate.row(1) = duplicate.row(0);
  EXPECT_THROW(deformer.fit(duplicate, displacements), InvalidInput);
  ASSERT_TRUE(deformer.fitted());
  EXPECT_EQ(deformer.evaluate(centres), before);
  EXPECT_TRUE(before.allFinite());

  Eigen::MatrixXd bad = centres;
  bad(0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(deformer.evaluate(bad), InvalidInput);
  EXPECT_THROW(deformer.evaluate(Eigen::MatrixXd::Zero(4, 2)), InvalidInput);
  EXPECT_EQ(deformer.evaluate(Eigen::MatrixXd(0, 3)).rows(), 0);
}

TEST(Rbf, EvaluatesManyPointsInParallelLikeOneByOne) {
  std::mt19937 rng(7);
  const Eigen::MatrixXd centres = random_points(rng, 50);
  RbfDeformer deformer;
  deformer.fit(centres, smooth_field(centres));
  const Eigen::MatrixXd points = random_points(rng, 5000);
  const Eigen::MatrixXd batch = deformer.evaluate(points);
  for (Eigen::Index i = 0; i < points.rows(); i += 997)
    EXPECT_LT((deformer.evaluate(points.row(i)) - batch.row(i)).cwiseAbs().maxCoeff(), 1e-14);
}

namespace {

// Centres over a curved patch (a face-like bowl around the mouth): a lower-lip band just
// below y = 0, an upper-lip band just above it, and the rest elsewhere.
struct MouthLayout {
  Eigen::MatrixXd centres;
  Eigen::VectorXi centre_region;
  Eigen::MatrixXd vertices;
  Eigen::VectorXi vertex_region;
};

int mouth_region(double x, double y) {
  if (std::abs(x) > 0.4) return kElsewhere;
  if (y > -0.3 && y < -0.02) return kLowerLip;
  if (y > 0.02 && y < 0.3) return kUpperLip;
  return kElsewhere;
}

double bowl(double x, double y) { return 1.0 - 0.3 * (x * x + y * y); }

MouthLayout make_mouth_layout() {
  MouthLayout layout;
  const int n = 9, m = 41;
  std::vector<Eigen::RowVector3d> centres;
  std::vector<int> regions;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const double x = -1.0 + 2.0 * i / (n - 1), y = -1.0 + 2.0 * j / (n - 1);
      if (std::abs(x) < 0.4 && std::abs(y) < 0.02) continue;  // the mouth opening
      centres.emplace_back(x, y, bowl(x, y));
      regions.push_back(mouth_region(x, y));
    }
  layout.centres.resize(static_cast<Eigen::Index>(centres.size()), 3);
  layout.centre_region.resize(static_cast<Eigen::Index>(centres.size()));
  for (std::size_t c = 0; c < centres.size(); ++c) {
    layout.centres.row(static_cast<Eigen::Index>(c)) = centres[c];
    layout.centre_region(static_cast<Eigen::Index>(c)) = regions[c];
  }
  layout.vertices.resize(m * m, 3);
  layout.vertex_region.resize(m * m);
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < m; ++i) {
      const double x = -1.0 + 2.0 * i / (m - 1), y = -1.0 + 2.0 * j / (m - 1);
      layout.vertices.row(j * m + i) << x, y, bowl(x, y);
      layout.vertex_region(j * m + i) = mouth_region(x, y);
    }
  return layout;
}

}  // namespace

TEST(Rbf, LipsAreNotPulledByTheOtherLipsCentres) {
  const MouthLayout layout = make_mouth_layout();
  const Eigen::Index count = layout.centres.rows();
  ASSERT_GT((layout.centre_region.array() == kLowerLip).count(), 2);
  ASSERT_GT((layout.centre_region.array() == kUpperLip).count(), 2);
  ASSERT_GT((layout.vertex_region.array() == kUpperLip).count(), 20);

  // Shared motion everywhere; in the second case the lower lip also opens downwards.
  const Eigen::MatrixXd shared = smooth_field(layout.centres);
  Eigen::MatrixXd opened = shared;
  for (Eigen::Index c = 0; c < count; ++c)
    if (layout.centre_region(c) == kLowerLip) opened(c, 1) -= 0.2;

  const Eigen::MatrixXd closed_result = deform_by_regions(
      layout.vertices, layout.vertex_region, layout.centres, shared, layout.centre_region);
  const Eigen::MatrixXd opened_result = deform_by_regions(
      layout.vertices, layout.vertex_region, layout.centres, opened, layout.centre_region);

  // Moving only the lower lip's centres leaves every upper-lip vertex where it was ...
  double upper_change = 0.0, lower_change = 0.0;
  for (Eigen::Index v = 0; v < layout.vertices.rows(); ++v) {
    const double change = (opened_result.row(v) - closed_result.row(v)).norm();
    if (layout.vertex_region(v) == kUpperLip) upper_change = std::max(upper_change, change);
    if (layout.vertex_region(v) == kLowerLip) lower_change = std::max(lower_change, change);
  }
  EXPECT_LT(upper_change, 1e-12);
  EXPECT_GT(lower_change, 0.15);

  // ... whereas one field over all centres drags the upper lip along.
  RbfDeformer plain;
  plain.fit(layout.centres, opened);
  RbfDeformer plain_closed;
  plain_closed.fit(layout.centres, shared);
  double plain_upper_change = 0.0;
  for (Eigen::Index v = 0; v < layout.vertices.rows(); ++v)
    if (layout.vertex_region(v) == kUpperLip)
      plain_upper_change = std::max(
          plain_upper_change,
          (plain.evaluate(layout.vertices.row(v)) - plain_closed.evaluate(layout.vertices.row(v)))
              .norm());
  EXPECT_GT(plain_upper_change, 0.02);

  // Vertices elsewhere follow the field of all centres; vertices on a centre of their own
  // region move exactly by its displacement.
  const Eigen::MatrixXd plain_moved = layout.vertices + plain.evaluate(layout.vertices);
  for (Eigen::Index v = 0; v < layout.vertices.rows(); ++v) {
    if (layout.vertex_region(v) != kElsewhere) continue;
    ASSERT_LT((opened_result.row(v) - plain_moved.row(v)).norm(), 1e-12) << "vertex " << v;
  }
  int on_centre = 0;
  for (Eigen::Index v = 0; v < layout.vertices.rows(); ++v)
    for (Eigen::Index c = 0; c < count; ++c)
      if ((layout.vertices.row(v) - layout.centres.row(c)).norm() < 1e-12 &&
          layout.vertex_region(v) == layout.centre_region(c)) {
        EXPECT_LT((opened_result.row(v) - layout.centres.row(c) - opened.row(c)).norm(), 1e-9);
        ++on_centre;
      }
  EXPECT_GE(on_centre, 20);
}

TEST(Rbf, LidsAreRegionsLikeTheLips) {
  // The mouth layout with lid labels instead of lip labels gives the same deformation.
  const MouthLayout layout = make_mouth_layout();
  const Eigen::MatrixXd d = smooth_field(layout.centres);
  const auto as_lids = [](Eigen::VectorXi labels) {
    for (Eigen::Index i = 0; i < labels.size(); ++i)
      if (labels(i) == kLowerLip) labels(i) = kLowerLid;
      else if (labels(i) == kUpperLip) labels(i) = kUpperLid;
    return labels;
  };
  const Eigen::MatrixXd lips = deform_by_regions(layout.vertices, layout.vertex_region,
                                                 layout.centres, d, layout.centre_region);
  const Eigen::MatrixXd lids = deform_by_regions(layout.vertices, as_lids(layout.vertex_region),
                                                 layout.centres, d, as_lids(layout.centre_region));
  EXPECT_EQ(lips, lids);
  EXPECT_EQ(opposite_region(kUpperLid), kLowerLid);
  EXPECT_EQ(opposite_region(kLowerLid), kUpperLid);
  EXPECT_EQ(opposite_region(kUpperLip), kLowerLip);
  EXPECT_EQ(opposite_region(kElsewhere), -1);
}

// A face-like bowl with an open mouth below (y = -0.5) and an open eye above (y = +0.5),
// lips and lids labelled as their own regions.
int face_region(double x, double y) {
  if (std::abs(x) < 0.4 && y > -0.75 && y < -0.52) return kLowerLip;
  if (std::abs(x) < 0.4 && y > -0.48 && y < -0.25) return kUpperLip;
  if (std::abs(x) < 0.4 && y > 0.25 && y < 0.46) return kLowerLid;
  if (std::abs(x) < 0.4 && y > 0.54 && y < 0.8) return kUpperLid;
  return kElsewhere;
}

TEST(Rbf, AShutEyesUpperLidDoesNotDragTheLowerLidOrTheLips) {
  const int n = 11, m = 41;
  std::vector<Eigen::RowVector3d> centres;
  std::vector<int> regions;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const double x = -1.0 + 2.0 * i / (n - 1), y = -1.0 + 2.0 * j / (n - 1);
      const bool slit = std::abs(y - 0.5) < 0.04 || std::abs(y + 0.5) < 0.02;
      if (std::abs(x) < 0.4 && slit) continue;  // the eye's and the mouth's opening
      centres.emplace_back(x, y, bowl(x, y));
      regions.push_back(face_region(x, y));
    }
  const Eigen::Index count = static_cast<Eigen::Index>(centres.size());
  Eigen::MatrixXd C(count, 3);
  Eigen::VectorXi centre_region(count);
  for (Eigen::Index c = 0; c < count; ++c) {
    C.row(c) = centres[static_cast<std::size_t>(c)];
    centre_region(c) = regions[static_cast<std::size_t>(c)];
  }
  Eigen::MatrixXd V(m * m, 3);
  Eigen::VectorXi vertex_region(m * m);
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < m; ++i) {
      const double x = -1.0 + 2.0 * i / (m - 1), y = -1.0 + 2.0 * j / (m - 1);
      V.row(j * m + i) << x, y, bowl(x, y);
      vertex_region(j * m + i) = face_region(x, y);
    }
  for (int label : {kLowerLid, kUpperLid}) ASSERT_GT((centre_region.array() == label).count(), 2);

  // The open eye as it is, and the same eye shut: the upper lid's centres come down.
  const Eigen::MatrixXd open = smooth_field(C);
  Eigen::MatrixXd shut = open;
  for (Eigen::Index c = 0; c < count; ++c)
    if (centre_region(c) == kUpperLid) shut(c, 1) -= 0.25;
  const Eigen::MatrixXd open_result = deform_by_regions(V, vertex_region, C, open, centre_region);
  const Eigen::MatrixXd shut_result = deform_by_regions(V, vertex_region, C, shut, centre_region);
  double change[5] = {0, 0, 0, 0, 0};
  for (Eigen::Index v = 0; v < V.rows(); ++v) {
    double& c = change[vertex_region(v)];
    c = std::max(c, (shut_result.row(v) - open_result.row(v)).norm());
  }
  EXPECT_LT(change[kLowerLid], 1e-12);  // the lower lid stays ...
  EXPECT_GT(change[kUpperLid], 0.2);    // ... while the upper lid comes down to it
  // The lips are not lids: they follow the lid centres like everything else does, but
  // from further away.
  EXPECT_GT(change[kUpperLip], 0.0);
  EXPECT_LT(change[kUpperLip], change[kUpperLid] / 2);
}

TEST(Rbf, DeformByRegionsRejectsBadLabelsAndNamesTheField) {
  const MouthLayout layout = make_mouth_layout();
  const Eigen::MatrixXd displacements = smooth_field(layout.centres);
  Eigen::VectorXi bad = layout.vertex_region;
  bad(3) = 5;
  expect_invalid(
      [&] {
        deform_by_regions(layout.vertices, bad, layout.centres, displacements,
                          layout.centre_region);
      },
      {"vertex 3", "region 5"});
  expect_invalid(
      [&] {
        deform_by_regions(layout.vertices, layout.vertex_region.head(10), layout.centres,
                          displacements, layout.centre_region);
      },
      {"vertex_region"});

  // Two coinciding centres, one in each lip: fine for the lip fields, not for the rest.
  Eigen::MatrixXd centres = layout.centres;
  Eigen::VectorXi centre_region = layout.centre_region;
  Eigen::Index lower = -1, upper = -1;
  for (Eigen::Index c = 0; c < centres.rows(); ++c) {
    if (centre_region(c) == kLowerLip && lower < 0) lower = c;
    if (centre_region(c) == kUpperLip && upper < 0) upper = c;
  }
  ASSERT_GE(lower, 0);
  ASSERT_GE(upper, 0);
  centres.row(upper) = centres.row(lower);
  Eigen::VectorXi lips_only = layout.vertex_region;
  for (Eigen::Index v = 0; v < lips_only.size(); ++v)
    if (lips_only(v) == kElsewhere) lips_only(v) = kLowerLip;
  const Eigen::MatrixXd result =
      deform_by_regions(layout.vertices, lips_only, centres, displacements, centre_region);
  EXPECT_TRUE(result.allFinite());
  expect_invalid(
      [&] {
        deform_by_regions(layout.vertices, layout.vertex_region, centres, displacements,
                          centre_region);
      },
      {"field of all centres", std::to_string(lower), std::to_string(upper), "remove one"});
}

TEST(Rbf, RegionsFromPolygonsOnKnownLayout) {
  // Lower lip: a rectangle below v = 0; upper lip: an L shape above it (not convex).
  const std::vector<Eigen::Vector2d> lower_uv = {
      {-0.3, -0.2}, {0.3, -0.2}, {0.3, -0.05}, {-0.3, -0.05}};
  const std::vector<Eigen::Vector2d> upper_uv = {{-0.3, 0.05}, {0.3, 0.05}, {0.3, 0.15},
                                                 {0.0, 0.15},  {0.0, 0.3},  {-0.3, 0.3}};
  struct Probe {
    double u, v;
    int label;
  };
  const std::vector<Probe> probes = {
      {0.0, -0.1, kLowerLip},
      {0.25, -0.18, kLowerLip},
      {-0.29, -0.06, kLowerLip},
      {0.0, 0.1, kUpperLip},
      {-0.2, 0.25, kUpperLip},
      {0.2, 0.1, kUpperLip},
      {0.2, 0.25, kElsewhere},  // the notch of the L
      {0.0, 0.0, kElsewhere},
      {0.4, -0.1, kElsewhere},
      {-0.4, 0.1, kElsewhere},
      {0.0, -0.3, kElsewhere},
      {0.0, 0.4, kElsewhere},
      {M_PI, -0.1, kElsewhere},  // behind the head at the lower lip's height
  };
  Eigen::MatrixXd points(static_cast<Eigen::Index>(probes.size()), 3);
  for (std::size_t k = 0; k < probes.size(); ++k)  // radius does not matter in (u, v)
    points.row(static_cast<Eigen::Index>(k)) =
        cylindrical_point(probes[k].u, probes[k].v, 0.5 + 0.1 * static_cast<double>(k));

  for (const bool reversed : {false, true}) {
    Eigen::MatrixXd lower = cylindrical_polygon(lower_uv, 1.0);
    Eigen::MatrixXd upper = cylindrical_polygon(upper_uv, 0.8);
    if (reversed) {
      lower = lower.colwise().reverse().eval();
      upper = upper.colwise().reverse().eval();
    }
    const Eigen::VectorXi labels = regions_from_polygons(points, lower, upper);
    ASSERT_EQ(labels.size(), points.rows());
    for (std::size_t k = 0; k < probes.size(); ++k)
      EXPECT_EQ(labels(static_cast<Eigen::Index>(k)), probes[k].label)
          << "probe " << k << " (u " << probes[k].u << ", v " << probes[k].v << ")"
          << (reversed ? ", reversed winding" : "");
  }
}

TEST(Rbf, RegionsFromPolygonsAcrossTheBackSeamAndBadPolygons) {
  // A polygon straddling u = +-pi (behind the head).
  const std::vector<Eigen::Vector2d> back_uv = {
      {M_PI - 0.2, -0.1}, {-M_PI + 0.2, -0.1}, {-M_PI + 0.2, 0.1}, {M_PI - 0.2, 0.1}};
  const Eigen::MatrixXd back = cylindrical_polygon(back_uv, 1.0);
  const Eigen::MatrixXd front = cylindrical_polygon({{-0.1, 0.5}, {0.1, 0.5}, {0.0, 0.6}}, 1.0);
  Eigen::MatrixXd points(4, 3);
  points.row(0) = cylindrical_point(M_PI - 0.1, 0.0, 1.0);
  points.row(1) = cylindrical_point(-M_PI + 0.1, 0.0, 1.0);
  points.row(2) = cylindrical_point(0.0, 0.0, 1.0);
  points.row(3) = cylindrical_point(M_PI - 0.3, 0.0, 1.0);
  const Eigen::VectorXi labels = regions_from_polygons(points, back, front);
  EXPECT_EQ(labels(0), kLowerLip);
  EXPECT_EQ(labels(1), kLowerLip);
  EXPECT_EQ(labels(2), kElsewhere);
  EXPECT_EQ(labels(3), kElsewhere);

  expect_invalid([&] { regions_from_polygons(points, back.topRows(2), front); },
                 {"lower_polygon", "at least 3"});
  // A ring around the head is not a lip polygon.
  const Eigen::MatrixXd ring =
      cylindrical_polygon({{0.0, 0.0}, {2.0, 0.0}, {4.0, 0.0}, {6.0, 0.1}}, 1.0);
  expect_invalid([&] { regions_from_polygons(points, front, ring); },
                 {"upper_polygon", "winds around"});
  Eigen::MatrixXd nan_points = points;
  nan_points(1, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(regions_from_polygons(nan_points, back, front), InvalidInput);
}
