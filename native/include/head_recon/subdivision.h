#pragma once
// Uniform subdivision of the generic head after the rough fit, carrying everything that
// makes the result riggable (UVs, vertex groups, landmark ids, region labels) to the new
// vertices. Loop subdivision is OpenMesh's; this stage adds the bookkeeping.

#include <Eigen/Core>

#include "head_recon/mesh.h"

namespace head_recon {

struct SubdivideOptions {
  /// Number of subdivision steps in [0, 5]; each multiplies the face count by 4.
  int levels = 1;
};

struct SubdivisionResult {
  /// The subdivided triangle mesh (#F' by 3). Vertices 0..#V-1 are the input's, in order,
  /// at their smoothed positions; UV/FUV are carried if the input had them, N is recomputed
  /// if the input had normals, C is interpolated like vertex_attributes.
  Mesh mesh;
  /// #V' by k: the input's rows for original vertices, the mean of the parent edge's two
  /// endpoints for each new vertex (applied per level). Empty if none were given.
  Eigen::MatrixXd vertex_attributes;
  /// #V': an original vertex keeps its label; a new vertex takes its parent edge's label if
  /// both endpoints agree, otherwise the smaller of the two. Empty if none were given.
  Eigen::VectorXi labels;
  /// #V' by 2 vertex indices of the previous level (the input when levels == 1): the parent
  /// edge's endpoints of a new vertex, (v, v) for an original vertex v. With levels == 0 it
  /// is (v, v) for every vertex.
  Eigen::MatrixXi parents;
};

/// Loop subdivision (OpenMesh::Subdivider::Uniform::LoopT) of a manifold triangle mesh,
/// `levels` times. Each level adds one vertex per edge and splits every triangle into four
/// (V' = V + E, F' = 4 F); boundary edges and vertices follow Loop's boundary rules.
/// Per-corner UVs are interpolated inside each parent face, so UV seams stay sharp: a new
/// corner takes the parent corner's UV or the mean of the two UVs of its parent edge in that
/// face (the UV of a new edge vertex is shared across the edge only where the two faces
/// share both UV indices).
///
/// vertex_attributes: #V by k (e.g. vertex-group weights) or empty. labels: #V or empty.
/// Throws InvalidInput if the mesh fails validate_mesh, has no faces, holds a quad (Loop
/// needs triangles), a face with a repeated vertex, a non-manifold edge or vertex, UV/FUV,
/// C, vertex_attributes or labels of the wrong shape (or non-finite values), or levels is
/// outside [0, 5] or would overflow the index range. Throws SolverError if the subdivided
/// connectivity does not have Loop's structure (a new vertex without a unique parent edge).
SubdivisionResult loop_subdivide(const Mesh& mesh, const SubdivideOptions& options = {},
                                 const Eigen::MatrixXd& vertex_attributes = {},
                                 const Eigen::VectorXi& labels = {});

}  // namespace head_recon
