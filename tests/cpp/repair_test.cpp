#include "head_recon/repair.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <utility>
#include <vector>

#include "head_recon/exceptions.h"
#include "helpers/meshes.h"

using namespace head_recon;

namespace {

using Pairs = std::vector<std::pair<int, int>>;

bool bit_equal(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() && (a.array() == b.array()).all();
}

// A unit sphere whose cap above z = cos(40 deg) is pushed down through the opposite side:
// the cap's centre ends 0.3 below the south pole. The dent stays a height field over the
// disc, so it crosses only the lower hemisphere.
Mesh make_dented_sphere(Eigen::MatrixXd& reference) {
  Mesh sphere = test::make_icosphere(4);
  reference = sphere.V;
  const double rim = std::cos(40.0 * M_PI / 180.0);
  for (Eigen::Index v = 0; v < sphere.V.rows(); ++v) {
    const double z = sphere.V(v, 2);
    if (z <= rim) continue;
    const double s = (z - rim) / (1 - rim);
    sphere.V(v, 2) = z - 2.3 * s * s * (3 - 2 * s);
  }
  return sphere;
}

std::vector<int> vertex_neighbours_of(const Eigen::MatrixXi& F, int v) {
  std::vector<int> out;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      if (F(f, k) == v) {
        out.push_back(F(f, (k + 1) % 3));
        out.push_back(F(f, (k + 2) % 3));
      }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

Eigen::Vector3d row(const Eigen::MatrixXd& V, int v) { return V.row(v).transpose(); }

// Every pair of a triangle soup (no shared vertices) tested with triangles_intersect.
Pairs brute_force_pairs(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  Pairs pairs;
  for (int f = 0; f < F.rows(); ++f)
    for (int g = f + 1; g < F.rows(); ++g)
      if (triangles_intersect(row(V, F(f, 0)), row(V, F(f, 1)), row(V, F(f, 2)), row(V, F(g, 0)),
                              row(V, F(g, 1)), row(V, F(g, 2))))
        pairs.emplace_back(f, g);
  return pairs;
}

// n triangles with their own corners: random in the unit cube, a quarter of them lying
// exactly in the plane z = 0.5 (coplanar contacts), edges up to 0.3 long.
Mesh make_soup(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0), offset(-0.15, 0.15);
  Mesh soup;
  soup.V.resize(3 * n, 3);
  soup.F.resize(n, 3);
  for (int t = 0; t < n; ++t) {
    const Eigen::RowVector3d centre(unit(rng), unit(rng), unit(rng));
    const bool flat = t % 4 == 0;
    for (int k = 0; k < 3; ++k) {
      Eigen::RowVector3d p = centre + Eigen::RowVector3d(offset(rng), offset(rng), offset(rng));
      if (flat) p.z() = 0.5;
      soup.V.row(3 * t + k) = p;
      soup.F(t, k) = 3 * t + k;
    }
  }
  return soup;
}

}  // namespace

// ----- the triangle-triangle test --------------------------------------------------------

TEST(TrianglesIntersect, KnownConfigurations) {
  const Eigen::Vector3d a0(0, 0, 0), a1(1, 0, 0), a2(0, 1, 0);
  struct Case {
    Eigen::Vector3d b0, b1, b2;
    bool expected;
  };
  const std::vector<Case> cases = {
      // a vertical triangle through the segment x = y = 0.25: pierces A
      {{0.25, 0.25, -1}, {0.25, 0.25, 1}, {2, 2, 0}, true},
      // the same through x = y = 0.6 (outside A, x + y > 1): misses
      {{0.6, 0.6, -1}, {0.6, 0.6, 1}, {2, 2, 0}, false},
      // the first one moved away
      {{5.25, 0.25, -1}, {5.25, 0.25, 1}, {7, 2, 0}, false},
      // parallel to A, just above it
      {{0, 0, 1e-9}, {1, 0, 1e-9}, {0, 1, 1e-9}, false},
      // touching A only at its corner (1, 0, 0)
      {{1, 0, 0}, {2, 0, 1}, {2, 0, -1}, true},
      // touching A's hypotenuse at its midpoint with a corner
      {{0.5, 0.5, 0}, {1, 1, 1}, {1, 1, -1}, true},
      // coplanar, overlapping
      {{0.2, 0.2, 0}, {1.2, 0.2, 0}, {0.2, 1.2, 0}, true},
      // coplanar, inside A
      {{0.1, 0.1, 0}, {0.2, 0.1, 0}, {0.1, 0.2, 0}, true},
      // coplanar, apart
      {{2, 2, 0}, {3, 2, 0}, {2, 3, 0}, false},
      // degenerate (a segment) crossing A
      {{0.3, 0.3, -1}, {0.3, 0.3, 1}, {0.3, 0.3, 0.5}, true},
      // degenerate (a segment) passing beside A
      {{0.8, 0.8, -1}, {0.8, 0.8, 1}, {0.8, 0.8, 0.5}, false},
  };
  for (std::size_t c = 0; c < cases.size(); ++c) {
    const Case& k = cases[c];
    EXPECT_EQ(triangles_intersect(a0, a1, a2, k.b0, k.b1, k.b2), k.expected) << "case " << c;
    EXPECT_EQ(triangles_intersect(k.b0, k.b1, k.b2, a0, a1, a2), k.expected)
        << "case " << c << " swapped";
    EXPECT_EQ(triangles_intersect(a2, a0, a1, k.b1, k.b0, k.b2), k.expected)
        << "case " << c << " reordered";
  }
}

// ----- self-intersections ----------------------------------------------------------------

TEST(SelfIntersections, CleanClosedMeshesReportNoNeighbourPairs) {
  const Mesh sphere = test::make_icosphere(3);
  EXPECT_TRUE(self_intersections(sphere.V, sphere.F).empty());
  const Mesh cube = test::make_cube_quads();
  EXPECT_TRUE(self_intersections(cube.V, cube.F).empty());
  const Mesh grid = test::make_grid(6, 5, false);
  EXPECT_TRUE(self_intersections(grid.V, grid.F).empty());
}

TEST(SelfIntersections, CollisionAgreesWithBruteForceOnRandomSoups) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const Mesh soup = make_soup(400, seed);
    const Pairs expected = brute_force_pairs(soup.V, soup.F);
    const Pairs found = self_intersections(soup.V, soup.F);
    EXPECT_GT(expected.size(), 50u) << "seed " << seed;
    EXPECT_EQ(found, expected) << "seed " << seed;
  }
}

TEST(SelfIntersections, SharedVertexPairsOnlyWhenMeetingBeyondIt) {
  // Triangle 0 in z = 0; triangle 1 shares corner 0 and pierces triangle 0 along the
  // segment from the origin to (0.3, 0.3, 0); triangle 2 shares corner 0 and touches
  // nothing else; triangle 3 shares the edge 0-1 with triangle 0, folded under it.
  Eigen::MatrixXd V(7, 3);
  V << 0, 0, 0,      //
      1, 0, 0,       //
      0, 1, 0,       //
      0.3, 0.3, -1,  //
      0.3, 0.3, 1,   //
      -1, -1, 1,     //
      0.5, 0.2, -0.01;
  Eigen::MatrixXi F(4, 3);
  F << 0, 1, 2,  //
      0, 3, 4,   //
      0, 5, 4,   // shares the edge 0-4 with triangle 1 (skipped), touches 0 only at 0
      1, 0, 6;   // shares the edge 0-1 with triangle 0 (skipped), touches 1 only at 0
  const Pairs found = self_intersections(V, F);
  EXPECT_EQ(found, (Pairs{{0, 1}}));
}

TEST(SelfIntersections, DentedSphereIntersectsItselfAndQuadFacesAreReportedById) {
  Eigen::MatrixXd reference;
  const Mesh dented = make_dented_sphere(reference);
  const Pairs pairs = self_intersections(dented.V, dented.F);
  ASSERT_FALSE(pairs.empty());
  for (const auto& [f, g] : pairs) {
    EXPECT_LT(f, g);
    EXPECT_LT(g, dented.F.rows());
  }
  EXPECT_TRUE(std::is_sorted(pairs.begin(), pairs.end()));

  // A cube with a corner pushed through the opposite face: quads are reported as faces.
  Mesh cube = test::make_cube_quads();
  const Eigen::RowVector3d centre = cube.V.colwise().mean();
  cube.V.row(0) = centre + 2.5 * (centre - cube.V.row(0));
  const Pairs cube_pairs = self_intersections(cube.V, cube.F);
  ASSERT_FALSE(cube_pairs.empty());
  for (const auto& [f, g] : cube_pairs) EXPECT_LT(g, cube.F.rows());
}

TEST(SelfIntersections, DetectionTimeOn100kTriangles) {
  const Mesh ellipsoid = test::make_ellipsoid(250, 201, 1.0, 1.3, 0.9);
  ASSERT_EQ(ellipsoid.F.rows(), 100000);
  const auto start = std::chrono::steady_clock::now();
  const Pairs pairs = self_intersections(ellipsoid.V, ellipsoid.F);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("self_intersections: %lld triangles in %.3f s (%zu pairs)\n",
              static_cast<long long>(ellipsoid.F.rows()), seconds, pairs.size());
  EXPECT_TRUE(pairs.empty());
}

// ----- flipped and degenerate faces -----------------------------------------------------

TEST(FlippedFaces, MirroredHalfOfAGridIsFlipped) {
  for (bool quads : {false, true}) {
    const Mesh grid = test::make_grid(6, 4, quads);
    Eigen::MatrixXd folded = grid.V;
    for (Eigen::Index v = 0; v < folded.rows(); ++v)
      if (folded(v, 0) > 0.5) folded(v, 0) = 1.0 - folded(v, 0);
    std::vector<int> expected;
    for (Eigen::Index f = 0; f < grid.F.rows(); ++f) {
      double x = 0;
      for (int k = 0; k < face_size(grid.F, f); ++k) x += grid.V(grid.F(f, k), 0);
      if (x / face_size(grid.F, f) > 0.5) expected.push_back(static_cast<int>(f));
    }
    const Eigen::VectorXi flipped = flipped_faces(folded, grid.V, grid.F);
    EXPECT_EQ(std::vector<int>(flipped.data(), flipped.data() + flipped.size()), expected)
        << (quads ? "quads" : "triangles");
    EXPECT_EQ(flipped_faces(grid.V, grid.V, grid.F).size(), 0);
  }
}

TEST(FlippedFaces, MinCosThresholdsTheTurn) {
  const Mesh grid = test::make_grid(3, 3, false);
  // The reference is the grid turned by 60 degrees about the x axis: every normal turned 60.
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(M_PI / 3, Eigen::Vector3d::UnitX()).matrix();
  const Eigen::MatrixXd reference = grid.V * turn.transpose();
  EXPECT_EQ(flipped_faces(grid.V, reference, grid.F, 0.0).size(), 0);
  EXPECT_EQ(flipped_faces(grid.V, reference, grid.F, 0.4).size(), 0);
  EXPECT_EQ(flipped_faces(grid.V, reference, grid.F, 0.6).size(), grid.F.rows());
}

TEST(DegenerateFaces, CollapsedEdgeAndNeedle) {
  Mesh grid = test::make_grid(4, 4, false);
  EXPECT_EQ(degenerate_faces(grid.V, grid.F).size(), 0);
  // Vertex 6 collapsed onto its neighbour 7: the two faces with edge 6-7 have no area.
  grid.V.row(6) = grid.V.row(7);
  std::vector<int> expected;
  for (Eigen::Index f = 0; f < grid.F.rows(); ++f) {
    const auto r = grid.F.row(f);
    if ((r.array() == 6).any() && (r.array() == 7).any()) expected.push_back(static_cast<int>(f));
  }
  ASSERT_EQ(expected.size(), 2u);
  const Eigen::VectorXi found = degenerate_faces(grid.V, grid.F);
  EXPECT_EQ(std::vector<int>(found.data(), found.data() + found.size()), expected);

  // A needle of ordinary area (a 1e-5 rad corner) next to two unit right triangles.
  Eigen::MatrixXd V(6, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 10, 0, 0, 1000, 0, 0, 1000, 0.01, 0;
  Eigen::MatrixXi F(3, 3);
  F << 0, 1, 2, 1, 3, 2, 3, 4, 5;
  F.row(2) << 0, 4, 5;
  const Eigen::VectorXi needle = degenerate_faces(V, F);
  ASSERT_EQ(needle.size(), 1);
  EXPECT_EQ(needle[0], 2);
  EXPECT_EQ(degenerate_faces(V, F, 1e-6, 0.0).size(), 0);
}

// ----- repair -------------------------------------------------------------------------------

TEST(Repair, DentThroughTheSphereIsUntangled) {
  Eigen::MatrixXd reference;
  const Mesh dented = make_dented_sphere(reference);
  const Eigen::MatrixXi F = dented.F;
  const RepairResult result = repair(dented.V, reference, dented.F);
  EXPECT_GT(result.intersections_before, 0);
  EXPECT_EQ(result.intersections_after, 0);
  EXPECT_EQ(result.flipped_after, 0);
  EXPECT_EQ(result.degenerate_after, 0);
  EXPECT_GT(result.iterations, 0);
  EXPECT_GT(result.moved_vertices, 0);
  EXPECT_EQ(result.V.rows(), dented.V.rows());
  EXPECT_EQ(dented.F, F);
  EXPECT_TRUE(self_intersections(result.V, F).empty());
  EXPECT_EQ(flipped_faces(result.V, reference, F).size(), 0);
  std::printf("dent: %lld pairs, %lld flips before; %d rounds, %lld vertices moved\n",
              static_cast<long long>(result.intersections_before),
              static_cast<long long>(result.flipped_before), result.iterations,
              static_cast<long long>(result.moved_vertices));
}

TEST(Repair, SwappedVerticesFoldIsUnflipped) {
  const Mesh sphere = test::make_icosphere(3);
  const int a = 17;
  const int b = vertex_neighbours_of(sphere.F, a).front();
  Eigen::MatrixXd folded = sphere.V;
  folded.row(a) = sphere.V.row(b);
  folded.row(b) = sphere.V.row(a);
  ASSERT_GT(flipped_faces(folded, sphere.V, sphere.F).size(), 0);
  const RepairResult result = repair(folded, sphere.V, sphere.F);
  EXPECT_GT(result.flipped_before, 0);
  EXPECT_EQ(result.flipped_after, 0);
  EXPECT_EQ(result.intersections_after, 0);
  EXPECT_EQ(flipped_faces(result.V, sphere.V, sphere.F).size(), 0);
  EXPECT_EQ(result.V.rows(), sphere.V.rows());
}

TEST(Repair, CleanMeshIsReturnedUnchanged) {
  const Mesh sphere = test::make_icosphere(3);
  // Clean, but not the reference: a stretched and bumped copy.
  Eigen::MatrixXd V = sphere.V;
  for (Eigen::Index v = 0; v < V.rows(); ++v)
    V.row(v) *= 1.0 + 0.1 * std::sin(3 * V(v, 0)) + 0.2 * (V(v, 2) > 0);
  V.col(1) *= 1.4;
  const RepairResult result = repair(V, sphere.V, sphere.F);
  EXPECT_TRUE(bit_equal(result.V, V));
  EXPECT_EQ(result.iterations, 0);
  EXPECT_EQ(result.moved_vertices, 0);
  EXPECT_EQ(result.intersections_before, 0);
  EXPECT_EQ(result.flipped_before, 0);
  EXPECT_EQ(result.degenerate_before, 0);
}

TEST(Repair, LockedVerticesNeverMove) {
  Eigen::MatrixXd reference;
  const Mesh dented = make_dented_sphere(reference);
  // Lock the south cap the dent passes through, and every fifth vertex of the dent itself.
  RepairOptions options;
  options.locked = Eigen::VectorXi::Zero(dented.V.rows());
  Eigen::Index in_dent = 0;
  for (Eigen::Index v = 0; v < dented.V.rows(); ++v) {
    if (reference(v, 2) < -0.8) options.locked[v] = 1;
    if (dented.V(v, 2) != reference(v, 2) && in_dent++ % 5 == 0) options.locked[v] = 1;
  }
  const RepairResult result = repair(dented.V, reference, dented.F, options);
  EXPECT_GT(result.iterations, 0);
  EXPECT_GT(result.moved_vertices, 0);
  // The counts are those of the returned shape, though only moved faces were re-examined.
  EXPECT_EQ(result.intersections_after,
            static_cast<Eigen::Index>(self_intersections(result.V, dented.F).size()));
  EXPECT_EQ(result.flipped_after, flipped_faces(result.V, reference, dented.F).size());
  EXPECT_EQ(result.degenerate_after, degenerate_faces(result.V, dented.F).size());
  // The locked spikes inside the dent cannot come out; everything else may move.
  for (Eigen::Index v = 0; v < dented.V.rows(); ++v)
    if (options.locked[v] == 1) {
      EXPECT_TRUE(bit_equal(result.V.row(v), dented.V.row(v))) << "locked vertex " << v;
    }

  // With only the south cap locked the dent still comes out completely.
  for (Eigen::Index v = 0; v < dented.V.rows(); ++v) options.locked[v] = reference(v, 2) < -0.8;
  const RepairResult cap_locked = repair(dented.V, reference, dented.F, options);
  EXPECT_EQ(cap_locked.intersections_after, 0);
  for (Eigen::Index v = 0; v < dented.V.rows(); ++v)
    if (options.locked[v] == 1) {
      EXPECT_TRUE(bit_equal(cap_locked.V.row(v), dented.V.row(v))) << "locked vertex " << v;
    }
}

// A flat sheet with a locked row of vertices (like the fitted lip contour) pulled sideways by
// several edge lengths in a narrow tent, the sheet on one side following it and the other
// side left at the reference: the faces next to the row fold over. Pulling the folded side
// back towards the reference cannot undo it (the row may not move); the repair has to carry
// the row's displacement into the free side smoothly.
TEST(Repair, LockedRowPulledAcrossItsNeighboursIsUnfolded) {
  const int cells = 40;
  const double h = 1.0 / cells;
  const Mesh grid = test::make_grid(cells, cells, true);
  const Eigen::MatrixXd& reference = grid.V;
  Eigen::MatrixXd V = reference;
  RepairOptions options;
  options.locked = Eigen::VectorXi::Zero(V.rows());
  for (Eigen::Index v = 0; v < V.rows(); ++v) {
    const double x = reference(v, 0), y = reference(v, 1);
    const int row = static_cast<int>(std::lround(y / h));
    const double tent = std::max(0.0, 1.0 - std::abs(x - 0.5) / (3 * h));
    if (row == cells / 2) options.locked[v] = 1;
    if (row >= cells / 2) {
      const double fade = std::max(0.0, 1.0 - (y - 0.5) / (8 * h));
      V(v, 1) -= 4 * h * tent * fade;
    }
  }
  ASSERT_GT(flipped_faces(V, reference, grid.F).size(), 0);
  const RepairResult result = repair(V, reference, grid.F, options);
  EXPECT_GT(result.flipped_before, 0);
  EXPECT_EQ(result.flipped_after, 0);
  EXPECT_EQ(result.intersections_after, 0);
  EXPECT_EQ(result.degenerate_after, 0);
  EXPECT_EQ(flipped_faces(result.V, reference, grid.F).size(), 0);
  EXPECT_TRUE(self_intersections(result.V, grid.F).empty());
  for (Eigen::Index v = 0; v < V.rows(); ++v)
    if (options.locked[v] == 1) {
      EXPECT_TRUE(bit_equal(result.V.row(v), V.row(v))) << "locked vertex " << v;
    }
  std::printf("locked row: %lld flips before; %d rounds, %lld vertices moved\n",
              static_cast<long long>(result.flipped_before), result.iterations,
              static_cast<long long>(result.moved_vertices));
}

// A sheet with two folds: one among locked vertices only (a locked vertex pushed across
// its locked neighbours, like a shut eyelid that is left alone), one among free vertices.
// The free fold is repaired; the locked one is counted but not targeted: the free vertices
// around it stay bit-exact and the repair stops when the free fold is out.
TEST(Repair, FoldsAmongLockedVerticesOnlyAreCountedNotTargeted) {
  const int cells = 30;
  const double h = 1.0 / cells;
  const Mesh grid = test::make_grid(cells, cells, true);
  const Eigen::MatrixXd& reference = grid.V;
  Eigen::MatrixXd V = reference;
  auto id = [&](int i, int j) { return j * (cells + 1) + i; };
  RepairOptions options;
  options.locked = Eigen::VectorXi::Zero(V.rows());
  for (int j = 5; j <= 9; ++j)
    for (int i = 5; i <= 11; ++i) options.locked[id(i, j)] = 1;
  V(id(8, 7), 0) += 2.5 * h;  // across its locked right neighbour: its faces turn over
  V(id(22, 20), 0) += 2.5 * h;  // the same among free vertices
  const Eigen::Index locked_flips = flipped_faces(V, reference, grid.F).size();
  ASSERT_GT(locked_flips, 0);
  const RepairResult result = repair(V, reference, grid.F, options);
  // Only the locked fold is left.
  Eigen::MatrixXd locked_only = reference;
  locked_only.row(id(8, 7)) = V.row(id(8, 7));
  const Eigen::Index expected = flipped_faces(locked_only, reference, grid.F).size();
  ASSERT_GT(expected, 0);
  EXPECT_LT(expected, locked_flips);
  EXPECT_EQ(result.flipped_after, expected);
  EXPECT_EQ(flipped_faces(result.V, reference, grid.F).size(), expected);
  // It stops once the free fold is out, instead of running every round at the locked one.
  EXPECT_LT(result.iterations, options.max_iterations);
  for (int j = 0; j <= cells; ++j)
    for (int i = 0; i <= 14; ++i) {
      EXPECT_TRUE(bit_equal(result.V.row(id(i, j)), V.row(id(i, j)))) << "vertex " << i << ", " << j;
    }
}

TEST(Repair, ZeroIterationsOnlyCounts) {
  Eigen::MatrixXd reference;
  const Mesh dented = make_dented_sphere(reference);
  RepairOptions options;
  options.max_iterations = 0;
  const RepairResult result = repair(dented.V, reference, dented.F, options);
  EXPECT_TRUE(bit_equal(result.V, dented.V));
  EXPECT_EQ(result.intersections_after, result.intersections_before);
  EXPECT_EQ(result.intersections_before,
            static_cast<Eigen::Index>(self_intersections(dented.V, dented.F).size()));
}

TEST(Repair, ReportsItsPairsAndTakesKnownOnesForTheSameResult) {
  Eigen::MatrixXd reference;
  const Mesh dented = make_dented_sphere(reference);
  RepairOptions count_only;
  count_only.max_iterations = 0;
  const RepairResult counted = repair(dented.V, reference, dented.F, count_only);
  EXPECT_EQ(counted.intersecting_pairs, self_intersections(dented.V, dented.F));
  ASSERT_FALSE(counted.intersecting_pairs.empty());

  // Given the pairs of the same V, the repair does what it does when it searches them.
  RepairOptions known;
  known.intersections = counted.intersecting_pairs;
  const RepairResult with_known = repair(counted.V, reference, dented.F, known);
  const RepairResult searched = repair(counted.V, reference, dented.F);
  EXPECT_EQ(with_known.intersections_before, searched.intersections_before);
  EXPECT_EQ(with_known.iterations, searched.iterations);
  EXPECT_TRUE(bit_equal(with_known.V, searched.V));
  EXPECT_EQ(searched.intersecting_pairs, self_intersections(searched.V, dented.F));
  EXPECT_TRUE(searched.intersecting_pairs.empty());

  // The known pairs are what it counts: none given means none is repaired.
  RepairOptions none;
  none.intersections = std::vector<std::pair<int, int>>{};
  none.max_iterations = 0;
  EXPECT_EQ(repair(dented.V, reference, dented.F, none).intersections_before, 0);
}

// ----- bad input ----------------------------------------------------------------------------

TEST(Repair, BadInputThrowsInvalidInput) {
  const Mesh sphere = test::make_icosphere(1);
  const Eigen::MatrixXd& V = sphere.V;
  const Eigen::MatrixXi& F = sphere.F;

  Eigen::MatrixXd nan = V;
  nan(3, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(self_intersections(nan, F), InvalidInput);
  EXPECT_THROW(repair(nan, V, F), InvalidInput);
  EXPECT_THROW(repair(V, nan, F), InvalidInput);
  Eigen::MatrixXi out_of_range = F;
  out_of_range(2, 1) = static_cast<int>(V.rows());
  EXPECT_THROW(self_intersections(V, out_of_range), InvalidInput);
  EXPECT_THROW(degenerate_faces(V, out_of_range), InvalidInput);
  EXPECT_THROW(self_intersections(Eigen::MatrixXd(), F), InvalidInput);
  EXPECT_THROW(self_intersections(V, Eigen::MatrixXi::Zero(3, 5)), InvalidInput);
  EXPECT_THROW(flipped_faces(V, V.topRows(5), F), InvalidInput);
  EXPECT_THROW(flipped_faces(V, V, F, 1.5), InvalidInput);
  EXPECT_THROW(degenerate_faces(V, F, -1.0), InvalidInput);
  EXPECT_THROW(degenerate_faces(V, F, 1e-6, std::numeric_limits<double>::quiet_NaN()),
               InvalidInput);
  EXPECT_THROW(repair(V, V.topRows(5), F), InvalidInput);

  auto with = [](auto change) {
    RepairOptions options;
    change(options);
    return options;
  };
  EXPECT_THROW(repair(V, V, F, with([](RepairOptions& o) { o.max_iterations = -1; })),
               InvalidInput);
  EXPECT_THROW(repair(V, V, F, with([](RepairOptions& o) { o.rings = -1; })), InvalidInput);
  EXPECT_THROW(repair(V, V, F, with([](RepairOptions& o) { o.step = 0.0; })), InvalidInput);
  EXPECT_THROW(repair(V, V, F, with([](RepairOptions& o) { o.step = 1.5; })), InvalidInput);
  const Eigen::Index n = V.rows();
  EXPECT_THROW(
      repair(V, V, F, with([&](RepairOptions& o) { o.locked = Eigen::VectorXi::Zero(n - 1); })),
      InvalidInput);
  EXPECT_THROW(
      repair(V, V, F, with([&](RepairOptions& o) { o.locked = Eigen::VectorXi::Constant(n, 2); })),
      InvalidInput);
}
