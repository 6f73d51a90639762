#pragma once
// Mesh defect repair after the fine fit (thesis 3.9 as amended by the design brief): find
// self-intersecting face pairs (self_intersections.h), faces flipped relative to a reference
// shape and degenerate faces, and untangle them by moving vertices only. Vertex count,
// vertex order and faces never change, so every repaired head keeps the generic's topology
// (and its shape keys); locked vertices (the mouth-slit contour) never move, so the mouth
// stays open.

#include <Eigen/Core>
#include <optional>
#include <utility>
#include <vector>

namespace head_recon {

/// Faces whose normal turned by more than acos(min_cos) between V_reference and V: the unit
/// normals (sum of the face's triangle normals) have dot < min_cos. min_cos = 0 finds faces
/// turned by more than 90 degrees. Faces of zero area in either shape are not reported here
/// (degenerate_faces finds them). V and V_reference are #V by 3, F as in self_intersections.
/// Returns the face ids, ascending. Throws InvalidInput for invalid meshes, mismatched
/// vertex counts, or min_cos outside [-1, 1].
Eigen::VectorXi flipped_faces(const Eigen::MatrixXd& V, const Eigen::MatrixXd& V_reference,
                              const Eigen::MatrixXi& F, double min_cos = 0.0);

/// Degenerate faces: zero area, area below min_area_ratio times the mean face area, or a
/// corner angle below min_angle radians (a zero-length edge gives a zero angle). Areas are
/// those of the face polygon (half the norm of the sum of its triangles' cross products).
/// V, F as in self_intersections. Returns the face ids, ascending. Throws InvalidInput for
/// invalid meshes, or a negative or non-finite min_area_ratio or min_angle.
Eigen::VectorXi degenerate_faces(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                 double min_area_ratio = 1e-6, double min_angle = 1e-4);

struct RepairOptions {
  /// Most smoothing-and-re-detection rounds (>= 0).
  int max_iterations = 50;
  /// Rings of neighbours around the offending faces' vertices that move with them (>= 0).
  int rings = 2;
  /// Rings the whole region may grow by, one a round that did not lessen the faults (>= 0).
  /// Every ring smooths more of the fitted surface towards V_reference.
  int max_extra_rings = 50;
  /// Fraction (in (0, 1]) of the way each round moves the region's displacement towards
  /// its smooth (least bi-Laplacian) field.
  double step = 0.5;
  /// A face counts as flipped when the cosine between its normal and V_reference's is
  /// below this (in [-1, 1); 0: turned by more than 90 degrees). A small positive margin
  /// leaves no face within rounding of edge-on to its reference.
  double min_cos = 0.0;
  /// Empty, or #V of 0/1: 1 = never move (e.g. the mouth-slit contour vertices, so the
  /// mouth stays open).
  Eigen::VectorXi locked;
  /// The self-intersecting pairs of V when the caller knows them already (a previous
  /// repair's intersecting_pairs, for the V it returned), so the whole mesh is not searched
  /// again; they must be what self_intersections(V, F) returns.
  std::optional<std::vector<std::pair<int, int>>> intersections;
};

struct RepairResult {
  Eigen::MatrixXd V;  ///< #V by 3 repaired positions; F and the vertex order are unchanged
  Eigen::Index intersections_before = 0;  ///< self-intersecting face pairs of the input
  Eigen::Index intersections_after = 0;   ///< ... of the result
  /// The result's self-intersecting pairs, as self_intersections(V, F) of the result returns.
  std::vector<std::pair<int, int>> intersecting_pairs;
  Eigen::Index flipped_before = 0;        ///< faces flipped relative to V_reference
  Eigen::Index flipped_after = 0;
  Eigen::Index degenerate_before = 0;  ///< degenerate faces (default thresholds)
  Eigen::Index degenerate_after = 0;
  int iterations = 0;               ///< smoothing rounds run (0 for a clean input)
  Eigen::Index moved_vertices = 0;  ///< vertices whose position changed
};

/// Untangles self-intersections, flipped faces (relative to V_reference, e.g. the rough fit
/// or the generic) and degenerate faces by moving vertices only.
/// Method: the displacement D = V - V_reference is smoothed on a region of free vertices,
/// pulling a fold back towards the reference's (assumed clean) layout while the rest of
/// the fitted detail stays exactly as it was. The region starts as the corners of the
/// offending faces plus `rings` rings of neighbours (edges of the faces; a quad gives its
/// four sides), minus locked vertices. Each round solves for the region's smooth
/// displacement H (least squares of the uniform Laplacian of D at every vertex it involves,
/// the fixed vertices around the region giving boundary values and slopes, so a
/// displacement that locked or fitted vertices carry continues into the region instead of
/// ending in a fold at them), moves D towards it by `step` (D += step (H - D); a vertex
/// within 1e-6 of V's bounding-box diagonal of H takes H and stops moving), sets
/// V = V_reference + D on the region, and re-examines the faces that moved (the first
/// detection covers the whole mesh, later ones only faces with a moved corner against the
/// triangles near them). New offenders join the region with their rings; when a round
/// does not lower the number of offending faces the whole region grows by one ring, at most
/// max_extra_rings times. H is solved again only when the region changes. It stops when no offender is left or after
/// max_iterations rounds.
/// Defects V_reference has as well (a face pair intersecting, a face degenerate in both)
/// are counted in the result but not targeted: pulling towards the reference cannot
/// remove them. Nor are defects no free vertex can reach: a flipped or degenerate face
/// whose corners are all locked, a pair of such faces. A clean input is returned bit-exact with 0 iterations. Vertices outside
/// the region, and locked vertices, are returned bit-exact.
/// Throws InvalidInput for invalid meshes, mismatched vertex counts, options out of range
/// or a locked mask of the wrong size or with values other than 0/1; SolverError if Embree
/// or the sparse solve fails.
RepairResult repair(const Eigen::MatrixXd& V, const Eigen::MatrixXd& V_reference,
                    const Eigen::MatrixXi& F, const RepairOptions& options = {});

struct ReleaseOptions {
  /// Rounds of releasing locks (>= 0; 0 leaves every lock in place).
  int rounds = 4;
  /// Round k (from 0) releases the locked vertices within rings * (k + 1) rings of the
  /// faulty faces' corners (>= 1).
  int rings = 2;
  /// Bisection steps of the blend back towards the held positions (>= 0; 0 keeps the
  /// released repair as it is).
  int blend_steps = 6;
  /// Empty, or #V of 0/1: 1 = a lock released only in the second half of the rounds
  /// (round k with 2 k >= rounds), so that the locks around a fault without it give way
  /// first (the fit puts its pinned landmarks here, the lip contours and lid margins go
  /// first).
  Eigen::VectorXi last;
  /// After the blend back, each `last` vertex still away from its locked position is
  /// pulled towards it with the vertices within this many rings (>= 0; 0: not at all),
  /// as far as bisection finds their faces no more faulty: the pin by the whole
  /// correction, ring r by (1 - r / (pin_rings + 1)) of it.
  int pin_rings = 3;
};

/// The repair of faults that locked vertices hold in place: where V (a shape the locked
/// repair left with self-intersections or flipped faces) still has such faults, the locked
/// vertices near them are released and repair(V, V_reference, F) run again, a wider
/// neighbourhood each round (ReleaseOptions::rings); a round is kept only when it leaves
/// fewer faults (pairs plus flipped faces), and the rounds stop when none is left; the
/// locks ReleaseOptions::last marks are released only in the later rounds. Then
/// every patch of vertices the released repair moved (connected along face sides) is
/// blended back, V_repaired + a (V - V_repaired), with the largest a in [0, 1] that
/// bisection finds where the patch's faces have no more faults than with a = 0, so a
/// released landmark or contour ends as near to its locked position as a clean surface
/// allows. options.locked gives the locks (empty: there is nothing to release and this is
/// repair); options.intersections may hold V's pairs. The result's _before counts are V's.
/// Throws InvalidInput as repair does, and for release options out of range or a `last`
/// mask of the wrong size.
RepairResult repair_releasing_locks(const Eigen::MatrixXd& V, const Eigen::MatrixXd& V_reference,
                                    const Eigen::MatrixXi& F, const RepairOptions& options,
                                    const ReleaseOptions& release = {});

}  // namespace head_recon
