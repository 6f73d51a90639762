#pragma once
// Seam smoothing after the fine fit (thesis 3.8): the refined (fitted) part of the head
// keeps its shape; the un-refined rest follows the refined border's displacement by an RBF
// field (3.8.1), then a few rings of un-refined vertices around the border are relaxed by
// neighbour averaging (3.8.2).

#include <Eigen/Core>
#include <vector>

#include "head_recon/rbf.h"

namespace head_recon {

struct SeamSmoothingOptions {
  /// Rings of un-refined vertices around the border relaxed by neighbour averaging (>= 0).
  int rings = 2;
  /// Averaging passes per ring (>= 0); rings are relaxed in order, ring 1 first.
  int iterations = 1;
  /// Most border vertices used as RBF centres (>= 4). A longer border is subsampled evenly
  /// in space (farthest-point order from its first vertex) so the dense (#centres + 4)
  /// square system stays small: its solve costs O(#centres^3), its evaluation
  /// O(#un-refined * #centres).
  Eigen::Index max_centres = 2000;
  /// Kernel options of the RBF field.
  RbfOptions rbf;
  /// Empty (every un-refined vertex follows), or #V values 0/1: only the un-refined
  /// vertices marked 1 follow the field and are relaxed in rings; the others stay as in
  /// V_after and are not evaluated (the field's cost is O(#followers * #centres)).
  Eigen::VectorXi followers;
};

struct SeamSmoothingResult {
  /// #V by 3 smoothed positions.
  Eigen::MatrixXd V;
  /// Ids of the border vertices (refined, with an un-refined neighbour), ascending.
  Eigen::VectorXi border;
  /// #V: 0 on the border, r >= 1 on the r-th ring of un-refined vertices, -1 elsewhere.
  Eigen::VectorXi ring;
};

/// Smooths the seam between the refined and un-refined parts of a mesh after the fine fit.
/// F is #F by 3 or #F by 4 (-1 in the last column pads a triangle); adjacency follows the
/// face edges (a quad contributes its 4 sides, not its diagonals). V_before and V_after
/// are #V by 3, the vertices before and after the fine fit; refined (#V, 0 or 1) marks
/// the vertices the fine fit moved onto the scan.
///   1. An RbfDeformer is fitted from the border vertices' positions in V_before to their
///      displacements V_after - V_before; every un-refined vertex v moves to
///      V_after(v) + field(V_before(v)).
///   2. Ring 1 (the un-refined neighbours of the border), then ring 2 (the un-refined
///      neighbours of ring 1 not yet in a ring), and so on up to `rings`: each ring vertex
///      is set to the average of its neighbours, `iterations` times per ring (all vertices
///      of a ring from the same previous positions).
/// Refined vertices (and un-refined ones options.followers leaves out) are returned exactly
/// as in V_after; rings count through non-followers too. Coinciding border vertices are
/// used once. Throws InvalidInput for bad shapes, NaN/Inf, face indices out of range,
/// refined or followers values other than 0/1 (or followers of the wrong size), options
/// out of range, no refined vertex, no border
/// (every vertex refined, or no refined vertex next to an un-refined one), or a border the
/// RBF cannot use (fewer than 4 distinct vertices, or all in one plane); SolverError as
/// RbfDeformer::fit.
SeamSmoothingResult smooth_seam(const Eigen::MatrixXi& F, const Eigen::MatrixXd& V_before,
                                const Eigen::MatrixXd& V_after, const Eigen::VectorXi& refined,
                                const SeamSmoothingOptions& options = {});

}  // namespace head_recon
