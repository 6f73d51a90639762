#pragma once
// Similarity registration of corresponding point pairs (the scan's landmarks onto the
// generic head's, or back): scale, rotation and translation by Procrustes analysis.

#include <Eigen/Core>

namespace head_recon {

/// A similarity transform x -> scale * rotation * x + translation (no reflection).
struct Similarity {
  double scale = 1.0;                                      ///< > 0
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  ///< orthonormal, det +1
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  /// The 4 by 4 homogeneous matrix [scale * rotation, translation; 0 0 0 1].
  Eigen::Matrix4d matrix() const;

  /// Transforms #P by 3 points (one per row). Throws InvalidInput if points is not #P by 3.
  Eigen::MatrixXd apply(const Eigen::MatrixXd& points) const;

  /// The transform that undoes this one: inverse().apply(apply(p)) == p.
  Similarity inverse() const;
};

/// Decomposes a 4 by 4 homogeneous matrix into a Similarity. Throws InvalidInput if the
/// matrix holds NaN/Inf, its last row is not (0, 0, 0, 1), or its upper 3 by 3 block is
/// not a positive multiple of a rotation (shear, non-uniform scale, reflection).
Similarity from_matrix(const Eigen::Matrix4d& matrix);

struct RegisterOptions {
  /// Estimate a uniform scale; false gives a rigid transform (scale 1).
  bool allow_scale = true;
  /// Point sets whose second singular value (of the centred points) is below this fraction
  /// of the first are treated as collinear: the rotation about their line is undetermined.
  double collinear_tolerance = 1e-9;
};

struct RegisterResult {
  Similarity transform;       ///< maps source points onto target points
  double rms_residual = 0.0;  ///< sqrt(mean of residuals^2), in target units
  Eigen::VectorXd residuals;  ///< #P distances |transform(source_i) - target_i|
};

/// Least-squares similarity (Umeyama's method, never a reflection) mapping source points
/// onto target points; row i of source corresponds to row i of target, both #P by 3.
/// Throws InvalidInput if the counts differ, #P < 3, either holds NaN/Inf or is not
/// #P by 3, the source or target points all coincide, either set is collinear (see
/// RegisterOptions::collinear_tolerance), or the estimated scale is not finite and > 0.
RegisterResult register_similarity(const Eigen::MatrixXd& source, const Eigen::MatrixXd& target,
                                   const RegisterOptions& options = {});

}  // namespace head_recon
