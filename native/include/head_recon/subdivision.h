#pragma once
// Uniform subdivision of the generic head after the rough fit, carrying everything that
// makes the result riggable (UVs, vertex groups, landmark ids, region labels) to the new
// vertices. Loop and Catmull-Clark subdivision are OpenMesh's; this stage adds the
// bookkeeping and a deterministic vertex and face order.

#include <Eigen/Core>

#include "head_recon/mesh.h"

namespace head_recon {

/// Which subdivision scheme subdivide() applies.
enum class SubdivisionScheme {
  automatic,      ///< Catmull-Clark if the mesh has at least one quad, Loop otherwise
  loop,           ///< Loop (triangle meshes only)
  catmull_clark,  ///< Catmull-Clark (triangles, quads or both)
};

struct SubdivideOptions {
  /// Number of subdivision steps in [0, 5]; each multiplies the face count by 4 (the first
  /// Catmull-Clark step turns every n-gon into n quads).
  int levels = 1;
  /// Read by subdivide() only; loop_subdivide and catmull_clark_subdivide ignore it.
  SubdivisionScheme scheme = SubdivisionScheme::automatic;
};

struct SubdivisionResult {
  /// The subdivided mesh: #F' by 3 triangles (Loop) or #F' by 4 quads (Catmull-Clark; with
  /// levels == 0 the input's faces unchanged). Vertices 0..#V-1 are the input's, in order, at
  /// their smoothed positions; UV/FUV are carried if the input had them, N is recomputed if
  /// the input had normals, C is interpolated like vertex_attributes.
  Mesh mesh;
  /// #V' by k: the input's rows for original vertices, the mean of the parent edge's two
  /// endpoints for each edge vertex and the mean of the parent face's corners for each
  /// Catmull-Clark face vertex (applied per level). Empty if none were given.
  Eigen::MatrixXd vertex_attributes;
  /// #V': an original vertex keeps its label; an edge vertex takes its parent edge's label if
  /// both endpoints agree, otherwise the smaller of the two; a Catmull-Clark face vertex takes
  /// the smallest label of its parent face's corners. Empty if none were given.
  Eigen::VectorXi labels;
  /// #V' by 2 vertex indices of the previous level (the input when levels == 1): the parent
  /// edge's endpoints (smaller first) of an edge vertex, (v, v) for an original vertex v and
  /// (-1, -1) for a Catmull-Clark face vertex. With levels == 0 it is (v, v) for every vertex.
  Eigen::MatrixXi parents;
  /// #V': the previous level's face a Catmull-Clark face vertex was created in, -1 for every
  /// other vertex (always -1 after Loop subdivision).
  Eigen::VectorXi parent_face;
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

/// Catmull-Clark subdivision (OpenMesh::Subdivider::Uniform::CatmullClarkT) of a manifold
/// triangle, quad or mixed mesh (#F by 4 with -1 padding the triangles), `levels` times.
/// Each level adds one vertex per edge and one per face and splits every n-gon into n quads:
/// V' = V + E + F, F' = the number of corners. Interior points follow Catmull-Clark's rules;
/// at a boundary OpenMesh's rules apply: a boundary edge vertex is the edge midpoint and a
/// boundary vertex moves to 2/3 of itself plus 1/6 of each boundary neighbour, so a boundary
/// loop stays one boundary loop with twice the edges.
///
/// Order of every level's output (independent of OpenMesh's internal order):
/// - vertices: the previous level's vertices 0..V-1, then one vertex per edge in order of
///   the edge's first appearance walking the faces in order and each face's corners k in
///   order (edge from corner k to corner k+1), then one vertex per face in face order;
/// - faces: for each parent face f in order, for each corner k, the quad
///   (corner k, vertex of edge (k, k+1), vertex of f, vertex of edge (k-1, k)), which keeps
///   the parent's orientation.
/// UVs: each child quad lies in one parent face; a corner takes the parent corner's UV, the
/// mean of the edge's two corner UVs in that face (shared with the neighbouring face only
/// where both faces use the same two UV indices), or the mean of the face's corner UVs, so
/// UV seams stay sharp. New UVs are appended after the input's, in order of first use.
///
/// vertex_attributes: #V by k or empty. labels: #V or empty (see SubdivisionResult for
/// the rules). Throws InvalidInput if the mesh fails validate_mesh, has no faces, a face
/// with a repeated vertex, a non-manifold edge or vertex, UV/FUV, C, vertex_attributes or
/// labels of the wrong shape (or non-finite values), or levels is outside [0, 5] or would
/// overflow the index range. Throws SolverError if OpenMesh's output does not have
/// Catmull-Clark's structure.
SubdivisionResult catmull_clark_subdivide(const Mesh& mesh, const SubdivideOptions& options = {},
                                          const Eigen::MatrixXd& vertex_attributes = {},
                                          const Eigen::VectorXi& labels = {});

/// Subdivides by options.scheme: catmull_clark_subdivide, loop_subdivide, or (automatic)
/// Catmull-Clark when any face of the mesh is a quad and Loop otherwise, so a triangle
/// generic gets Loop and a quad-dominant generic Catmull-Clark. Throws what the chosen
/// function throws.
SubdivisionResult subdivide(const Mesh& mesh, const SubdivideOptions& options = {},
                            const Eigen::MatrixXd& vertex_attributes = {},
                            const Eigen::VectorXi& labels = {});

}  // namespace head_recon
