#pragma once
// Self-intersection search (thesis 3.9): the face pairs of a mesh that meet, beyond the
// corners and edges they share, found by Embree's BVH collision and confirmed by the
// triangle test of triangle_intersection.h.

#include <Eigen/Core>
#include <utility>
#include <vector>

namespace head_recon {

/// Self-intersecting face pairs of a mesh. V is #V by 3; F is #F by 3 or #F by 4
/// (quad-dominant, -1 in the last column pads a triangle; quads are split along 0-2 as in
/// triangulate). Candidate triangle pairs come from Embree's BVH collision (rtcCollide of the
/// mesh's user-geometry scene with itself); each is confirmed by triangles_intersect.
/// Rule for neighbours: triangles sharing two or three vertex ids (an edge) are never
/// reported; triangles sharing exactly one vertex id p are reported only if they meet
/// beyond p, i.e. the edge opposite p of either one meets the other triangle. Triangles of
/// the same face are never paired. Vertices with distinct ids at one position count as
/// touching. Returns (f, g) face ids of F with f < g, each pair once, sorted. Safe to call
/// from several threads. Throws InvalidInput for the meshes validate_mesh rejects;
/// SolverError if Embree fails.
std::vector<std::pair<int, int>> self_intersections(const Eigen::MatrixXd& V,
                                                    const Eigen::MatrixXi& F);

/// A face matrix triangulated once (as triangulate splits it), with the triangles of each
/// face: what repeated searches on one mesh share.
struct FaceTriangulation {
  Eigen::MatrixXi T;                 ///< #T by 3 triangles
  Eigen::VectorXi face_of_triangle;  ///< #T: the face of F each triangle comes from
  std::vector<int> first;  ///< #F + 1: the triangles of face f are first[f] .. first[f + 1] - 1

  explicit FaceTriangulation(const Eigen::MatrixXi& F);
};

/// The self-intersecting face pairs (as self_intersections returns them) of shape V of
/// `mesh` with at least one triangle in `subset` (ids into mesh.T); every pair when
/// subset is null. V must be valid for the faces the triangulation was built from (not
/// checked). Throws SolverError if Embree fails.
std::vector<std::pair<int, int>> self_intersecting_pairs(const Eigen::MatrixXd& V,
                                                         const FaceTriangulation& mesh,
                                                         const std::vector<int>* subset);

/// True if faces f and g (f != g) of `mesh` meet in shape V under the neighbour rule of
/// self_intersections. Not checked, as self_intersecting_pairs.
bool faces_intersect(const Eigen::MatrixXd& V, const FaceTriangulation& mesh, int f, int g);

}  // namespace head_recon
