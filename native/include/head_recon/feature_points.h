#pragma once
// Feature points of the scan (thesis 3.5): the non-key points follow the user's key points
// by the two-point map of eq. 3.2 in the front and side views, are back-projected onto the
// scan along the view direction, and 10 virtual back-of-head points complete the set.

#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

#include "head_recon/head_template.h"
#include "head_recon/landmarks.h"
#include "head_recon/scan_surface.h"

namespace head_recon {

/// The 4-parameter map of thesis eq. 3.2, x' = a x + b y + c, y' = -b x + a y + f (a
/// rotation, uniform scale and translation of the plane), that takes p1 to q1 and p2 to q2.
/// Returns (a, b, c, f). Throws InvalidInput if p1 == p2 or any input is not finite.
Eigen::Vector4d two_point_affine(const Eigen::Vector2d& p1, const Eigen::Vector2d& p2,
                                 const Eigen::Vector2d& q1, const Eigen::Vector2d& q2);

/// Applies the map (a, b, c, f) of two_point_affine to p.
Eigen::Vector2d apply_two_point_affine(const Eigen::Vector4d& map, const Eigen::Vector2d& p);

/// All feature points (#points by 3, row i for t.points[i]) from the key points, which are
/// in generic space (after registration). Key points are returned as given. A non-key
/// point's template position is mapped in the front view (x, y) by the eq. 3.2 map taking
/// its front drivers' template (x, y) to their given (x, y), and in the side view (z, y)
/// by the map taking its side drivers' template (z, y) to their given (z, y). The result
/// takes x from the front view, z from the side view and y as the mean of the two views'
/// y. Throws InvalidInput naming the missing key points, for a landmark name the template
/// does not know, or for drivers that coincide in a view (in the template or as given).
Eigen::MatrixXd derive_feature_points(const HeadTemplate& t, const Landmarks& key_points);

struct BackprojectOptions {
  /// Direction the view looks in; the front view looks towards -z (the face looks to +z).
  Eigen::Vector3d view_direction = Eigen::Vector3d(0, 0, -1);
  /// A hit farther than this from the point (along the view line) counts as a miss.
  double max_distance = std::numeric_limits<double>::infinity();
};

struct Backprojection {
  Eigen::MatrixXd points;                     ///< #P by 3: the hits, or the input point on a miss
  Eigen::Array<bool, Eigen::Dynamic, 1> hit;  ///< #P
};

/// Moves each point (#P by 3) onto the scan along the view direction: a ray from in front
/// of the scan's bounds through the point, whose first hit is the surface point seen at
/// the point's place in the view. Points whose line misses the scan (or hits it farther
/// than max_distance from the point) keep their position and have hit false.
/// Throws InvalidInput if points is not #P by 3 or holds NaN/Inf, the view direction is
/// zero or not finite, or max_distance is negative or NaN.
Backprojection backproject(const Eigen::MatrixXd& points, const ScanSurface& scan,
                           const BackprojectOptions& options = {});

/// The virtual back-of-head points (#back points by 3, row i for t.back_points[i]), thesis
/// 3.5. The thesis scales the generic's back points by the side-view distance ratios
/// between input and generic, relative to the forehead reference point. Reading used here:
/// s = (sum over the key points k other than the reference of |side(k) - side(ref)| in the
/// given points) / (the same sum on the template), side(p) = (z, y) the side view; the
/// scale applied is 1 + proportion (s - 1), so proportion 1 (default) is the thesis's
/// rule and 0 keeps the generic's back shape and only moves it with the reference. Each
/// back point b with template position B and reference R (template) / R' (given) is placed
/// at x = R'.x (same x as the reference, as in the thesis) and (z, y) = side(R') +
/// scale (side(B) - side(R)).
/// generic_side_view_points is #points by 3 (row i for t.points[i]), in generic space, e.g.
/// derive_feature_points' result. Throws InvalidInput for a wrong shape, NaN/Inf, a
/// negative or non-finite proportion, a template without back points, or key points that
/// all coincide with the reference in the side view.
Eigen::MatrixXd back_of_head_points(const HeadTemplate& t,
                                    const Eigen::MatrixXd& generic_side_view_points,
                                    double proportion = 1.0);

/// Symmetric editing (thesis 3.5): returns points (#points by 3, row i for t.points[i])
/// with the mirror partner of every edited point set to the edited point's reflection
/// across the plane x = mirror_x. Midline points (their own mirror) are left as they are.
/// Throws InvalidInput for a wrong shape, NaN/Inf, an unknown name, or a point edited
/// together with its partner (which of the two wins would be ambiguous).
Eigen::MatrixXd mirror_edit(const HeadTemplate& t, const Eigen::MatrixXd& points,
                            const std::vector<std::string>& edited, double mirror_x = 0.0);

}  // namespace head_recon
