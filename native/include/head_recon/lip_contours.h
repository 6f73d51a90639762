#pragma once
// Lip contour detection on a base mesh with a parted mouth (thesis 3.6.1): the vertices
// along the lower edge of the upper lip ("lower-opened") and along the upper edge of the
// lower lip ("upper-opened"), found from the mesh itself in cylindrical coordinates.

#include <Eigen/Core>

namespace head_recon {

struct LipContourOptions {
  /// Search window in cylindrical coordinates (u = atan2(x, z) in radians, v = y): only
  /// vertices with u in [u_min, u_max] and v in [v_min, v_max] are examined. The thesis
  /// bounds it with four feature points around the mouth (cheeks and jaw).
  double u_min = -0.5, u_max = 0.5;
  double v_min = -1e300, v_max = 1e300;
  /// Probe offset along v, as a fraction of the median edge length of the window's
  /// vertices. The probes X1 = (u, v - eps) and X2 = (u, v + eps) are tested against the
  /// triangles around each vertex.
  double probe_fraction = 0.05;
  /// Only vertices seen from outside count: a ray from the vertex outwards (away from the
  /// y axis) must leave the mesh without hitting it. This keeps the mouth bag out.
  bool require_visible = true;
};

struct LipContours {
  Eigen::VectorXi upper;  ///< vertex ids on the upper lip's lower edge, sorted by x
  Eigen::VectorXi lower;  ///< vertex ids on the lower lip's upper edge, sorted by x
};

/// Finds the lip contours of a mesh V (#V by 3, y up, face towards +z, the head's vertical
/// axis on the y axis) with faces F (#F by 3, or #F by 4 with -1 padding). A vertex is on
/// the upper lip's contour when only the probe above it (X2) falls inside one of its
/// triangles, and on the lower lip's when only the probe below it (X1) does.
/// Throws InvalidInput for an invalid mesh or an empty window, and when either contour
/// has fewer than 2 vertices (the mouth is closed or the window misses it).
LipContours find_lip_contours(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                              const LipContourOptions& options = {});

}  // namespace head_recon
