#pragma once
// Connectivity of a face matrix, as free functions over F in the manner of libigl (edges,
// unique_edge_map, boundary_loop, adjacency_list, vertex_triangle_adjacency): the unique
// edges and the face sides of each, boundary edges and loops, vertex rings, the faces
// around each vertex, and rings grown from seed vertices. One layer for every stage, so
// that "edge", "boundary" and "neighbour" mean the same everywhere.
//
// F is #F by 3 (triangles) or #F by 4 (quad-dominant, -1 in the last column pads a
// triangle). Side (f, k) of F runs from corner k to corner k + 1 (mod the face's size) of
// face f and has the id s = 4 f + k (with three columns too). An edge is an unordered pair
// of distinct vertices that are consecutive corners of a face: a quad's diagonals are no
// edges, and a side joining a vertex to itself (a face repeating a corner) belongs to no
// edge.

#include <Eigen/Core>
#include <cstddef>
#include <vector>

namespace head_recon {

/// The neighbours of every vertex: #V lists of vertex ids.
using VertexRings = std::vector<std::vector<Eigen::Index>>;

/// The unique edges of a face matrix, the face sides on each edge, and the edges by their
/// smaller vertex (libigl's unique_edge_map, over triangles and quads). Built by edge_topology in
/// time linear in the corners (a counting sort of the sides by their smaller vertex).
struct EdgeTopology {
  /// #E by 2: the two vertices of every edge, smaller first. Edges are numbered in order of
  /// their vertices: by the smaller, then by the larger.
  Eigen::MatrixXi ends;
  /// The shape of F: the edge of side (f, k), or -1 (padding, or a side joining a vertex
  /// to itself).
  Eigen::MatrixXi side_edge;
  /// #E + 1 offsets into sides: the sides of edge e are sides[side_start[e]] to
  /// sides[side_start[e + 1] - 1], ascending (so their faces are in face order). One side
  /// is a boundary edge, two an interior edge of a manifold, more a non-manifold edge.
  std::vector<int> side_start;
  std::vector<int> sides;  ///< side ids 4 f + k
  /// #V + 1: the edges whose smaller vertex is v are vertex_start[v] to
  /// vertex_start[v + 1] - 1.
  std::vector<int> vertex_start;

  Eigen::Index n_edges() const { return ends.rows(); }
  /// Face sides on edge e (>= 1).
  int side_count(Eigen::Index e) const {
    return side_start[static_cast<std::size_t>(e) + 1] - side_start[static_cast<std::size_t>(e)];
  }
  static int face_of_side(int side) { return side / 4; }
  static int corner_of_side(int side) { return side % 4; }
};

/// The edge topology of F (#F by 3, or #F by 4 with -1 padding) over vertex_count vertices.
/// Throws InvalidInput if F has a column count other than 3 or 4, or a corner outside
/// [0, vertex_count).
EdgeTopology edge_topology(const Eigen::MatrixXi& F, Eigen::Index vertex_count);

/// The edge between vertices a and b (either order), or -1 if there is none.
int find_edge(const EdgeTopology& topology, int a, int b);

/// The side from a to b (a and b consecutive corners of a face in that order: the halfedge
/// a -> b), or -1 if no face has one; the first in face order if several do. topology is
/// edge_topology(F, ...).
int find_side(const EdgeTopology& topology, const Eigen::MatrixXi& F, int a, int b);

/// True if two faces have a side in the same direction (a -> b in both): the faces are not
/// consistently oriented, or an edge has more than two faces.
bool has_repeated_side(const EdgeTopology& topology, const Eigen::MatrixXi& F);

/// A winding for every face that agrees across every edge of two faces, per connected piece
/// (faces joined through such edges), and the pieces.
struct FaceOrientation {
  /// #F: 1 for a face whose corners are to be reversed to agree with the first face of its
  /// piece, else 0. On a non-orientable piece (a Moebius strip) some edge still disagrees.
  Eigen::VectorXi flip;
  Eigen::VectorXi piece;  ///< #F: the piece of each face, 0 to n_pieces - 1, by first face
  int n_pieces = 0;
};

/// Orients the faces of F (topology = edge_topology(F, ...)) consistently by breadth-first
/// search over the edges with exactly two face sides, from the first face of each piece.
FaceOrientation consistent_orientation(const Eigen::MatrixXi& F, const EdgeTopology& topology);

/// The edges with exactly one face side, ascending.
std::vector<int> boundary_edges(const EdgeTopology& topology);

/// A loop of boundary edges, in the direction of its faces' sides.
struct BoundaryLoop {
  /// vertices[k] -> vertices[k + 1] (the last back to the first) is a side of faces[k].
  std::vector<int> vertices;
  std::vector<int> faces;  ///< rows of F
  /// The vertex the last side ends at: vertices[0] unless the walk did not close.
  int end = -1;
  /// Every vertex of the loop starts one boundary side and ends one, and the walk closed.
  /// False where boundaries touch at a vertex (the loop then turns at the first unused
  /// side there) or a chain ends without closing.
  bool manifold = true;
};

/// The boundary edges of F (topology = edge_topology(F, ...)) joined into loops by walking
/// each from its side's end to the boundary side starting there. The boundary sides are
/// ordered by (first, second) vertex; each loop starts at the first side not yet walked,
/// so loops come in order of their smallest start vertex and each starts there.
std::vector<BoundaryLoop> boundary_loops(const Eigen::MatrixXi& F, const EdgeTopology& topology);

/// Neighbours of every vertex (#V = vertex_count lists, each ascending, no repeats) along
/// the face sides of F (#F by 3 or #F by 4, -1 in the last column pads a triangle; a
/// quad's diagonals are no edges; a side joining a vertex to itself is skipped). The
/// adjacency smooth_seam and fine_fit average over, and the Laplacian of nonrigid_fit and
/// repair. Throws
/// InvalidInput as edge_topology.
VertexRings face_side_neighbours(const Eigen::MatrixXi& F, Eigen::Index vertex_count);

/// Lists of ids in compressed rows: list i is items[start[i]] to items[start[i + 1] - 1].
struct CompressedLists {
  std::vector<int> start;  ///< #lists + 1
  std::vector<int> items;

  /// List i, as a range of ints.
  struct Range {
    const int* first;
    const int* last;
    const int* begin() const { return first; }
    const int* end() const { return last; }
    std::size_t size() const { return static_cast<std::size_t>(last - first); }
    bool empty() const { return first == last; }
  };
  Range operator[](Eigen::Index i) const {
    const int* base = items.data();
    const auto row = static_cast<std::size_t>(i);
    return {base + start[row], base + start[row + 1]};
  }
  Eigen::Index size() const { return static_cast<Eigen::Index>(start.size()) - 1; }
};

/// The faces with a corner at each vertex (libigl's vertex_triangle_adjacency): list v holds
/// rows of F, ascending, a face once even if it repeats v. #V = vertex_count lists. Throws
/// InvalidInput as edge_topology.
CompressedLists vertex_faces(const Eigen::MatrixXi& F, Eigen::Index vertex_count);

/// The neighbours of vertex v along the face sides of F (v's list of face_side_neighbours:
/// ascending, no repeats, not v itself), from the faces at v (faces = vertex_faces(F, ...)).
std::vector<Eigen::Index> vertex_ring(const Eigen::MatrixXi& F, const CompressedLists& faces,
                                      Eigen::Index v);

/// Rings around seed vertices by breadth-first search over `rings` (e.g.
/// face_side_neighbours): result[0] holds the seeds, result[r] the vertices first reached
/// in r steps; each ascending, without repeats. Grows at most k rings (k >= 0) and stops
/// after the first empty ring (which is returned). If `enterable` is not empty (#V, 0/1),
/// only vertices with enterable(v) == 1 join rings 1..k (the seeds always form ring 0).
/// Throws InvalidInput for a seed outside the rings, k < 0, or enterable of the wrong size.
std::vector<std::vector<Eigen::Index>> grow_rings(const VertexRings& rings,
                                                  const std::vector<Eigen::Index>& seeds, int k,
                                                  const Eigen::VectorXi& enterable = {});

}  // namespace head_recon
