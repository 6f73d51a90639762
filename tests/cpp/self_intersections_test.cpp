#include "head_recon/self_intersections.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <utility>
#include <vector>

#include "head_recon/triangle_intersection.h"
#include "helpers/meshes.h"

using namespace head_recon;

namespace {

using Pairs = std::vector<std::pair<int, int>>;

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

TEST(SelfIntersections, EdgesCrossingExactlyTouch) {
  // Two triangles standing on either side of the vertical plane through (x1, y1) and
  // (x2, y2), an edge each over that segment: with the edges crossing they touch at one
  // point; with A's edge ending one ulp above B's they do not.
  const double x1 = 0.1234567, y1 = -0.7654321, x2 = 0.3141592, y2 = 0.2718281;
  const Eigen::Vector2d side(-(y2 - y1), x2 - x1), mid(0.5 * (x1 + x2), 0.5 * (y1 + y2));
  Eigen::MatrixXd V(6, 3);
  V.row(0) << x1, y1, 0.61;
  V.row(1) << x2, y2, -0.37;
  V.row(2) << (mid + 0.7 * side).transpose(), 0.2;
  V.row(3) << x1, y1, -0.29;
  V.row(4) << x2, y2, 0.43;
  V.row(5) << (mid - 0.7 * side).transpose(), -0.1;
  Eigen::MatrixXi F(2, 3);
  F << 0, 1, 2, 3, 4, 5;
  EXPECT_EQ(self_intersections(V, F), (Pairs{{0, 1}}));
  V(4, 2) = std::nextafter(V(1, 2), -1.0);
  EXPECT_TRUE(self_intersections(V, F).empty());
}

TEST(SelfIntersections, SearchOfASubsetFindsThePairsOfItsTriangles) {
  Eigen::MatrixXd reference;
  const Mesh dented = make_dented_sphere(reference);
  const FaceTriangulation mesh(dented.F);
  const Pairs all = self_intersecting_pairs(dented.V, mesh, nullptr);
  EXPECT_EQ(all, self_intersections(dented.V, dented.F));
  ASSERT_GT(all.size(), 20u);
  std::vector<int> subset;
  for (int t = 0; t < mesh.T.rows(); t += 3) subset.push_back(t);
  Pairs expected;
  for (const auto& [f, g] : all)
    if (f % 3 == 0 || g % 3 == 0) expected.emplace_back(f, g);
  ASSERT_FALSE(expected.empty());
  EXPECT_EQ(self_intersecting_pairs(dented.V, mesh, &subset), expected);
  for (const auto& [f, g] : all) EXPECT_TRUE(faces_intersect(dented.V, mesh, f, g));
  // On the sphere before the dent the same two faces are apart.
  EXPECT_FALSE(faces_intersect(reference, mesh, all[0].first, all[0].second));
}

TEST(SelfIntersections, ASubsetInTwoFarPlacesIsSearchedNearEachOfThem) {
  // Two dented spheres far apart, and a subset with triangles of both: the search keeps the
  // triangles near either part, and finds the same pairs as the whole mesh's search.
  Eigen::MatrixXd reference;
  const Mesh one = make_dented_sphere(reference);
  Mesh two;
  two.V.resize(2 * one.V.rows(), 3);
  two.V << one.V, one.V.rowwise() + Eigen::RowVector3d(40.0, 0.0, 0.0);
  two.F.resize(2 * one.F.rows(), one.F.cols());
  two.F << one.F, one.F.array() + static_cast<int>(one.V.rows());
  const FaceTriangulation mesh(two.F);
  const Pairs all = self_intersecting_pairs(two.V, mesh, nullptr);
  ASSERT_EQ(all.size() % 2, 0u);
  ASSERT_GT(all.size(), 40u);
  std::vector<int> subset;
  for (int t = 0; t < mesh.T.rows(); t += 5) subset.push_back(t);
  Pairs expected;
  for (const auto& [f, g] : all)
    if (f % 5 == 0 || g % 5 == 0) expected.emplace_back(f, g);
  bool both = false;
  for (const auto& [f, g] : expected) both = both || f >= one.F.rows();
  ASSERT_TRUE(both && expected.front().first < one.F.rows());
  EXPECT_EQ(self_intersecting_pairs(two.V, mesh, &subset), expected);
}

TEST(SelfIntersections, FaceTriangulationListsEachFacesTriangles) {
  const Mesh cube = test::make_cube_quads();
  const FaceTriangulation mesh(cube.F);
  ASSERT_EQ(mesh.T.rows(), 12);
  ASSERT_EQ(mesh.first.size(), 7u);
  for (int f = 0; f < 6; ++f) {
    EXPECT_EQ(mesh.first[f], 2 * f);
    for (int t = mesh.first[f]; t < mesh.first[f + 1]; ++t) EXPECT_EQ(mesh.face_of_triangle[t], f);
  }
  EXPECT_EQ(mesh.first[6], 12);
}
