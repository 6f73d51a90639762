#pragma once
// The fine fit (thesis 3.7.2): after the rough fit and subdivision, every facial vertex of
// the generic moves onto the scan surface along a projection line, unless the scan has no
// surface close enough behind it (missing ears, back of the head, holes).

#include <Eigen/Core>

#include "head_recon/mesh.h"
#include "head_recon/scan_surface.h"

namespace head_recon {

/// The line along which a vertex is projected onto the scan.
enum class ProjectionMode {
  /// Thesis 3.7.2: the ray from the cylinder centre line (the line through
  /// FineFitOptions::axis_origin along +y) outward through the vertex, perpendicular to
  /// the centre line. The thesis maps vertex and scan to cylindrical coordinates (u, v),
  /// finds the scan triangle that contains the vertex's (u, v) by barycentric tests and
  /// interpolates that triangle's corners with the same barycentric coordinates. The
  /// (u, v) of a vertex is exactly the set of points on this ray, so that triangle is the
  /// one the ray crosses and the interpolated point is the ray's intersection with it:
  /// casting the ray in the Embree BVH gives the same point (and its barycentric
  /// coordinates on the hit triangle) without testing every scan triangle. Where several
  /// scan triangles share the vertex's (u, v) (folds such as the nose wings), the one
  /// nearest the vertex along the ray is taken.
  cylindrical,
  /// The line through the vertex along its area-weighted vertex normal. Follows the
  /// surface where it turns away from the cylinder axis: under the nose and the chin,
  /// around the ears.
  normal,
};

struct FineFitOptions {
  ProjectionMode mode = ProjectionMode::normal;
  /// A vertex moves only if its target is closer than this (generic-space units, metres
  /// for the template). > 0; +inf moves every vertex that has a hit.
  double max_distance = 0.01;
  /// A point on the cylinder centre line, which runs along +y (cylindrical mode only).
  Eigen::Vector3d axis_origin = Eigen::Vector3d::Zero();
  /// A hit is rejected if the scan triangle's normal makes a larger angle than this with
  /// the vertex normal, ignoring the sign of either: scans (reconstructed, or imported with
  /// flipped winding) do not orient their triangles consistently, so only the line of the
  /// normal is compared. In [0, 180]; 90 or more accepts every hit.
  double max_normal_angle_deg = 60.0;
  /// The scan's triangles face outward, as the mesh's do: normals are compared with their
  /// signs, so a vertex is never put on the other side of a thin part (an ear's front for
  /// its back).
  bool signed_normals = false;
  /// Passes of neighbour averaging of the displacement field over the moved vertices
  /// after the projection (>= 0): each moved vertex's displacement becomes the average of
  /// its own and its moved neighbours' (face sides, Jacobi order). Damps scan noise; the
  /// moved vertices then lie near, not exactly on, the scan. Unmoved vertices stay put.
  int smoothing_iterations = 0;
  /// Empty, or one 0/1 entry per scan triangle (ScanSurface::triangles()): a hit on a
  /// triangle marked 1 is rejected (e.g. ScanBoundary::triangles, the triangles at the
  /// scan's holes and crop border, where a line grazing the border would pull the vertex
  /// onto the edge of the hole).
  Eigen::VectorXi rejected_triangles;
};

struct FineFitResult {
  Eigen::MatrixXd V;         ///< #V by 3 fitted positions
  Eigen::VectorXi moved;     ///< #V: 1 if the vertex moved onto the scan, else 0
  Eigen::VectorXd distance;  ///< #V: how far each vertex moved (0 if it did not)
  Eigen::Index n_moved = 0;  ///< region vertices moved
  /// Region vertices whose line meets no scan triangle in either direction (or that have
  /// no line: on the centre line in cylindrical mode, no normal in normal mode).
  Eigen::Index n_no_hit = 0;
  /// Region vertices whose line meets the scan only at max_distance or farther.
  Eigen::Index n_too_far = 0;
  /// Region vertices whose every hit within max_distance failed the normal-angle test.
  Eigen::Index n_rejected_normal = 0;
  /// Region vertices whose every hit within max_distance that passed the normal-angle
  /// test is on a rejected triangle.
  Eigen::Index n_rejected_triangle = 0;
};

/// Moves the region's vertices of `mesh` (the subdivided, rough-fitted generic; V #V by 3,
/// F #F by 3 or #F by 4 quad-dominant) onto the scan surface. region is #V with 1 for a
/// vertex that may move (the template's facial vertex group) and 0 for one that may not.
///
/// For each region vertex the scan is ray-cast from the vertex in both directions along
/// its projection line (see ProjectionMode; in cylindrical mode outward without limit and
/// inward up to the centre line, in normal mode both ways without limit). The first hit
/// in each direction is a candidate if it is closer than max_distance and its triangle
/// passes the normal-angle test and is not on a rejected triangle; the vertex moves to the
/// nearer candidate (the outward / along-normal one on a tie) and otherwise stays where it
/// is, counted in exactly one of n_no_hit, n_too_far, n_rejected_normal or
/// n_rejected_triangle. Vertices outside the region never move.
/// Vertex normals come from the mesh's faces (mesh.N is not used); a vertex without a
/// normal (no face area around it) has no line in normal mode and skips the angle test in
/// cylindrical mode. Rays are cast in parallel batches.
///
/// Throws InvalidInput for a mesh validate_mesh rejects or one without faces, a region of
/// the wrong size or with values other than 0/1, max_distance <= 0 or NaN, a non-finite
/// axis_origin, max_normal_angle_deg outside [0, 180], smoothing_iterations < 0 or
/// rejected_triangles neither empty nor one 0/1 per scan triangle;
/// SolverError if Embree fails.
FineFitResult fine_fit(const Mesh& mesh, const Eigen::VectorXi& region, const ScanSurface& scan,
                       const FineFitOptions& options = {});

}  // namespace head_recon
