#pragma once
// Radial basis function deformation (thesis 3.6.4): a displacement field interpolated from
// displacements known at a few centres, with the shifted-log kernel
// g(r) = sqrt(log(r^2 + k^2)) plus a linear polynomial, and the region-aware variant that
// keeps the upper and lower lip from pulling on each other (thesis 3.6.3-3.6.4), and the
// upper and lower eyelid alike.

#include <Eigen/Core>

namespace head_recon {

struct RbfOptions {
  /// Kernel shift k^2 of g(r) = sqrt(log(r^2 + k^2)) (thesis eq. 3.7); must be >= 1 so the
  /// logarithm is never negative. r is measured in normalised units (see RbfDeformer);
  /// a larger shift flattens the kernel over the centres and worsens the conditioning of
  /// the system (around 10 it typically fails with SolverError), so keep it near 1.
  double k2 = 1.0;
  /// Added to the diagonal of the kernel block of the system; 0 interpolates the
  /// displacements exactly at the centres, > 0 approximates them (smoother field).
  double regularization = 0.0;
};

/// A displacement field fitted once to displacements at #M centres and evaluated at any
/// number of points:
///   d(x) = sum_i a_i g(|x' - c_i'|) + c0 + c1 x'_x + c2 x'_y + c3 x'_z   (thesis eq. 3.6)
/// solved per coordinate from the (#M + 4) square system G of the thesis (one
/// factorisation for the three right-hand sides). Primes denote normalised coordinates:
/// x' = (x - centroid) / scale, where centroid is the centres' mean and scale their RMS
/// distance from it, so the kernel shape, and the field, are the same whether the data is
/// in metres or millimetres (the field scales with the displacements). The interpolation
/// is exact at the centres in either case (with regularization 0). For k^2 >= 1 the kernel
/// is conditionally negative definite, so G is non-singular for distinct centres that are
/// not coplanar.
class RbfDeformer {
 public:
  /// Fits the field. centres and displacements are #M by 3 (row i is the displacement of
  /// centre i). Throws InvalidInput if #M < 4, the shapes differ or are not #M by 3, either
  /// holds NaN/Inf, two centres coincide (closer than 1e-9 times the centres' bounding box
  /// diagonal), the centres are coplanar or collinear (the linear polynomial would be
  /// undetermined), or the options are out of range (k2 < 1, regularization < 0 or not
  /// finite). Throws SolverError if the system cannot be solved accurately. On a throw the
  /// deformer keeps its previous fit.
  void fit(const Eigen::MatrixXd& centres, const Eigen::MatrixXd& displacements,
           const RbfOptions& options = {});

  /// Displacements (#P by 3) of #P by 3 points. Runs in parallel. Throws InvalidInput if
  /// the deformer is not fitted, or points is not #P by 3 or holds NaN/Inf.
  Eigen::MatrixXd evaluate(const Eigen::MatrixXd& points) const;

  bool fitted() const { return kernel_weights_.rows() > 0; }

  /// #M by 3: kernel weights a_i per output coordinate.
  const Eigen::MatrixXd& kernel_weights() const { return kernel_weights_; }
  /// 4 by 3: (c0, c1, c2, c3) per output coordinate, acting on normalised coordinates.
  const Eigen::MatrixXd& polynomial_weights() const { return polynomial_weights_; }
  /// #M by 3: the centres as given to fit (original units).
  const Eigen::MatrixXd& centres() const { return centres_; }
  /// The normalisation x' = (x - centroid()) / scale().
  const Eigen::RowVector3d& centroid() const { return centroid_; }
  double scale() const { return scale_; }
  const RbfOptions& options() const { return options_; }

 private:
  Eigen::MatrixXd centres_;  // #M by 3, original units
  // 3 by #M: the normalised centres, one row per coordinate (x, y, z).
  Eigen::Matrix<double, 3, Eigen::Dynamic> normalised_centres_;
  Eigen::RowVector3d centroid_ = Eigen::RowVector3d::Zero();
  double scale_ = 1.0;
  RbfOptions options_;
  Eigen::MatrixXd kernel_weights_;      // #M by 3
  Eigen::MatrixXd polynomial_weights_;  // 4 by 3
};

/// Region labels of thesis 3.6.3, with the eyelids as two more regions like the lips.
enum RegionLabel : int {
  kLowerLip = 0,
  kUpperLip = 1,
  kElsewhere = 2,
  kLowerLid = 3,
  kUpperLid = 4
};

/// The region whose centres a region's vertices ignore: the other lip for a lip, the other
/// lid for a lid; -1 for kElsewhere (and for a label that is not a RegionLabel).
int opposite_region(int label);

/// Region-aware RBF deformation (thesis 3.6.4). vertices is #V by 3 with vertex_region
/// (#V) in {0 lower lip, 1 upper lip, 2 elsewhere, 3 lower lid, 4 upper lid}; centres and
/// displacements are #M by 3 with centre_region (#M) in the same labels. One field per
/// region that some vertex has:
///   - lower-lip vertices move by the field of every centre except the upper lip's,
///   - upper-lip vertices move by the field of every centre except the lower lip's,
///   - lower-lid vertices by every centre except the upper lid's, upper-lid vertices by
///     every centre except the lower lid's,
///   - all other vertices move by the field of all centres,
/// so neither lip is pulled by the other lip's centres, nor either lid by the other lid's
/// (a shut eye's upper lid does not drag the lower lid down). Fields with the same centres
/// are fitted once. Returns the deformed vertices (#V by 3). Throws InvalidInput for
/// mismatched sizes, labels outside {0, ..., 4}, or a field whose centres fail
/// RbfDeformer::fit's checks (the message names the field and the centres' indices in the
/// input); throws SolverError as RbfDeformer::fit does.
Eigen::MatrixXd deform_by_regions(const Eigen::MatrixXd& vertices,
                                  const Eigen::VectorXi& vertex_region,
                                  const Eigen::MatrixXd& centres,
                                  const Eigen::MatrixXd& displacements,
                                  const Eigen::VectorXi& centre_region,
                                  const RbfOptions& options = {});

/// Region labels (#P, values as in RegionLabel) of #P by 3 points by the point-in-polygon
/// crossing rule (Jordan curve theorem, a ray towards increasing u) in the cylindrical
/// coordinates of thesis eq. 3.4, u = atan2(x, z), v = y (the cylinder's axis is the y
/// axis through the origin, the face looks along +z). lower_polygon and upper_polygon are
/// #K by 3 points in 3D, ordered along the polygon (either winding), closed implicitly.
/// A polygon may straddle u = +-pi (behind the head) but must not wind around the axis.
/// A point inside both polygons is labelled lower lip. Throws InvalidInput if a polygon
/// has fewer than 3 points, any input is not #n by 3 or holds NaN/Inf, or a polygon winds
/// around the axis.
Eigen::VectorXi regions_from_polygons(const Eigen::MatrixXd& points,
                                      const Eigen::MatrixXd& lower_polygon,
                                      const Eigen::MatrixXd& upper_polygon);

}  // namespace head_recon
