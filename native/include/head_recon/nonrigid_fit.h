#pragma once
// Non-rigid iterative closest-point fitting (after Amberg, Romdhani and Vetter 2007, with
// per-vertex displacements instead of per-vertex affine maps): the rough-fitted generic is
// pulled onto the scan by alternating closest-point matching and a sparse least-squares
// solve regularised by a stiffness term, whose weight decreases over the iterations. Pairs
// whose closest point lies on the scan's boundary (holes, the crop border), whose normals
// disagree or that are too far apart are rejected, so vertices over holes and beyond the
// scan follow their neighbours smoothly instead of being dragged to the border.

#include <Eigen/Core>
#include <limits>
#include <vector>

#include "head_recon/mesh.h"
#include "head_recon/scan_surface.h"

namespace head_recon {

/// The open boundary of a scan surface.
struct ScanBoundary {
  Eigen::VectorXi vertices;   ///< #V of the surface: 1 for a vertex on a boundary edge
  Eigen::VectorXi triangles;  ///< #T of the surface: 1 for a triangle with a boundary vertex
  Eigen::Index edges = 0;     ///< boundary edges (edges of exactly one triangle)
};

/// Boundary of the surface's triangles (ScanSurface::triangles(), so a quad's diagonal is
/// an interior edge): the edges of edge_topology with one face side (a triangle repeating a
/// corner adds no edge from that vertex to itself). Never throws for a valid ScanSurface.
ScanBoundary find_scan_boundary(const ScanSurface& scan);

/// True if the surface point of triangle t with barycentric (u, v) (as in RayHit) lies on
/// the boundary: every corner of t that carries a weight above 1e-6 is a boundary vertex
/// (a boundary vertex itself, or a point on an edge between two boundary vertices).
bool on_scan_boundary(const ScanSurface& scan, const ScanBoundary& boundary, int triangle,
                      const Eigen::Vector2d& barycentric);

struct NonrigidFitOptions {
  /// Stiffness weights, one per outer step, applied in order (decreasing). Each is the
  /// weight of the edge term relative to a data pair's weight of 1; > 0.
  std::vector<double> stiffness = {200.0, 80.0, 30.0, 12.0, 5.0, 2.0};
  /// Matching-and-solve rounds per stiffness step (>= 1).
  int iterations_per_step = 2;
  /// Pairs farther apart than this are rejected; the threshold shrinks geometrically from
  /// max_distance_start (first step) to max_distance_end (last step). Generic units
  /// (metres); 0 < end <= start.
  double max_distance_start = 0.012;
  double max_distance_end = 0.0045;
  /// A pair is rejected if the scan triangle's normal and the vertex normal make a larger
  /// angle than this, ignoring the sign of either (scans do not orient their triangles
  /// consistently). In [0, 180]; 90 or more accepts every pair.
  double max_normal_angle_deg = 60.0;
  /// The scan's triangles face outward, as the mesh's do, so the normals are compared with
  /// their signs: the back of an ear, the inside of a lip, is not matched to the scan's
  /// front of it.
  bool signed_normals = false;
  /// Weight of each constraint (a vertex held at a target position, e.g. a feature point)
  /// relative to a data pair (>= 0).
  double constraint_weight = 5.0;
  /// At most this times the step's stiffness (>= 0; +inf: constraint_weight throughout):
  /// a point held far harder than the membrane around it is pulled out alone, into a
  /// spike or through its neighbours.
  double constraint_stiffness_ratio = std::numeric_limits<double>::infinity();
  /// Weight pulling every vertex outside the region towards its starting position (>= 0).
  /// Small: far from the face the displacement fades out instead of shifting the whole
  /// head; near the face the stiffness term dominates, so there is no seam.
  double anchor_weight = 0.01;
  /// Weight of the pairs in the other direction, scan -> mesh: each sampled scan vertex
  /// pulls its closest point on the current mesh (a point inside one of its triangles,
  /// through the triangle's corners), so thin and concave parts the mesh's vertices miss
  /// (lips, nose wings, ears, the corners of an open mouth) are matched too. The total
  /// weight of these pairs is reverse_weight times that of as many mesh -> scan pairs as
  /// the region has vertices, whatever the scan's density. >= 0; 0 (the default) turns
  /// them off. At 1 in the fit's first non-rigid stage they lower truth -> result on the
  /// ICT validation heads by about a tenth and leave more cases with self-intersections
  /// or flips after the repair (docs/design.md).
  double reverse_weight = 0.0;
  /// Scan vertices sampled for the reverse pairs, at most (every k-th vertex). >= 1.
  Eigen::Index reverse_samples = 20000;
  /// From this outer step on (0-based), the stiffness term keeps the edges of the positions
  /// at the start of the step instead of the rest shape's, so each later step penalises
  /// only its own change: differences the stiff first steps leave are closed by the softer
  /// later ones however far they add up. -1 (the default) never re-bases.
  int rebase_from_step = -1;
};

struct NonrigidFitResult {
  Eigen::MatrixXd V;        ///< #V by 3 fitted positions
  /// #V: 1 for a region vertex whose pair was accepted in the last round, else 0.
  Eigen::VectorXi matched;
  Eigen::Index n_matched = 0;            ///< in the last round
  Eigen::Index n_rejected_boundary = 0;  ///< closest point on the scan boundary (last round)
  Eigen::Index n_rejected_normal = 0;    ///< normals disagree (last round)
  Eigen::Index n_rejected_far = 0;       ///< beyond the threshold (last round)
  Eigen::Index n_reverse_matched = 0;    ///< scan -> mesh pairs accepted (last round)
  int rounds = 0;                        ///< matching-and-solve rounds run
};

/// Targets of constraints of which `chain` (rows of `given`, in order) slide along the
/// polyline through their given targets: each chain member's target becomes the point of
/// the polyline nearest to its vertex's position in V (`vertices` are the constraints'
/// vertex ids), between the midpoints of its segments to its chain neighbours; the other
/// rows stay as given. A chain of fewer than 2 leaves every row as given.
Eigen::MatrixXd sliding_targets(const Eigen::MatrixXd& V, const Eigen::VectorXi& vertices,
                                const Eigen::MatrixXd& given, const std::vector<int>& chain);

/// Fits the mesh (V #V by 3, F #F by 3 or #F by 4 quad-dominant, connected through its
/// face sides) to the scan. region (#V, 0/1) marks the vertices that are matched to their
/// closest scan points; every vertex moves, the others by the stiffness term alone.
/// constraint_vertices (#K vertex ids) are held towards constraint_targets (#K by 3) with
/// constraint_weight (use none by passing empty matrices). `sliding` lists constraints (rows
/// of constraint_targets) that form a chain, in order, such as the face outline: a 2D
/// contour point marks where the outline is, not which point of it, so each of them is held
/// to the nearest point of the polyline through the chain's targets, between the midpoints
/// of its two segments, instead of to its own target. Each round minimises
///   sum over accepted pairs |x_i - c_i|^2
///   + w_r * sum over accepted scan samples |sum_k b_k x_k - s|^2
///   + stiffness * sum over edges (i, j) |(x_i - x_j) - (x0_i - x0_j)|^2
///   + constraint_weight * sum over constraints |x_k - t_k|^2
///   + anchor_weight * sum over vertices outside the region |x_i - x0_i|^2
/// where x0 is `rest` when given (#V by 3; the input mesh's positions when empty; the fit
/// starts from the input either way, and rebase_from_step replaces it), c_i the closest scan point of the current x_i and b_k the
/// barycentric weights of scan sample s's closest point on the current mesh (w_r from
/// reverse_weight; a reverse pair is rejected like a forward one, and when its triangle has
/// a corner outside the region), for each
/// coordinate by one sparse Cholesky factorisation (Eigen's SimplicialLDLT).
/// Throws InvalidInput for a mesh validate_mesh rejects or without faces, a region of the
/// wrong size or with values other than 0/1, a rest not #V by 3 or with NaN/Inf,
/// constraint ids out of range or a targets
/// matrix of the wrong shape or with NaN/Inf, a sliding entry out of range or repeated, or
/// options out of range; SolverError if a
/// factorisation fails.
NonrigidFitResult nonrigid_fit(const Mesh& mesh, const Eigen::VectorXi& region,
                               const ScanSurface& scan, const ScanBoundary& boundary,
                               const Eigen::VectorXi& constraint_vertices,
                               const Eigen::MatrixXd& constraint_targets,
                               const NonrigidFitOptions& options = {},
                               const std::vector<int>& sliding = {},
                               const Eigen::MatrixXd& rest = Eigen::MatrixXd());

}  // namespace head_recon
