#include "head_recon/decimate.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <set>

#include "head_recon/exceptions.h"
#include "head_recon/mesh_info.h"
#include "helpers/meshes.h"

using namespace head_recon;
using namespace head_recon::test;

TEST(Decimate, KeepsASphereOnItselfAtAboutTheTarget) {
  const Mesh sphere = make_icosphere(6, 1.0);  // 81920 triangles
  ASSERT_EQ(triangle_count(sphere.F), 81920);
  const DecimateResult d = decimate(sphere, 10000);
  EXPECT_EQ(d.triangles_before, 81920);
  EXPECT_GT(d.mesh.F.rows(), 8500);
  EXPECT_LT(d.mesh.F.rows(), 11500);
  EXPECT_EQ(d.mesh.F.cols(), 3);
  EXPECT_GT(d.cell, 0.0);
  double worst = 0;
  for (Eigen::Index v = 0; v < d.mesh.V.rows(); ++v) worst = std::max(worst, std::abs(d.mesh.V.row(v).norm() - 1.0));
  // The quadric places each vertex on the surface, far closer than the cell's size.
  EXPECT_LT(worst, 0.05 * d.cell);
  // Every vertex is used; no triangle repeats, in either winding.
  std::set<int> used(d.mesh.F.data(), d.mesh.F.data() + d.mesh.F.size());
  EXPECT_EQ(static_cast<Eigen::Index>(used.size()), d.mesh.V.rows());
  std::set<std::array<int, 3>> seen;
  for (Eigen::Index f = 0; f < d.mesh.F.rows(); ++f) {
    std::array<int, 3> t = {d.mesh.F(f, 0), d.mesh.F(f, 1), d.mesh.F(f, 2)};
    std::sort(t.begin(), t.end());
    EXPECT_TRUE(seen.insert(t).second) << f;
  }
  // The winding is kept: the triangles face outward as the sphere's do.
  for (Eigen::Index f = 0; f < d.mesh.F.rows(); ++f) {
    const Eigen::Vector3d a = d.mesh.V.row(d.mesh.F(f, 0)), b = d.mesh.V.row(d.mesh.F(f, 1)),
                          c = d.mesh.V.row(d.mesh.F(f, 2));
    EXPECT_GT((b - a).cross(c - a).dot(a + b + c), 0.0) << f;
  }
}

TEST(Decimate, IsDeterministic) {
  const Mesh sphere = make_icosphere(5, 2.0);
  const DecimateResult a = decimate(sphere, 2000), b = decimate(sphere, 2000);
  EXPECT_EQ(a.mesh.V, b.mesh.V);
  EXPECT_EQ(a.mesh.F, b.mesh.F);
}

TEST(Decimate, DoesNotMergeTwoSheetsThroughOneCell) {
  // Two parallel grids 1/100 of their size apart (closed lips, an eyelid slit), far
  // closer than the cells: each keeps its own vertices.
  const Mesh grid = make_grid(120, 120, false);
  Mesh two;
  two.V.resize(2 * grid.V.rows(), 3);
  two.V << grid.V, grid.V;
  const double size = (grid.V.colwise().maxCoeff() - grid.V.colwise().minCoeff()).maxCoeff();
  two.V.bottomRows(grid.V.rows()).col(2).array() += 0.01 * size;
  two.F.resize(2 * grid.F.rows(), 3);
  two.F << grid.F, (grid.F.array() + static_cast<int>(grid.V.rows())).matrix();
  const DecimateResult d = decimate(two, 2000);
  ASSERT_GT(d.cell, 0.02 * size);
  const double z0 = grid.V.col(2).mean();
  for (Eigen::Index f = 0; f < d.mesh.F.rows(); ++f) {
    int upper = 0;
    for (int k = 0; k < 3; ++k) upper += d.mesh.V(d.mesh.F(f, k), 2) > z0 + 0.005 * size;
    EXPECT_TRUE(upper == 0 || upper == 3) << "triangle " << f << " joins the two sheets";
  }
}

TEST(Decimate, QuadsCountTwoTriangles) {
  const Mesh grid = make_grid(100, 100, true);
  EXPECT_EQ(triangle_count(grid.F), 2 * grid.F.rows());
  const DecimateResult d = decimate(grid, 4000);
  EXPECT_EQ(d.triangles_before, 2 * grid.F.rows());
  EXPECT_LT(d.mesh.F.rows(), 4600);
}

TEST(Decimate, RefusesWhatItCannotDecimate) {
  Mesh cloud;
  cloud.V = make_icosphere(2).V;
  EXPECT_THROW(decimate(cloud, 1000), InvalidInput);
  EXPECT_THROW(decimate(make_icosphere(3), 99), InvalidInput);
  Mesh flat = make_icosphere(3);
  flat.V.setZero();
  EXPECT_THROW(decimate(flat, 1000), InvalidInput);
}
