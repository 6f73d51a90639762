#include "head_recon/laplacian.h"

#include <cmath>
#include <cstddef>
#include <sstream>
#include <utility>

#include "head_recon/exceptions.h"

namespace head_recon {

namespace {

using Eigen::Index;
using Sparse = Eigen::SparseMatrix<double>;
using Triplets = std::vector<Eigen::Triplet<double>>;

std::string number(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

}  // namespace

Sparse uniform_laplacian(const VertexRings& rings) {
  const Index n = static_cast<Index>(rings.size());
  std::size_t entries = rings.size();
  for (const auto& ring : rings) entries += ring.size();
  Triplets triplets;
  triplets.reserve(entries);
  for (Index v = 0; v < n; ++v) {
    const auto& ring = rings[static_cast<std::size_t>(v)];
    triplets.emplace_back(v, v, static_cast<double>(ring.size()));
    for (const Index u : ring) {
      if (u < 0 || u >= n)
        throw InvalidInput("uniform_laplacian: vertex " + std::to_string(v) + " has neighbour " +
                           std::to_string(u) + ", outside 0.." + std::to_string(n - 1));
      triplets.emplace_back(v, u, -1.0);
    }
  }
  Sparse L(n, n);
  L.setFromTriplets(triplets.begin(), triplets.end());
  return L;
}

SparseCholesky::SparseCholesky(std::string what)
    : what_(std::move(what)),
      ldlt_(std::make_unique<Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>>>()) {}

void SparseCholesky::compute(const Sparse& A) {
  analyze_pattern(A);
  factorize(A);
}

void SparseCholesky::analyze_pattern(const Sparse& A) {
  factorised_ = false;
  ldlt_->analyzePattern(A);
}

void SparseCholesky::factorize(const Sparse& A) {
  factorised_ = false;
  ldlt_->factorize(A);
  if (ldlt_->info() != Eigen::Success)
    throw SolverError(what_ +
                      ": the sparse factorisation failed (the system is not positive "
                      "definite)");
  factorised_ = true;
}

Eigen::MatrixXd SparseCholesky::solve(const Eigen::MatrixXd& B) const {
  if (!factorised_) throw SolverError(what_ + ": solve before a successful factorisation");
  if (B.rows() != ldlt_->rows())
    throw SolverError(what_ + ": the right-hand side has " + std::to_string(B.rows()) +
                      " rows for a system of " + std::to_string(ldlt_->rows()));
  Eigen::MatrixXd X = ldlt_->solve(B);
  if (ldlt_->info() != Eigen::Success || !X.allFinite())
    throw SolverError(what_ + ": the sparse solve failed");
  return X;
}

namespace {

// The free rows of `fixed` (ascending) and every row's index among them (-1 if fixed).
std::vector<Index> free_rows_of(const Eigen::VectorXi& fixed, Index n, const std::string& what,
                                std::vector<Index>& local) {
  if (fixed.size() != n)
    throw InvalidInput(what + ": fixed has " + std::to_string(fixed.size()) + " entries for " +
                       std::to_string(n) + " rows");
  std::vector<Index> free;
  local.assign(static_cast<std::size_t>(n), -1);
  for (Index v = 0; v < n; ++v) {
    if (fixed(v) != 0 && fixed(v) != 1)
      throw InvalidInput(what + ": fixed(" + std::to_string(v) + ") is " +
                         std::to_string(fixed(v)) + "; use 1 (held) or 0 (free)");
    if (fixed(v) == 0) {
      local[static_cast<std::size_t>(v)] = static_cast<Index>(free.size());
      free.push_back(v);
    }
  }
  if (free.empty()) throw InvalidInput(what + ": every row is fixed; nothing to solve for");
  return free;
}

}  // namespace

FixedSolve FixedSolve::quadratic(const Sparse& Q, const Eigen::VectorXi& fixed, std::string what) {
  if (Q.rows() != Q.cols())
    throw InvalidInput(what + ": Q must be square, got " + std::to_string(Q.rows()) + " by " +
                       std::to_string(Q.cols()));
  FixedSolve solve(std::move(what));
  std::vector<Index> local;
  solve.free_ = free_rows_of(fixed, Q.cols(), solve.what_, local);
  const Index n_free = static_cast<Index>(solve.free_.size());
  Triplets ff, fk;
  for (Index j = 0; j < Q.outerSize(); ++j)
    for (Sparse::InnerIterator it(Q, j); it; ++it) {
      const Index i = local[static_cast<std::size_t>(it.row())];
      if (i < 0) continue;
      const Index c = local[static_cast<std::size_t>(j)];
      if (c >= 0)
        ff.emplace_back(i, c, it.value());
      else
        fk.emplace_back(i, j, it.value());
    }
  Sparse Qff(n_free, n_free);
  Qff.setFromTriplets(ff.begin(), ff.end());
  solve.known_.resize(n_free, Q.cols());
  solve.known_.setFromTriplets(fk.begin(), fk.end());
  solve.cholesky_.compute(Qff);
  return solve;
}

FixedSolve FixedSolve::least_squares(const Sparse& M, const Eigen::VectorXd& weights,
                                     const Eigen::VectorXi& fixed, double regularisation,
                                     std::string what) {
  FixedSolve solve(std::move(what));
  if (weights.size() != 0 && weights.size() != M.rows())
    throw InvalidInput(solve.what_ + ": weights has " + std::to_string(weights.size()) +
                       " entries for " + std::to_string(M.rows()) + " rows of M");
  if (weights.size() != 0 && !(weights.array() >= 0.0).all())
    throw InvalidInput(solve.what_ + ": weights must be >= 0 (and not NaN)");
  if (!weights.allFinite()) throw InvalidInput(solve.what_ + ": weights hold Inf");
  if (!(regularisation >= 0) || !std::isfinite(regularisation))
    throw InvalidInput(solve.what_ + ": the regularisation must be >= 0 and finite, got " +
                       number(regularisation));
  std::vector<Index> local;
  solve.free_ = free_rows_of(fixed, M.cols(), solve.what_, local);
  solve.least_squares_ = true;
  solve.weighted_ = weights.size() != 0;
  const Index n_free = static_cast<Index>(solve.free_.size());
  Triplets f, k;
  for (Index j = 0; j < M.outerSize(); ++j) {
    const Index c = local[static_cast<std::size_t>(j)];
    for (Sparse::InnerIterator it(M, j); it; ++it) {
      if (c >= 0)
        f.emplace_back(it.row(), c, it.value());
      else
        k.emplace_back(it.row(), j, it.value());
    }
  }
  Sparse& Mf = solve.free_columns_;
  Mf.resize(M.rows(), n_free);
  Mf.setFromTriplets(f.begin(), f.end());
  solve.known_.resize(M.rows(), M.cols());
  solve.known_.setFromTriplets(k.begin(), k.end());
  Sparse A;
  if (solve.weighted_) {
    solve.free_transpose_ = Mf.transpose() * weights.asDiagonal();
    A = solve.free_transpose_ * Mf;
  } else {
    A = Sparse(Mf.transpose() * Mf);
  }
  if (regularisation > 0) {
    Sparse identity(n_free, n_free);
    identity.setIdentity();
    A = A + regularisation * identity;
  }
  solve.cholesky_.compute(A);
  return solve;
}

Eigen::MatrixXd FixedSolve::solve(const Eigen::MatrixXd& X) const {
  if (X.rows() != known_.cols())
    throw InvalidInput(what_ + ": the values have " + std::to_string(X.rows()) + " rows for " +
                       std::to_string(known_.cols()));
  // Only the fixed rows enter (the free columns of known_ are empty), so NaN in a free row
  // is harmless; a fixed one is not.
  const Eigen::MatrixXd B = known_ * X;
  if (!B.allFinite()) throw InvalidInput(what_ + ": the fixed values hold NaN or Inf");
  if (!least_squares_) return cholesky_.solve(-B);
  if (weighted_) return cholesky_.solve(-(free_transpose_ * B));
  return cholesky_.solve(-(free_columns_.transpose() * B));
}

}  // namespace head_recon
