#pragma once
// Hole filling (thesis 3.3): the small holes of a scanned mesh (eyes, nostrils, under the
// chin, scanner drop-outs) are closed by patches that continue the surface. The open border
// of a front-only scan is not a hole and stays open.

#include <Eigen/Core>
#include <vector>

#include "head_recon/mesh.h"

namespace head_recon {

struct FillHolesOptions {
  /// Boundary loops with more edges than this are left open (the scan's outer border).
  /// In [3, 1000]: the triangulation costs time cubic and memory quadratic in the edges.
  Eigen::Index max_hole_edges = 200;
  /// Leave the longest boundary loop open whatever its size: the outer border of a
  /// front-only scan. Set false for a closed scan with holes.
  bool keep_longest_loop_open = true;
  /// Move the new vertices so the patch continues the surrounding surface smoothly
  /// (bi-Laplacian fairing with the hole's border and the ring around it fixed).
  bool fair = true;
  /// 0: only the triangulation of the border (no new vertices); k >= 1: new vertices until
  /// the patch's edges are about 1/k of the surrounding edge length.
  int refine = 1;
};

struct FilledHole {
  Eigen::Index boundary_edges = 0;  ///< edges of the loop that was closed
  Eigen::Index added_vertices = 0;
  Eigen::Index added_triangles = 0;
  double area = 0.0;  ///< area of the patch, in the scan's units squared
};

struct FillHolesResult {
  /// The input with patches added: original vertices and faces unchanged and in order, new
  /// vertices appended to V (and to N, C when present), new triangles appended to F
  /// (padded with -1 when F has 4 columns) and, when the input has UVs, to UV and FUV.
  Mesh mesh;
  std::vector<FilledHole> filled;    ///< one entry per closed hole
  Eigen::Index loops_left_open = 0;  ///< the outer border, loops too long, non-manifold loops
};

/// Closes the small holes of a triangle or quad-dominant mesh. Each boundary loop of at most
/// max_hole_edges edges (except the longest one when keep_longest_loop_open) is triangulated
/// by a minimum-weight triangulation (largest dihedral angle first, then area), refined to
/// the surrounding edge length and faired. Loops through a vertex on more than one loop
/// (non-manifold boundary) are left open. Throws InvalidInput if the mesh fails
/// validate_mesh, has no faces, or options are out of range; SolverError if a fairing solve
/// fails.
FillHolesResult fill_holes(const Mesh& mesh, const FillHolesOptions& options = {});

/// Boundary loops of a triangle or quad-dominant mesh: each a list of vertex indices in the
/// order of its faces' edges. Loops through a non-manifold boundary vertex are included as
/// traced. Throws InvalidInput as fill_holes does.
std::vector<std::vector<int>> boundary_loops(const Mesh& mesh);

}  // namespace head_recon
