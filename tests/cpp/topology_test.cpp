#include "head_recon/topology.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <utility>

#include "head_recon/exceptions.h"
#include "head_recon/mesh.h"
#include "helpers/meshes.h"

using namespace head_recon;
using Eigen::Index;

namespace {

// Every edge's sides really join its two vertices, every side with an edge is listed on it.
void expect_consistent(const Eigen::MatrixXi& F, const EdgeTopology& t) {
  std::size_t listed = 0;
  for (Index e = 0; e < t.n_edges(); ++e) {
    ASSERT_GE(t.side_count(e), 1);
    EXPECT_LT(t.ends(e, 0), t.ends(e, 1));
    for (int i = t.side_start[e]; i < t.side_start[e + 1]; ++i) {
      const int s = t.sides[i];
      if (i > t.side_start[e]) {
        EXPECT_LT(t.sides[i - 1], s);
      }
      const int f = t.face_of_side(s), k = t.corner_of_side(s);
      const int a = F(f, k), b = F(f, (k + 1) % face_size(F, f));
      EXPECT_EQ(std::min(a, b), t.ends(e, 0));
      EXPECT_EQ(std::max(a, b), t.ends(e, 1));
      EXPECT_EQ(t.side_edge(f, k), e);
      ++listed;
    }
  }
  EXPECT_EQ(listed, t.sides.size());
}

std::set<std::pair<int, int>> edge_set(const EdgeTopology& t) {
  std::set<std::pair<int, int>> edges;
  for (Index e = 0; e < t.n_edges(); ++e) edges.emplace(t.ends(e, 0), t.ends(e, 1));
  return edges;
}

}  // namespace

TEST(Topology, TetrahedronHasSixInteriorEdges) {
  const Mesh tet = test::make_tetrahedron();
  const EdgeTopology t = edge_topology(tet.F, tet.V.rows());
  ASSERT_EQ(t.n_edges(), 6);
  expect_consistent(tet.F, t);
  for (Index e = 0; e < 6; ++e) EXPECT_EQ(t.side_count(e), 2);
  EXPECT_TRUE(boundary_edges(t).empty());
  EXPECT_TRUE(boundary_loops(tet.F, t).empty());
}

TEST(Topology, EdgesAreNumberedByTheirVertices) {
  Eigen::MatrixXi F(2, 3);
  F << 3, 1, 2, 0, 1, 3;  // sides 3-1, 1-2, 2-3, then 0-1, 1-3 (again), 3-0
  const EdgeTopology t = edge_topology(F, 4);
  ASSERT_EQ(t.n_edges(), 5);
  const int expected[5][2] = {{0, 1}, {0, 3}, {1, 2}, {1, 3}, {2, 3}};
  for (int e = 0; e < 5; ++e) {
    EXPECT_EQ(t.ends(e, 0), expected[e][0]) << e;
    EXPECT_EQ(t.ends(e, 1), expected[e][1]) << e;
  }
  EXPECT_EQ(t.vertex_start, (std::vector<int>{0, 2, 4, 5, 5}));
  EXPECT_EQ(t.side_edge(0, 0), 3);  // 3-1
  EXPECT_EQ(t.side_edge(1, 1), 3);  // 1-3 again
  EXPECT_EQ(t.side_edge(1, 2), 1);  // 3-0
  EXPECT_EQ(t.side_count(3), 2);
  EXPECT_EQ(t.sides[t.side_start[3]], 0);      // face 0, corner 0
  EXPECT_EQ(t.sides[t.side_start[3] + 1], 5);  // face 1, corner 1
  EXPECT_EQ(find_edge(t, 3, 1), 3);
  EXPECT_EQ(find_edge(t, 0, 3), 1);
  EXPECT_EQ(find_edge(t, 0, 2), -1);
  EXPECT_EQ(find_edge(t, 2, 2), -1);
  EXPECT_EQ(find_edge(t, -1, 2), -1);
  EXPECT_EQ(find_edge(t, 0, 9), -1);
  EXPECT_EQ(find_side(t, F, 3, 1), 0);  // face 0, corner 0
  EXPECT_EQ(find_side(t, F, 1, 3), 5);  // face 1, corner 1
  EXPECT_EQ(find_side(t, F, 1, 2), 1);
  EXPECT_EQ(find_side(t, F, 2, 1), -1);
  EXPECT_EQ(find_side(t, F, 0, 2), -1);
  EXPECT_FALSE(has_repeated_side(t, F));
}

TEST(Topology, RepeatedSidesShowInconsistentOrientationAndNonManifoldEdges) {
  Eigen::MatrixXi F(2, 3);
  F << 0, 1, 2, 0, 2, 3;
  EXPECT_FALSE(has_repeated_side(edge_topology(F, 4), F));
  F.row(1) << 0, 3, 2;  // 2 -> 0 in both faces
  EXPECT_TRUE(has_repeated_side(edge_topology(F, 4), F));
  Eigen::MatrixXi book(3, 3);
  book << 0, 1, 2, 0, 1, 3, 1, 0, 4;
  EXPECT_TRUE(has_repeated_side(edge_topology(book, 5), book));
  const Mesh cube = test::make_cube_quads();
  EXPECT_FALSE(has_repeated_side(edge_topology(cube.F, cube.V.rows()), cube.F));
}

TEST(Topology, QuadCubeHasTwelveEdgesAndNoDiagonals) {
  const Mesh cube = test::make_cube_quads();
  const EdgeTopology t = edge_topology(cube.F, cube.V.rows());
  EXPECT_EQ(t.n_edges(), 12);
  expect_consistent(cube.F, t);
  for (Index f = 0; f < cube.F.rows(); ++f) {
    EXPECT_EQ(find_edge(t, cube.F(f, 0), cube.F(f, 2)), -1);
    EXPECT_EQ(find_edge(t, cube.F(f, 1), cube.F(f, 3)), -1);
  }
  const VertexRings rings = face_side_neighbours(cube.F, cube.V.rows());
  for (const auto& ring : rings) EXPECT_EQ(ring.size(), 3u);
}

TEST(Topology, PaddedTrianglesAndRepeatedCornersHaveNoEdgeThere) {
  Eigen::MatrixXi F(3, 4);
  F << 0, 1, 2, -1,  // a triangle padded to four columns
      1, 3, 4, 2,    // a quad
      4, 4, 5, -1;   // repeats a corner: side 4-4 joins no edge
  const EdgeTopology t = edge_topology(F, 6);
  expect_consistent(F, t);
  EXPECT_EQ(t.side_edge(0, 3), -1);
  EXPECT_EQ(t.side_edge(2, 3), -1);
  EXPECT_EQ(t.side_edge(2, 0), -1);
  EXPECT_GE(t.side_edge(2, 1), 0);
  EXPECT_EQ(t.n_edges(), 3 + 3 + 1);               // 0-1 1-2 2-0, 1-3 3-4 4-2, 4-5
  EXPECT_EQ(t.side_count(find_edge(t, 4, 5)), 2);  // 4-5 and 5-4 of the degenerate face
  EXPECT_EQ(t.side_count(find_edge(t, 1, 2)), 2);
  const VertexRings rings = face_side_neighbours(F, 6);
  EXPECT_EQ(rings[4], (std::vector<Index>{2, 3, 5}));  // not itself
  EXPECT_EQ(rings[5], (std::vector<Index>{4}));
  const CompressedLists faces = vertex_faces(F, 6);
  ASSERT_EQ(faces.size(), 6);
  const auto list = [&](Index v) { return std::vector<int>(faces[v].begin(), faces[v].end()); };
  EXPECT_EQ(list(4), (std::vector<int>{1, 2}));  // face 2 once although it repeats 4
  EXPECT_EQ(list(2), (std::vector<int>{0, 1}));
  EXPECT_EQ(list(5), (std::vector<int>{2}));
  EXPECT_EQ(list(0), (std::vector<int>{0}));
  for (Index v = 0; v < 6; ++v)
    EXPECT_EQ(vertex_ring(F, faces, v), rings[static_cast<std::size_t>(v)]) << v;
}

TEST(Topology, BookOfThreeTrianglesHasANonManifoldEdge) {
  Eigen::MatrixXi F(3, 3);
  F << 0, 1, 2, 0, 1, 3, 1, 0, 4;
  const EdgeTopology t = edge_topology(F, 5);
  expect_consistent(F, t);
  const int spine = find_edge(t, 0, 1);
  ASSERT_GE(spine, 0);
  EXPECT_EQ(t.side_count(spine), 3);
  EXPECT_EQ(boundary_edges(t).size(), 6u);
}

TEST(Topology, GridBoundaryIsOneLoopAlongTheFaces) {
  for (bool quads : {true, false}) {
    const Mesh grid = test::make_grid(4, 3, quads);
    const EdgeTopology t = edge_topology(grid.F, grid.V.rows());
    expect_consistent(grid.F, t);
    EXPECT_EQ(boundary_edges(t).size(), 14u);
    EXPECT_EQ(t.n_edges(), quads ? 31 : 31 + 12);
    const std::vector<BoundaryLoop> loops = boundary_loops(grid.F, t);
    ASSERT_EQ(loops.size(), 1u);
    const BoundaryLoop& loop = loops[0];
    EXPECT_TRUE(loop.manifold);
    ASSERT_EQ(loop.vertices.size(), 14u);
    ASSERT_EQ(loop.faces.size(), 14u);
    EXPECT_EQ(loop.vertices[0], 0);  // starts at its smallest vertex
    EXPECT_EQ(loop.end, 0);
    for (std::size_t k = 0; k < loop.vertices.size(); ++k) {
      const int a = loop.vertices[k], b = loop.vertices[(k + 1) % loop.vertices.size()];
      const int f = loop.faces[k];
      bool side = false;  // a -> b runs as a side of face f
      for (int c = 0; c < face_size(grid.F, f); ++c)
        side = side || (grid.F(f, c) == a && grid.F(f, (c + 1) % face_size(grid.F, f)) == b);
      EXPECT_TRUE(side) << a << " -> " << b << " in face " << f;
      // Boundary vertices lie on the square's border.
      const double x = grid.V(a, 0), y = grid.V(a, 1);
      EXPECT_TRUE(x == 0 || x == 1 || y == 0 || y == 1);
    }
  }
}

TEST(Topology, LoopsComeInOrderOfTheirSmallestVertex) {
  const Mesh a = test::make_grid(2, 2, true), b = test::make_grid(3, 1, false);
  Eigen::MatrixXi F(a.F.rows() + b.F.rows(), 4);
  F.topRows(a.F.rows()) = (a.F.array() + static_cast<int>(b.V.rows())).matrix();  // a after b
  F.bottomRows(b.F.rows()).leftCols(3) = b.F;
  F.bottomRows(b.F.rows()).col(3).setConstant(-1);
  const Index n = a.V.rows() + b.V.rows();
  const std::vector<BoundaryLoop> loops = boundary_loops(F, edge_topology(F, n));
  ASSERT_EQ(loops.size(), 2u);
  EXPECT_EQ(loops[0].vertices.size(), 8u);  // b's border
  EXPECT_EQ(loops[0].vertices[0], 0);
  EXPECT_EQ(loops[1].vertices.size(), 8u);  // a's border
  EXPECT_EQ(loops[1].vertices[0], b.V.rows());
  for (int f : loops[0].faces) EXPECT_GE(f, a.F.rows());
}

TEST(Topology, LoopsThroughABowTieVertexAreNotManifold) {
  Eigen::MatrixXi F(2, 3);
  F << 0, 1, 2, 0, 3, 4;
  const std::vector<BoundaryLoop> loops = boundary_loops(F, edge_topology(F, 5));
  std::size_t sides = 0;
  for (const BoundaryLoop& loop : loops) {
    EXPECT_FALSE(loop.manifold);
    sides += loop.vertices.size();
  }
  EXPECT_EQ(sides, 6u);
}

TEST(Topology, ABoundaryThatDoesNotCloseIsAChain) {
  Eigen::MatrixXi F(2, 3);
  F << 0, 1, 2, 0, 3, 2;  // edge 0-2 runs 2 -> 0 in both faces: boundary sides all end at 2
  const std::vector<BoundaryLoop> loops = boundary_loops(F, edge_topology(F, 4));
  ASSERT_EQ(loops.size(), 2u);
  EXPECT_EQ(loops[0].vertices, (std::vector<int>{0, 1}));
  EXPECT_EQ(loops[0].faces, (std::vector<int>{0, 0}));
  EXPECT_EQ(loops[1].vertices, (std::vector<int>{0, 3}));
  EXPECT_EQ(loops[1].faces, (std::vector<int>{1, 1}));
  for (const BoundaryLoop& loop : loops) {
    EXPECT_EQ(loop.end, 2);
    EXPECT_FALSE(loop.manifold);
  }
}

TEST(Topology, RingsGrowByEdgeDistanceWithinTheEnterableVertices) {
  const Mesh grid = test::make_grid(6, 6, true);  // vertex (i, j) is 7 j + i
  const VertexRings neighbours = face_side_neighbours(grid.F, grid.V.rows());
  const Index centre = 3 * 7 + 3;
  const auto rings = grow_rings(neighbours, {centre, centre}, 3);
  ASSERT_EQ(rings.size(), 4u);
  EXPECT_EQ(rings[0], (std::vector<Index>{centre}));
  EXPECT_EQ(rings[1].size(), 4u);  // quad sides only: no diagonals
  EXPECT_EQ(rings[2].size(), 8u);
  EXPECT_EQ(rings[3].size(), 12u);  // every vertex at Manhattan distance 3
  for (std::size_t r = 0; r < rings.size(); ++r) {
    EXPECT_TRUE(std::is_sorted(rings[r].begin(), rings[r].end()));
    for (const Index v : rings[r]) EXPECT_EQ(std::abs(v % 7 - 3) + std::abs(v / 7 - 3), int(r));
  }

  // Only the right half (i >= 3) may be entered: the left is never reached.
  Eigen::VectorXi enterable(grid.V.rows());
  for (Index v = 0; v < enterable.size(); ++v) enterable(v) = v % 7 >= 3;
  const auto right = grow_rings(neighbours, {centre}, 10, enterable);
  std::size_t reached = 0;
  for (const auto& ring : right) {
    for (const Index v : ring) EXPECT_GE(v % 7, 3);
    reached += ring.size();
  }
  EXPECT_EQ(reached, 4u * 7u);
  EXPECT_TRUE(right.back().empty());  // stopped at the first empty ring
  EXPECT_LT(right.size(), 11u);

  EXPECT_EQ(grow_rings(neighbours, {centre}, 0).size(), 1u);
  EXPECT_THROW(grow_rings(neighbours, {centre}, -1), InvalidInput);
  EXPECT_THROW(grow_rings(neighbours, {grid.V.rows()}, 1), InvalidInput);
  EXPECT_THROW(grow_rings(neighbours, {centre}, 1, Eigen::VectorXi::Ones(3)), InvalidInput);
}

TEST(Topology, IcosphereEdgesMatchTheNeighbourLists) {
  const Mesh sphere = test::make_icosphere(2);
  const EdgeTopology t = edge_topology(sphere.F, sphere.V.rows());
  expect_consistent(sphere.F, t);
  EXPECT_EQ(t.n_edges(), 3 * sphere.F.rows() / 2);
  std::set<std::pair<int, int>> from_rings;
  const VertexRings rings = face_side_neighbours(sphere.F, sphere.V.rows());
  for (std::size_t v = 0; v < rings.size(); ++v)
    for (const Index u : rings[v])
      if (u > static_cast<Index>(v)) from_rings.emplace(static_cast<int>(v), static_cast<int>(u));
  EXPECT_EQ(from_rings, edge_set(t));
  for (Index e = 0; e < t.n_edges(); ++e) EXPECT_EQ(find_edge(t, t.ends(e, 1), t.ends(e, 0)), e);
  const CompressedLists faces = vertex_faces(sphere.F, sphere.V.rows());
  ASSERT_EQ(faces.size(), sphere.V.rows());
  for (Index v = 0; v < faces.size(); ++v) {
    EXPECT_EQ(faces[v].size(), rings[static_cast<std::size_t>(v)].size());
    EXPECT_EQ(vertex_ring(sphere.F, faces, v), rings[static_cast<std::size_t>(v)]);
    for (const int f : faces[v]) {
      bool corner = false;
      for (int k = 0; k < 3; ++k) corner = corner || sphere.F(f, k) == v;
      EXPECT_TRUE(corner);
    }
  }
}

TEST(Topology, BadFacesAreRejected) {
  Eigen::MatrixXi F(1, 3);
  F << 0, 1, 3;
  EXPECT_THROW(edge_topology(F, 3), InvalidInput);
  EXPECT_THROW(face_side_neighbours(F, 3), InvalidInput);
  EXPECT_THROW(vertex_faces(F, 3), InvalidInput);
  F << 0, -1, 2;
  EXPECT_THROW(edge_topology(F, 3), InvalidInput);
  EXPECT_THROW(edge_topology(Eigen::MatrixXi::Zero(2, 5), 3), InvalidInput);
  // No faces: no edges, every vertex alone.
  const EdgeTopology none = edge_topology(Eigen::MatrixXi(0, 3), 4);
  EXPECT_EQ(none.n_edges(), 0);
  EXPECT_EQ(face_side_neighbours(Eigen::MatrixXi(0, 0), 4).size(), 4u);
}

TEST(Topology, ConsistentOrientationUndoesFlippedFacesPerPiece) {
  // Two icospheres, in one piece each; faces of both flipped at random: the orientation
  // flips exactly those (relative to each piece's first face).
  const Mesh a = test::make_icosphere(2);
  const Eigen::Index n = a.V.rows(), m = a.F.rows();
  Eigen::MatrixXi F(2 * m, 3);
  F << a.F, (a.F.array() + static_cast<int>(n)).matrix();
  std::vector<int> flipped(static_cast<std::size_t>(2 * m), 0);
  for (Eigen::Index f = 0; f < 2 * m; ++f)
    if ((f * 7919) % 5 < 2 && f != 0 && f != m) {
      std::swap(F(f, 1), F(f, 2));
      flipped[static_cast<std::size_t>(f)] = 1;
    }
  const FaceOrientation o = consistent_orientation(F, edge_topology(F, 2 * n));
  EXPECT_EQ(o.n_pieces, 2);
  for (Eigen::Index f = 0; f < 2 * m; ++f) {
    EXPECT_EQ(o.flip(f), flipped[static_cast<std::size_t>(f)]) << f;
    EXPECT_EQ(o.piece(f), f < m ? 0 : 1);
  }
  Eigen::MatrixXi fixed = F;
  for (Eigen::Index f = 0; f < 2 * m; ++f)
    if (o.flip(f)) std::swap(fixed(f, 1), fixed(f, 2));
  EXPECT_FALSE(has_repeated_side(edge_topology(fixed, 2 * n), fixed));
}
