#include "head_recon/registration.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <cmath>
#include <sstream>
#include <string>

#include "head_recon/exceptions.h"

namespace head_recon {

namespace {

void check_points(const Eigen::MatrixXd& points, const std::string& what) {
  if (points.cols() != 3) {
    std::ostringstream msg;
    msg << "register_similarity: " << what << " points must be #P by 3, got " << points.rows()
        << " by " << points.cols();
    throw InvalidInput(msg.str());
  }
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    if (!points.row(i).allFinite()) {
      std::ostringstream msg;
      msg << "register_similarity: " << what << " point " << i << " is not finite (NaN or Inf)";
      throw InvalidInput(msg.str());
    }
  }
}

// Rejects point sets that cannot determine a rotation: all points equal, or all on a line.
void check_spread(const Eigen::MatrixXd& points, const std::string& what,
                  double collinear_tolerance) {
  const Eigen::RowVector3d centroid = points.colwise().mean();
  const Eigen::MatrixXd centred = points.rowwise() - centroid;
  const Eigen::Vector3d sigma = Eigen::JacobiSVD<Eigen::MatrixXd>(centred).singularValues();
  // Rounding of coordinates of this magnitude cannot produce a larger spread.
  const double rounding = 1e-12 * points.cwiseAbs().maxCoeff() * std::sqrt(double(points.rows()));
  if (sigma[0] <= rounding) {
    throw InvalidInput("register_similarity: the " + what +
                       " points all coincide; scale and rotation are undetermined");
  }
  if (sigma[1] <= collinear_tolerance * sigma[0]) {
    throw InvalidInput("register_similarity: the " + what +
                       " points are collinear; the rotation about their line is undetermined "
                       "(use at least 3 points not on one line)");
  }
}

}  // namespace

Eigen::Matrix4d Similarity::matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = scale * rotation;
  m.topRightCorner<3, 1>() = translation;
  return m;
}

Eigen::MatrixXd Similarity::apply(const Eigen::MatrixXd& points) const {
  if (points.cols() != 3) {
    std::ostringstream msg;
    msg << "Similarity::apply: points must be #P by 3, got " << points.rows() << " by "
        << points.cols();
    throw InvalidInput(msg.str());
  }
  return ((scale * points * rotation.transpose()).rowwise() + translation.transpose()).eval();
}

Similarity Similarity::inverse() const {
  Similarity inv;
  inv.scale = 1.0 / scale;
  inv.rotation = rotation.transpose();
  inv.translation = -inv.scale * (inv.rotation * translation);
  return inv;
}

Similarity from_matrix(const Eigen::Matrix4d& matrix) {
  if (!matrix.allFinite()) throw InvalidInput("from_matrix: the matrix holds NaN or Inf");
  if (matrix.bottomRows<1>() != Eigen::RowVector4d(0, 0, 0, 1)) {
    throw InvalidInput("from_matrix: the last row must be (0, 0, 0, 1) for an affine transform");
  }
  const Eigen::Matrix3d linear = matrix.topLeftCorner<3, 3>();
  const double det = linear.determinant();
  if (!(det > 0)) {
    throw InvalidInput(det < 0 ? "from_matrix: the matrix mirrors (negative determinant); "
                                 "a similarity has no reflection"
                               : "from_matrix: the matrix is singular; a similarity has scale > 0");
  }
  Similarity s;
  s.scale = std::cbrt(det);
  s.rotation = linear / s.scale;
  s.translation = matrix.topRightCorner<3, 1>();
  const double error = (s.rotation.transpose() * s.rotation - Eigen::Matrix3d::Identity()).norm();
  if (error > 1e-9) {
    std::ostringstream msg;
    msg << "from_matrix: the upper 3 by 3 block is not a uniformly scaled rotation (it shears "
           "or scales the axes differently; |R^T R - I| = "
        << error << ")";
    throw InvalidInput(msg.str());
  }
  return s;
}

RegisterResult register_similarity(const Eigen::MatrixXd& source, const Eigen::MatrixXd& target,
                                   const RegisterOptions& options) {
  check_points(source, "source");
  check_points(target, "target");
  if (source.rows() != target.rows()) {
    std::ostringstream msg;
    msg << "register_similarity: " << source.rows() << " source points but " << target.rows()
        << " target points; they must correspond one to one";
    throw InvalidInput(msg.str());
  }
  if (source.rows() < 3) {
    std::ostringstream msg;
    msg << "register_similarity: needs at least 3 point pairs, got " << source.rows();
    throw InvalidInput(msg.str());
  }
  check_spread(source, "source", options.collinear_tolerance);
  check_spread(target, "target", options.collinear_tolerance);

  // Eigen::umeyama takes points as columns and corrects the sign so that det(R) = +1.
  const Eigen::Matrix4d m =
      Eigen::umeyama(source.transpose(), target.transpose(), options.allow_scale);
  const Eigen::Matrix3d linear = m.topLeftCorner<3, 3>();
  const double scale = options.allow_scale ? std::cbrt(linear.determinant()) : 1.0;
  if (!std::isfinite(scale) || scale <= 0) {
    std::ostringstream msg;
    msg << "register_similarity: the estimated scale is " << scale
        << "; the target points do not correlate with the source points";
    throw InvalidInput(msg.str());
  }

  RegisterResult result;
  result.transform.scale = scale;
  result.transform.rotation = linear / scale;
  result.transform.translation = m.topRightCorner<3, 1>();
  result.residuals = (result.transform.apply(source) - target).rowwise().norm();
  result.rms_residual = std::sqrt(result.residuals.squaredNorm() / double(source.rows()));
  return result;
}

}  // namespace head_recon
