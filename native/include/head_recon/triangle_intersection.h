#pragma once
// Intersection tests of closed triangles and segments in 3D (touching counts), the
// primitive under the self-intersection search (self_intersections.h).

#include <Eigen/Core>

namespace head_recon {

/// True if the closed triangles (a0, a1, a2) and (b0, b1, b2) share at least one point
/// (touching counts). Orientation signs decide which side of each other's plane the corners
/// lie on, the two triangles' chords on the common line are compared for overlap (Moller's
/// interval test), and coplanar triangles are tested edge against edge and corner in
/// triangle in their plane. Degenerate triangles (collinear corners) are treated as
/// coplanar with anything through their line. Computed in double; never throws.
bool triangles_intersect(const Eigen::Vector3d& a0, const Eigen::Vector3d& a1,
                         const Eigen::Vector3d& a2, const Eigen::Vector3d& b0,
                         const Eigen::Vector3d& b1, const Eigen::Vector3d& b2);

/// True if the closed segment (p, q) and the closed triangle (a0, a1, a2) share at least
/// one point. A degenerate triangle (collinear corners) is its longest side. Computed in
/// double; never throws.
bool segment_intersects_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& q,
                                 const Eigen::Vector3d& a0, const Eigen::Vector3d& a1,
                                 const Eigen::Vector3d& a2);

}  // namespace head_recon
