#include "head_recon/repair.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <utility>
#include <vector>

#include "head_recon/exceptions.h"
#include "head_recon/self_intersections.h"
#include "helpers/meshes.h"

using namespace head_recon;

namespace {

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

}  // namespace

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

TEST(Repair, MinCosTurnsNearlyEdgeOnFacesBack) {
  // One vertex of a flat grid raised so high that its faces stand nearly on edge to the
  // reference (cosines 0.02-0.04): not flipped, but within rounding of it.
  const Mesh grid = test::make_grid(6, 6, false);
  Eigen::MatrixXd raised = grid.V;
  const int apex = 3 * 7 + 3;
  raised(apex, 2) += 6.0;
  ASSERT_EQ(flipped_faces(raised, grid.V, grid.F, 0.0).size(), 0);
  ASSERT_GT(flipped_faces(raised, grid.V, grid.F, 0.05).size(), 0);
  const RepairResult strict = repair(raised, grid.V, grid.F);
  EXPECT_EQ(strict.flipped_before, 0);
  EXPECT_TRUE(bit_equal(strict.V, raised));
  RepairOptions margin;
  margin.min_cos = 0.05;
  const RepairResult turned = repair(raised, grid.V, grid.F, margin);
  EXPECT_GT(turned.flipped_before, 0);
  EXPECT_EQ(turned.flipped_after, 0);
  EXPECT_EQ(flipped_faces(turned.V, grid.V, grid.F, 0.05).size(), 0);
  EXPECT_LT(turned.V(apex, 2), raised(apex, 2));
  margin.min_cos = 1.0;
  EXPECT_THROW(repair(raised, grid.V, grid.F, margin), InvalidInput);
  margin.min_cos = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(repair(raised, grid.V, grid.F, margin), InvalidInput);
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

// ----- releasing locks ----------------------------------------------------------------------

namespace {

// A 30 by 30 sheet with a locked block; one locked vertex is pushed across its locked right
// neighbour (a pinned landmark that noise put across the lid beside it): its faces turn
// over, and repair, which never moves locked vertices, leaves them so. Far away a second
// locked block with no fault.
struct LockedFold {
  int cells = 30;
  Mesh grid;
  Eigen::MatrixXd V;
  RepairOptions options;
  int pushed = 0;
  int far = 0;

  LockedFold() : grid(test::make_grid(30, 30, true)), V(grid.V) {
    const double h = 1.0 / cells;
    const auto id = [&](int i, int j) { return j * (cells + 1) + i; };
    options.locked = Eigen::VectorXi::Zero(V.rows());
    for (int j = 5; j <= 9; ++j)
      for (int i = 5; i <= 11; ++i) options.locked[id(i, j)] = 1;
    for (int j = 22; j <= 25; ++j)
      for (int i = 22; i <= 25; ++i) options.locked[id(i, j)] = 1;
    pushed = id(8, 7);
    far = id(23, 23);
    V(pushed, 0) += 2.5 * h;
  }
};

}  // namespace

TEST(RepairReleasingLocks, AFoldTheLocksHoldIsUntangledAndBlendedBack) {
  const LockedFold fold;
  const Eigen::MatrixXd& reference = fold.grid.V;
  const RepairResult locked = repair(fold.V, reference, fold.grid.F, fold.options);
  ASSERT_GT(locked.flipped_after, 0);  // the locks hold the fold

  ReleaseOptions no_blend;
  no_blend.blend_steps = 0;
  const RepairResult plain = repair_releasing_locks(locked.V, reference, fold.grid.F, fold.options, no_blend);
  const RepairResult blended = repair_releasing_locks(locked.V, reference, fold.grid.F, fold.options);
  for (const RepairResult* r : {&plain, &blended}) {
    EXPECT_EQ(r->flipped_before, locked.flipped_after);
    EXPECT_EQ(r->flipped_after, 0);
    EXPECT_EQ(r->intersections_after, 0);
    EXPECT_EQ(flipped_faces(r->V, reference, fold.grid.F).size(), 0);
    EXPECT_TRUE(self_intersections(r->V, fold.grid.F).empty());
    // The locked block far from the fold is not released.
    EXPECT_TRUE(bit_equal(r->V.row(fold.far), locked.V.row(fold.far)));
  }
  // The pushed vertex moved, and the blend brought it back towards where it was held.
  const double plain_off = (plain.V.row(fold.pushed) - locked.V.row(fold.pushed)).norm();
  const double blended_off = (blended.V.row(fold.pushed) - locked.V.row(fold.pushed)).norm();
  EXPECT_GT(plain_off, 0);
  EXPECT_LT(blended_off, plain_off);
  EXPECT_GT(blended.moved_vertices, 0);
  std::printf("released fold: pushed vertex %.4f from its locked place unblended, %.4f blended\n", plain_off,
              blended_off);
}

TEST(RepairReleasingLocks, LocksMarkedLastGiveWayAfterTheOthers) {
  const LockedFold fold;
  const Eigen::MatrixXd& reference = fold.grid.V;
  const RepairResult locked = repair(fold.V, reference, fold.grid.F, fold.options);
  ASSERT_GT(locked.flipped_after, 0);
  // The pushed vertex released last: its locked neighbours give way first and make room.
  ReleaseOptions release;
  release.last = Eigen::VectorXi::Zero(fold.V.rows());
  release.last[fold.pushed] = 1;
  const RepairResult r = repair_releasing_locks(locked.V, reference, fold.grid.F, fold.options, release);
  EXPECT_EQ(r.flipped_after, 0);
  EXPECT_EQ(r.intersections_after, 0);
  EXPECT_TRUE(bit_equal(r.V.row(fold.pushed), locked.V.row(fold.pushed)));
  // Without the mark the pushed vertex is released with them and moves.
  const RepairResult all = repair_releasing_locks(locked.V, reference, fold.grid.F, fold.options);
  EXPECT_FALSE(bit_equal(all.V.row(fold.pushed), locked.V.row(fold.pushed)));
  release.last = Eigen::VectorXi::Zero(fold.V.rows() - 1);
  EXPECT_THROW(repair_releasing_locks(locked.V, reference, fold.grid.F, fold.options, release), InvalidInput);
}

TEST(RepairReleasingLocks, PullingPinsBackLeavesLockedVerticesInPlace) {
  // Every lock a pin (marked last): the fold is freed only by releasing pins. The pushed pin
  // cannot go further back (its locked neighbours hold the fold there), and pulling it must
  // not drag the locked pins around it, which are in their places (FitSteps.
  // RepairPullsReleasedPinsBack shows a pin pulled back where it can go).
  const LockedFold fold;
  const Eigen::MatrixXd& reference = fold.grid.V;
  const RepairResult locked = repair(fold.V, reference, fold.grid.F, fold.options);
  ASSERT_GT(locked.flipped_after, 0);
  ReleaseOptions release;
  release.last = fold.options.locked;
  release.pin_rings = 0;
  const RepairResult patch_only = repair_releasing_locks(locked.V, reference, fold.grid.F, fold.options, release);
  release.pin_rings = 3;
  const RepairResult pulled = repair_releasing_locks(locked.V, reference, fold.grid.F, fold.options, release);
  for (const RepairResult* r : {&patch_only, &pulled}) {
    EXPECT_EQ(r->flipped_after, 0);
    EXPECT_EQ(r->intersections_after, 0);
  }
  for (Eigen::Index v = 0; v < locked.V.rows(); ++v)
    if (release.last[v] == 1 && patch_only.V.row(v) == locked.V.row(v)) {
      EXPECT_TRUE(bit_equal(pulled.V.row(v), locked.V.row(v))) << v;
    }
  EXPECT_LE((pulled.V.row(fold.pushed) - locked.V.row(fold.pushed)).norm(),
            (patch_only.V.row(fold.pushed) - locked.V.row(fold.pushed)).norm() + 1e-15);
  release.pin_rings = -1;
  EXPECT_THROW(repair_releasing_locks(locked.V, reference, fold.grid.F, fold.options, release), InvalidInput);
}

TEST(RepairReleasingLocks, NoRoundsCleanInputOrNoLocksChangeNothingBeyondRepair) {
  const LockedFold fold;
  const Eigen::MatrixXd& reference = fold.grid.V;
  const RepairResult locked = repair(fold.V, reference, fold.grid.F, fold.options);
  ReleaseOptions none;
  none.rounds = 0;
  const RepairResult kept = repair_releasing_locks(locked.V, reference, fold.grid.F, fold.options, none);
  EXPECT_TRUE(bit_equal(kept.V, locked.V));
  EXPECT_EQ(kept.flipped_after, locked.flipped_after);
  EXPECT_EQ(kept.moved_vertices, 0);

  const RepairResult clean = repair_releasing_locks(reference, reference, fold.grid.F, fold.options);
  EXPECT_TRUE(bit_equal(clean.V, reference));
  EXPECT_EQ(clean.iterations, 0);

  RepairOptions unlocked = fold.options;
  unlocked.locked.resize(0);
  const RepairResult as_repair = repair_releasing_locks(fold.V, reference, fold.grid.F, unlocked);
  EXPECT_TRUE(bit_equal(as_repair.V, repair(fold.V, reference, fold.grid.F, unlocked).V));
}

TEST(RepairReleasingLocks, BadOptionsThrowInvalidInput) {
  const LockedFold fold;
  const auto with = [](auto change) {
    ReleaseOptions o;
    change(o);
    return o;
  };
  const Eigen::MatrixXd& V = fold.V;
  const Eigen::MatrixXi& F = fold.grid.F;
  EXPECT_THROW(repair_releasing_locks(V, V, F, fold.options, with([](ReleaseOptions& o) { o.rounds = -1; })),
               InvalidInput);
  EXPECT_THROW(repair_releasing_locks(V, V, F, fold.options, with([](ReleaseOptions& o) { o.rings = 0; })),
               InvalidInput);
  EXPECT_THROW(repair_releasing_locks(V, V, F, fold.options, with([](ReleaseOptions& o) { o.blend_steps = -1; })),
               InvalidInput);
  EXPECT_THROW(repair_releasing_locks(V, V.topRows(5), F, fold.options), InvalidInput);
  RepairOptions short_lock = fold.options;
  short_lock.locked = Eigen::VectorXi::Zero(V.rows() - 1);
  EXPECT_THROW(repair_releasing_locks(V, fold.grid.V, F, short_lock), InvalidInput);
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
