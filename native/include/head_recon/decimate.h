#pragma once
// Decimation of a dense scan by vertex clustering with quadric-placed representatives
// (Lindstrom, "Out-of-core simplification of large polygonal models", SIGGRAPH 2000): the
// vertices in each cell of a uniform grid become one vertex, placed where the sum of the
// squared distances to the planes of the cell's triangles (weighted by area) is smallest,
// one vertex per piece of surface inside the cell, and a triangle is kept when its corners fall into three different cells. One pass over
// the triangles, memory linear in the cells: what lets a scan far denser than the fitted
// head (millions of triangles against its tens of thousands of vertices) be fitted on a
// copy a few times smaller, with the surface kept to a small fraction of a cell.

#include <Eigen/Core>

#include "head_recon/mesh.h"

namespace head_recon {

struct DecimateResult {
  Mesh mesh;  ///< V and F (#F by 3) only: normals, colours and UVs are not carried
  Eigen::Index triangles_before = 0;  ///< the input's triangles (a quad counts two)
  double cell = 0;                    ///< the grid's cell edge, in the mesh's units
};

/// Decimates `mesh` to about `target_triangles` triangles (within some 15 %: the cell is
/// chosen from the surface area, then resized up to three times). The vertices of one cell
/// that edges inside it do not join stay apart (two sheets through one cell are not
/// merged); a triangle the clustering turns over is dropped. Exact
/// and reversed duplicates of a triangle are kept once; vertices no triangle uses are
/// dropped; the result is deterministic. Throws InvalidInput for a mesh validate_mesh
/// rejects, a point cloud, a surface with no area, or target_triangles below 100.
DecimateResult decimate(const Mesh& mesh, Eigen::Index target_triangles);

/// The triangles of F once its faces are split into fans (a quad counts two).
Eigen::Index triangle_count(const Eigen::MatrixXi& F);

}  // namespace head_recon
