#pragma once
// Laplacians over the topology layer and the sparse symmetric solves the stages share: the
// uniform (graph) Laplacian of the vertex rings, a Cholesky factorisation reused for several
// matrices of one pattern and several right-hand sides (pmp's cholesky_solve), and a solve
// with fixed (locked) rows factorised once for any fixed values (libigl's
// min_quad_with_fixed).

#include <Eigen/Core>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "head_recon/topology.h"

namespace head_recon {

/// The uniform (graph) Laplacian L = D - A of the rings (#V by #V, #V = rings.size()):
/// L(v, v) is the size of v's ring and L(v, u) = -1 for every u in it. Symmetric positive
/// semidefinite for symmetric rings (u in v's ring exactly when v is in u's, as
/// face_side_neighbours gives). Every diagonal entry is stored, a zero one too, so
/// L.diagonal() can be added to in place. Throws InvalidInput for a neighbour outside
/// 0..#V-1.
Eigen::SparseMatrix<double> uniform_laplacian(const VertexRings& rings);

/// LDL^T factorisation (Eigen's SimplicialLDLT) of sparse symmetric positive definite
/// matrices: the pattern is analysed once, then every matrix of that pattern factorised and
/// solved for any number of right-hand sides. Movable, not copyable.
class SparseCholesky {
 public:
  /// `what` starts every error message (the caller's name, e.g. "nonrigid_fit").
  explicit SparseCholesky(std::string what);

  /// Analyses the pattern of A (n by n) and factorises A. Throws SolverError if the
  /// factorisation fails (A is not positive definite).
  void compute(const Eigen::SparseMatrix<double>& A);
  /// Analyses the pattern of A alone, for factorize.
  void analyze_pattern(const Eigen::SparseMatrix<double>& A);
  /// Factorises A, which has the pattern analyze_pattern was given. Throws SolverError if
  /// the factorisation fails.
  void factorize(const Eigen::SparseMatrix<double>& A);
  /// X with A X = B (B n by k) for the last factorised A. Throws SolverError if nothing was
  /// factorised, B has the wrong number of rows, or the solve fails or gives NaN or Inf.
  Eigen::MatrixXd solve(const Eigen::MatrixXd& B) const;

 private:
  std::string what_;
  std::unique_ptr<Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>>> ldlt_;  // not movable itself
  bool factorised_ = false;
};

/// A minimisation over the rows of X (#N by k, every column alike) with some rows fixed at
/// given values: the system of the free rows is factorised once (precomputation), then
/// solved for any values of the fixed rows. Two energies:
///  - quadratic(Q): trace(X^T Q X) for Q #N by #N symmetric, e.g. uniform_laplacian (the
///    harmonic interpolation of the fixed values): Q_ff X_f = -Q_fk X_k.
///  - least_squares(M, w, mu): sum_r w_r |(M X)_r|^2 + mu |X_f|^2 for M #R by #N, one row
///    per term (rows of a Laplacian give a bi-Laplacian energy; w empty weighs every row 1):
///    (M_f^T W M_f + mu I) X_f = -M_f^T W M_k X_k.
/// f are the free rows, k the fixed ones, and M_f, M_k the columns of M at those rows.
class FixedSolve {
 public:
  /// Precomputes the quadratic energy of Q (#N by #N) with the rows where fixed (#N, 0/1)
  /// is 1 held. Throws InvalidInput for mismatched shapes, values other than 0/1 or no free
  /// row; SolverError if Q_ff cannot be factorised. `what` starts every error message.
  static FixedSolve quadratic(const Eigen::SparseMatrix<double>& Q, const Eigen::VectorXi& fixed,
                              std::string what);
  /// Precomputes the least-squares energy of M (#R by #N) with weights (#R, >= 0, or empty
  /// for all 1) and regularisation mu >= 0 on the free rows. Throws as quadratic, and
  /// InvalidInput for negative or non-finite weights or mu.
  static FixedSolve least_squares(const Eigen::SparseMatrix<double>& M,
                                  const Eigen::VectorXd& weights, const Eigen::VectorXi& fixed,
                                  double regularisation, std::string what);

  /// The free rows of X, ascending (the rows of solve's result).
  const std::vector<Eigen::Index>& free_rows() const { return free_; }

  /// The minimiser's free rows (#free by k) for X (#N by k) holding the fixed values; the
  /// free rows of X are ignored. Throws InvalidInput if X is not #N rows or holds NaN or Inf
  /// in a fixed row the energy couples to a free one; SolverError if the solve fails or
  /// gives NaN or Inf.
  Eigen::MatrixXd solve(const Eigen::MatrixXd& X) const;

 private:
  explicit FixedSolve(std::string what) : cholesky_(what), what_(std::move(what)) {}

  SparseCholesky cholesky_;
  std::string what_;
  std::vector<Eigen::Index> free_;
  bool least_squares_ = false;
  bool weighted_ = false;
  // Quadratic: Q_fk (#free by #N, the free columns empty). Least squares: M_k (#R by #N,
  // the free columns empty) and M_f^T, or M_f^T W when weighted (#free by #R).
  Eigen::SparseMatrix<double> known_;
  Eigen::SparseMatrix<double> free_transpose_;
  Eigen::SparseMatrix<double> free_columns_;  // M_f (unweighted least squares)
};

}  // namespace head_recon
