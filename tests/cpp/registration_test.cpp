#include "head_recon/registration.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <random>

#include "head_recon/exceptions.h"

using namespace head_recon;

namespace {

Eigen::MatrixXd random_points(std::mt19937& rng, int count) {
  std::uniform_real_distribution<double> coordinate(-1.0, 1.0);
  Eigen::MatrixXd points(count, 3);
  for (int i = 0; i < count; ++i)
    for (int k = 0; k < 3; ++k) points(i, k) = coordinate(rng);
  return points;
}

// A similarity with a rotation from a uniformly random unit quaternion, a log-uniform scale
// in [0.01, 100] and a translation in [-10, 10]^3.
Similarity random_similarity(std::mt19937& rng) {
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> log_scale(std::log(0.01), std::log(100.0));
  std::uniform_real_distribution<double> shift(-10.0, 10.0);
  Eigen::Quaterniond q(gauss(rng), gauss(rng), gauss(rng), gauss(rng));
  q.normalize();
  Similarity s;
  s.rotation = q.toRotationMatrix();
  s.scale = std::exp(log_scale(rng));
  s.translation = Eigen::Vector3d(shift(rng), shift(rng), shift(rng));
  return s;
}

double rms_distance(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return std::sqrt((a - b).rowwise().squaredNorm().mean());
}

}  // namespace

TEST(Registration, RecoversRandomSimilarityOnExactData) {
  for (unsigned seed = 1; seed <= 20; ++seed) {
    std::mt19937 rng(seed);
    const Similarity truth = random_similarity(rng);
    const Eigen::MatrixXd source = random_points(rng, 9);
    const Eigen::MatrixXd target = truth.apply(source);
    const RegisterResult result = register_similarity(source, target);
    SCOPED_TRACE("seed " + std::to_string(seed) + ", scale " + std::to_string(truth.scale));
    EXPECT_NEAR((result.transform.rotation - truth.rotation).norm(), 0.0, 1e-9);
    EXPECT_NEAR(result.transform.scale / truth.scale, 1.0, 1e-9);
    EXPECT_NEAR((result.transform.translation - truth.translation).norm(), 0.0, 1e-9);
    EXPECT_NEAR(result.transform.rotation.determinant(), 1.0, 1e-12);
    EXPECT_LT(result.rms_residual, 1e-9 * truth.scale);
    ASSERT_EQ(result.residuals.size(), 9);
    EXPECT_LT(result.residuals.maxCoeff(), 1e-9 * truth.scale);
  }
}

TEST(Registration, NoisyDataLeavesResidualAtNoiseLevel) {
  std::mt19937 rng(7);
  const int count = 500;
  const double sigma = 0.01;
  const Similarity truth = random_similarity(rng);
  const Eigen::MatrixXd source = random_points(rng, count);
  Eigen::MatrixXd target = truth.apply(source);
  std::normal_distribution<double> noise(0.0, sigma);
  for (Eigen::Index i = 0; i < target.size(); ++i) target.data()[i] += noise(rng);

  const RegisterResult result = register_similarity(source, target);
  // 3 #P noisy coordinates, 7 fitted parameters: E[rms^2] = sigma^2 (3 #P - 7) / #P.
  const double expected = sigma * std::sqrt((3.0 * count - 7.0) / count);
  EXPECT_NEAR(result.rms_residual / expected, 1.0, 0.1);
  EXPECT_NEAR(result.rms_residual, rms_distance(result.transform.apply(source), target), 1e-12);
  EXPECT_LT(result.rms_residual, rms_distance(source, target));
  EXPECT_LT((result.transform.rotation - truth.rotation).norm(), 10 * sigma / truth.scale + 1e-3);
}

TEST(Registration, RigidModeKeepsUnitScale) {
  std::mt19937 rng(3);
  Similarity truth = random_similarity(rng);
  truth.scale = 2.5;
  const Eigen::MatrixXd source = random_points(rng, 12);
  const Eigen::MatrixXd target = truth.apply(source);
  RegisterOptions options;
  options.allow_scale = false;
  const RegisterResult rigid = register_similarity(source, target, options);
  EXPECT_EQ(rigid.transform.scale, 1.0);
  EXPECT_NEAR(rigid.transform.rotation.determinant(), 1.0, 1e-12);
  EXPECT_NEAR((rigid.transform.rotation - truth.rotation).norm(), 0.0, 1e-9);
  // A wrong (fixed) scale cannot fit the data exactly.
  EXPECT_GT(rigid.rms_residual, 0.1);
  EXPECT_LT(register_similarity(source, target).rms_residual, 1e-9);
}

TEST(Registration, NeverReturnsAReflection) {
  std::mt19937 rng(11);
  const Eigen::MatrixXd source = random_points(rng, 10);
  Eigen::MatrixXd mirrored = source;
  mirrored.col(0) *= -1.0;
  const RegisterResult result = register_similarity(source, mirrored);
  EXPECT_NEAR(result.transform.rotation.determinant(), 1.0, 1e-12);
  EXPECT_GT(result.rms_residual, 0.01);
}

TEST(Registration, InverseAndMatrixAreConsistent) {
  std::mt19937 rng(5);
  const Similarity s = random_similarity(rng);
  const Eigen::MatrixXd points = random_points(rng, 6);
  EXPECT_NEAR((s.inverse().apply(s.apply(points)) - points).norm(), 0.0, 1e-9);
  EXPECT_NEAR((s.matrix() * s.inverse().matrix() - Eigen::Matrix4d::Identity()).norm(), 0.0, 1e-9);

  Eigen::MatrixXd homogeneous(points.rows(), 4);
  homogeneous << points, Eigen::VectorXd::Ones(points.rows());
  const Eigen::MatrixXd by_matrix = (s.matrix() * homogeneous.transpose()).transpose();
  EXPECT_NEAR((by_matrix.leftCols(3) - s.apply(points)).norm(), 0.0, 1e-9);

  const Similarity back = from_matrix(s.matrix());
  EXPECT_NEAR(back.scale / s.scale, 1.0, 1e-12);
  EXPECT_NEAR((back.rotation - s.rotation).norm(), 0.0, 1e-12);
  EXPECT_NEAR((back.translation - s.translation).norm(), 0.0, 1e-12);
}

TEST(Registration, FromMatrixRejectsNonSimilarities) {
  Eigen::Matrix4d shear = Eigen::Matrix4d::Identity();
  shear(0, 1) = 0.3;
  EXPECT_THROW(from_matrix(shear), InvalidInput);
  Eigen::Matrix4d stretch = Eigen::Matrix4d::Identity();
  stretch(2, 2) = 2.0;
  EXPECT_THROW(from_matrix(stretch), InvalidInput);
  Eigen::Matrix4d mirror = Eigen::Matrix4d::Identity();
  mirror(0, 0) = -1.0;
  EXPECT_THROW(from_matrix(mirror), InvalidInput);
  Eigen::Matrix4d projective = Eigen::Matrix4d::Identity();
  projective(3, 0) = 0.1;
  EXPECT_THROW(from_matrix(projective), InvalidInput);
  Eigen::Matrix4d zero = Eigen::Matrix4d::Identity();
  zero.topLeftCorner<3, 3>().setZero();
  EXPECT_THROW(from_matrix(zero), InvalidInput);
  Eigen::Matrix4d nan = Eigen::Matrix4d::Identity();
  nan(1, 3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(from_matrix(nan), InvalidInput);
}

TEST(Registration, RejectsBadInput) {
  std::mt19937 rng(2);
  const Eigen::MatrixXd points = random_points(rng, 5);
  // Different counts.
  EXPECT_THROW(register_similarity(points, points.topRows(4)), InvalidInput);
  // Fewer than 3 pairs.
  EXPECT_THROW(register_similarity(points.topRows(2), points.topRows(2)), InvalidInput);
  // Wrong column count.
  EXPECT_THROW(register_similarity(points.leftCols(2), points.leftCols(2)), InvalidInput);
  // Non-finite values.
  Eigen::MatrixXd nan = points;
  nan(3, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(register_similarity(nan, points), InvalidInput);
  Eigen::MatrixXd inf = points;
  inf(0, 2) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(register_similarity(points, inf), InvalidInput);
  // Coincident source or target points.
  const Eigen::MatrixXd same = Eigen::MatrixXd::Constant(5, 3, 0.25);
  EXPECT_THROW(register_similarity(same, points), InvalidInput);
  EXPECT_THROW(register_similarity(points, same), InvalidInput);
  // Collinear points.
  Eigen::MatrixXd line(5, 3);
  for (int i = 0; i < 5; ++i)
    line.row(i) = Eigen::RowVector3d(1, 2, 3) + i * Eigen::RowVector3d(0.5, -1, 2);
  EXPECT_THROW(register_similarity(line, points), InvalidInput);
  EXPECT_THROW(register_similarity(points, line), InvalidInput);
  // Target points uncorrelated with the source (each pair of opposite source points maps
  // to one target point): zero cross-covariance, so the estimated scale is 0.
  Eigen::MatrixXd axes(6, 3);
  axes << 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1;
  Eigen::MatrixXd uncorrelated(6, 3);
  uncorrelated << 1, 0, 0, 1, 0, 0, 0, 2, 0, 0, 2, 0, 0, 0, 3, 0, 0, 3;
  EXPECT_THROW(register_similarity(axes, uncorrelated), InvalidInput);
  RegisterOptions rigid;
  rigid.allow_scale = false;
  EXPECT_NO_THROW(register_similarity(axes, uncorrelated, rigid));
}
