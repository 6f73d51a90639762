#pragma once
// Intersection tests of closed triangles and segments in 3D (touching counts), decided
// exactly: the primitive under the self-intersection search (self_intersections.h).

#include <Eigen/Core>

namespace head_recon {

/// True if the closed triangles (a0, a1, a2) and (b0, b1, b2) share at least one point
/// (touching counts). Decided exactly for the corners as given, with CGAL's filtered exact
/// predicates (a double-precision sign where its error bound allows, exact arithmetic
/// where not): a contact at a single point counts, and triangles one ulp apart do not,
/// where rounded orientations can say either. A degenerate triangle (collinear corners) is
/// its point set: the segment between its outer corners, or one point. Throws InvalidInput
/// if a coordinate is NaN or Inf.
bool triangles_intersect(const Eigen::Vector3d& a0, const Eigen::Vector3d& a1,
                         const Eigen::Vector3d& a2, const Eigen::Vector3d& b0,
                         const Eigen::Vector3d& b1, const Eigen::Vector3d& b2);

/// True if the closed segment (p, q) and the closed triangle (a0, a1, a2) share at least
/// one point, decided exactly as triangles_intersect. p == q is a point; a degenerate
/// triangle is its point set. Throws InvalidInput if a coordinate is NaN or Inf.
bool segment_intersects_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& q,
                                 const Eigen::Vector3d& a0, const Eigen::Vector3d& a1,
                                 const Eigen::Vector3d& a2);

}  // namespace head_recon
