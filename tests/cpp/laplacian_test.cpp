#include "head_recon/laplacian.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>

#include "head_recon/exceptions.h"
#include "head_recon/mesh.h"
#include "head_recon/topology.h"
#include "helpers/meshes.h"

using namespace head_recon;
using Eigen::Index;
using Eigen::MatrixXd;
using Sparse = Eigen::SparseMatrix<double>;

namespace {

// 1 on the border of a grid (x or y at 0 or 1), 0 inside.
Eigen::VectorXi grid_border(const Mesh& grid) {
  Eigen::VectorXi fixed(grid.V.rows());
  for (Index v = 0; v < grid.V.rows(); ++v) {
    const double x = grid.V(v, 0), y = grid.V(v, 1);
    fixed(v) = (x == 0 || x == 1 || y == 0 || y == 1) ? 1 : 0;
  }
  return fixed;
}

// Two linear functions of the grid's positions, one per column.
MatrixXd linear_values(const Mesh& grid) {
  MatrixXd X(grid.V.rows(), 2);
  for (Index v = 0; v < grid.V.rows(); ++v)
    X.row(v) << 2.0 * grid.V(v, 0) + 3.0 * grid.V(v, 1) + 1.0, -grid.V(v, 0) + 0.5 * grid.V(v, 1);
  return X;
}

// Stored entries of column j of A.
int stored(const Sparse& A, Index j) {
  return static_cast<int>(A.outerIndexPtr()[j + 1] - A.outerIndexPtr()[j]);
}

}  // namespace

TEST(Laplacian, UniformLaplacianOfATetrahedronIsDegreeMinusAdjacency) {
  const Mesh tet = test::make_tetrahedron();
  const Sparse L = uniform_laplacian(face_side_neighbours(tet.F, tet.V.rows()));
  ASSERT_EQ(L.rows(), 4);
  const MatrixXd dense = MatrixXd(L);
  for (Index i = 0; i < 4; ++i)
    for (Index j = 0; j < 4; ++j) EXPECT_EQ(dense(i, j), i == j ? 3.0 : -1.0);
}

TEST(Laplacian, UniformLaplacianStoresEveryDiagonalEntryAndSumsRowsToZero) {
  Mesh grid = test::make_grid(3, 3, true);
  VertexRings rings = face_side_neighbours(grid.F, grid.V.rows());
  rings.emplace_back();  // an isolated vertex
  Sparse L = uniform_laplacian(rings);
  ASSERT_EQ(L.rows(), grid.V.rows() + 1);
  const Index isolated = grid.V.rows();
  EXPECT_EQ(stored(L, isolated), 1);  // its zero diagonal is stored
  EXPECT_EQ(L.coeff(isolated, isolated), 0.0);
  L.diagonal().array() += 1.0;  // works in place because every diagonal entry exists
  EXPECT_EQ(L.coeff(isolated, isolated), 1.0);
  L.diagonal().array() -= 1.0;
  const Eigen::VectorXd row_sums = MatrixXd(L).rowwise().sum();
  EXPECT_EQ(row_sums.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(MatrixXd(L), MatrixXd(Sparse(L.transpose())));
  EXPECT_EQ(L.coeff(5, 5), 4.0);  // an interior vertex of a quad grid: four sides
  VertexRings bad = {{1}, {7}};
  EXPECT_THROW(uniform_laplacian(bad), InvalidInput);
}

TEST(Laplacian, SparseCholeskyFactorisesOnePatternForManyMatricesAndRightHandSides) {
  const Mesh sphere = test::make_icosphere(1);
  const Sparse L = uniform_laplacian(face_side_neighbours(sphere.F, sphere.V.rows()));
  const Index n = L.rows();
  SparseCholesky cholesky("test");
  cholesky.analyze_pattern(L);
  const MatrixXd B = MatrixXd::Random(n, 3);
  for (double shift : {0.5, 2.0}) {
    Sparse A = L;
    A.diagonal().array() += shift;
    cholesky.factorize(A);
    const MatrixXd X = cholesky.solve(B);
    EXPECT_LT((A * X - B).cwiseAbs().maxCoeff(), 1e-12) << shift;
  }
  Sparse A = L;
  A.diagonal().array() += 1.0;
  SparseCholesky once("test");
  once.compute(A);
  EXPECT_LT((A * once.solve(B) - B).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_THROW(once.solve(MatrixXd::Ones(n + 1, 1)), SolverError);
}

TEST(Laplacian, SparseCholeskyReportsAFailedFactorisation) {
  Sparse zero_pivot(2, 2);  // [[0, 1], [1, 0]]: the first pivot is zero
  zero_pivot.insert(0, 0) = 0.0;
  zero_pivot.insert(0, 1) = 1.0;
  zero_pivot.insert(1, 0) = 1.0;
  zero_pivot.insert(1, 1) = 0.0;
  SparseCholesky cholesky("zero pivot");
  EXPECT_THROW(cholesky.compute(zero_pivot), SolverError);
  EXPECT_THROW(cholesky.solve(MatrixXd::Ones(2, 1)), SolverError);  // nothing factorised
  SparseCholesky fresh("fresh");
  EXPECT_THROW(fresh.solve(MatrixXd::Ones(2, 1)), SolverError);
}

TEST(Laplacian, HarmonicFixedSolveReproducesLinearFunctionsOnAGrid) {
  for (bool quads : {true, false}) {
    const Mesh grid = test::make_grid(6, 5, quads);
    const Sparse L = uniform_laplacian(face_side_neighbours(grid.F, grid.V.rows()));
    const Eigen::VectorXi fixed = grid_border(grid);
    const FixedSolve harmonic = FixedSolve::quadratic(L, fixed, "harmonic");
    const MatrixXd truth = linear_values(grid);
    MatrixXd given = truth;
    for (Index v = 0; v < given.rows(); ++v)
      if (!fixed(v)) given.row(v).setConstant(std::numeric_limits<double>::quiet_NaN());
    const MatrixXd X = harmonic.solve(given);  // the free rows of `given` are ignored
    ASSERT_EQ(X.rows(), static_cast<Index>(harmonic.free_rows().size()));
    ASSERT_EQ(X.rows(), (fixed.array() == 0).count());
    for (std::size_t i = 0; i < harmonic.free_rows().size(); ++i)
      EXPECT_LT((X.row(static_cast<Index>(i)) - truth.row(harmonic.free_rows()[i])).norm(), 1e-12);
    // The factorisation is reused for other fixed values: constants stay constant.
    const MatrixXd ones = harmonic.solve(MatrixXd::Ones(grid.V.rows(), 1));
    EXPECT_LT((ones.array() - 1.0).abs().maxCoeff(), 1e-12);
  }
}

TEST(Laplacian, LeastSquaresFixedSolveMatchesTheNormalEquations) {
  // A small energy: M 7 by 5, rows weighted, columns 1 and 3 fixed.
  MatrixXd dense(7, 5);
  dense << 1, -1, 0, 0, 0,  //
      0, 2, -1, 0, 0,       //
      0, 0, 1, -1, 0.5,     //
      0.3, 0, 0, 1, -1,     //
      1, 0, 1, 0, 0,        //
      0, 0, 0, 0, 2,        //
      0, 1, 0, 1, 1;
  const Sparse M = dense.sparseView();
  Eigen::VectorXd w(7);
  w << 1, 2, 0.5, 3, 1, 0.25, 0;
  Eigen::VectorXi fixed(5);
  fixed << 0, 1, 0, 1, 0;
  MatrixXd X(5, 2);
  X << 9, 9, 1.5, -2, 9, 9, 0.25, 4, 9, 9;
  const int free[3] = {0, 2, 4}, known[2] = {1, 3};
  MatrixXd Mf(7, 3), Mk(7, 2), Xk(2, 2);
  for (int c = 0; c < 3; ++c) Mf.col(c) = dense.col(free[c]);
  for (int c = 0; c < 2; ++c) {
    Mk.col(c) = dense.col(known[c]);
    Xk.row(c) = X.row(known[c]);
  }
  for (double mu : {0.0, 0.1}) {
    for (bool weighted : {false, true}) {
      const Eigen::VectorXd weights = weighted ? w : Eigen::VectorXd::Ones(7);
      const MatrixXd A = Mf.transpose() * weights.asDiagonal() * Mf + mu * MatrixXd::Identity(3, 3);
      const MatrixXd expected =
          A.ldlt().solve(-(Mf.transpose() * weights.asDiagonal() * (Mk * Xk)));
      const FixedSolve solve = FixedSolve::least_squares(M, weighted ? w : Eigen::VectorXd(), fixed,
                                                         mu, "least squares");
      EXPECT_EQ(solve.free_rows(), (std::vector<Index>{0, 2, 4}));
      EXPECT_LT((solve.solve(X) - expected).cwiseAbs().maxCoeff(), 1e-12)
          << "mu " << mu << " weighted " << weighted;
    }
  }
}

TEST(Laplacian, BiLaplacianFixedSolveKeepsALinearFieldAndRegularisationShrinksIt) {
  const Mesh grid = test::make_grid(6, 6, true);
  const Sparse L = uniform_laplacian(face_side_neighbours(grid.F, grid.V.rows()));
  const Eigen::VectorXi fixed = grid_border(grid);
  // The energy's rows: the Laplacian at every free vertex.
  std::vector<Eigen::Triplet<double>> rows;
  Index r = 0;
  for (Index v = 0; v < L.rows(); ++v) {
    if (fixed(v)) continue;
    for (Index j = 0; j < L.cols(); ++j)
      if (L.coeff(v, j) != 0.0) rows.emplace_back(r, j, L.coeff(v, j));
    ++r;
  }
  Sparse M(r, L.cols());
  M.setFromTriplets(rows.begin(), rows.end());
  const MatrixXd truth = linear_values(grid);
  const FixedSolve plain = FixedSolve::least_squares(M, {}, fixed, 0.0, "bi-Laplacian");
  const MatrixXd X = plain.solve(truth);
  for (std::size_t i = 0; i < plain.free_rows().size(); ++i)
    EXPECT_LT((X.row(static_cast<Index>(i)) - truth.row(plain.free_rows()[i])).norm(), 1e-10);
  const FixedSolve pulled = FixedSolve::least_squares(M, {}, fixed, 1.0, "bi-Laplacian");
  EXPECT_LT(pulled.solve(truth).norm(), X.norm());
}

TEST(Laplacian, FixedSolveRejectsBadInputAndReportsASingularSystem) {
  const Mesh grid = test::make_grid(2, 2, true);
  const Sparse L = uniform_laplacian(face_side_neighbours(grid.F, grid.V.rows()));
  const Index n = L.rows();
  EXPECT_THROW(FixedSolve::quadratic(L, Eigen::VectorXi::Zero(n - 1), "q"), InvalidInput);
  Eigen::VectorXi two = Eigen::VectorXi::Zero(n);
  two(0) = 2;
  EXPECT_THROW(FixedSolve::quadratic(L, two, "q"), InvalidInput);
  EXPECT_THROW(FixedSolve::quadratic(L, Eigen::VectorXi::Ones(n), "q"), InvalidInput);
  EXPECT_THROW(FixedSolve::quadratic(Sparse(3, 4), Eigen::VectorXi::Zero(4), "q"), InvalidInput);
  EXPECT_THROW(
      FixedSolve::least_squares(L, Eigen::VectorXd::Ones(n + 1), grid_border(grid), 0, "l"),
      InvalidInput);
  EXPECT_THROW(FixedSolve::least_squares(L, -Eigen::VectorXd::Ones(n), grid_border(grid), 0, "l"),
               InvalidInput);
  EXPECT_THROW(FixedSolve::least_squares(L, {}, grid_border(grid), -1.0, "l"), InvalidInput);

  const FixedSolve harmonic = FixedSolve::quadratic(L, grid_border(grid), "q");
  EXPECT_THROW(harmonic.solve(MatrixXd::Zero(n + 1, 1)), InvalidInput);
  MatrixXd nan = MatrixXd::Zero(n, 1);
  nan(1) = std::numeric_limits<double>::quiet_NaN();  // fixed, a neighbour of the free centre
  EXPECT_THROW(harmonic.solve(nan), InvalidInput);

  // Two separate edges, one vertex fixed: the second edge's free block is singular.
  const VertexRings rings = {{1}, {0}, {3}, {2}};
  Eigen::VectorXi fixed(4);
  fixed << 1, 0, 0, 0;
  EXPECT_THROW(FixedSolve::quadratic(uniform_laplacian(rings), fixed, "separate"), SolverError);
}
