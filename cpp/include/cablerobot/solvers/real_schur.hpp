// Real Schur form A = U T U^T of a small dense matrix, for the CARE solvers
// (cablerobot/solvers/care.hpp): the Hamiltonian (2n x 2n) of the Schur method and the
// closed-loop matrices (n x n) of the Newton corrections.
#pragma once

#include <Eigen/Core>

namespace cablerobot {

/// Real Schur decomposition A = U T U^T (A, T, U square n x n; U orthogonal; T
/// quasi-upper-triangular with 1x1 blocks for real eigenvalues and 2x2 blocks for complex
/// pairs, each 2x2 block in LAPACK's standard form [[a, b], [c, a]] with b c < 0, marked by a
/// nonzero subdiagonal entry; exact zeros elsewhere below the diagonal), so that LAPACK's
/// reordering routines (dtrexc, dtrsen) accept T.
///
/// Method: Householder reduction to Hessenberg form, then the Francis double-shift QR
/// algorithm with the deflation test of Ahues and Tisseur and the exceptional shifts of
/// LAPACK's dlahqr, 2x2 blocks standardised by dlanv2 as they deflate. The reflectors are
/// applied by inline loops (the column updates of T and all updates of U run down contiguous
/// columns and vectorise); benchmarks/cpp/bench_schur.cpp compares it with Eigen's RealSchur
/// and LAPACK's dgees (docs/care.md). About 25 n^3 flops with U, 10 n^3 without.
/// Workspaces are kept: compute() on a matrix of the size given at construction (or of the
/// previous call) allocates nothing.
class RealSchurForm {
 public:
  explicit RealSchurForm(int size = 0);

  /// Decomposes A (square). With `compute_u` false only T (and the eigenvalues) are formed.
  /// @return false when the QR algorithm did not converge within 30 max(10, n) iterations
  ///         per deflation (T and U are then undefined): callers raise their own error.
  /// @throws std::invalid_argument A not square.
  bool compute(const Eigen::Ref<const Eigen::MatrixXd>& A, bool compute_u = true);

  /// Quasi-triangular factor T (n x n).
  const Eigen::MatrixXd& matrix_t() const { return t_; }
  /// Orthogonal factor U (n x n); valid after compute(A, true).
  const Eigen::MatrixXd& matrix_u() const { return u_; }
  /// Eigenvalues wr + i wi in the order of T's diagonal (a complex pair: positive imaginary
  /// part first).
  const Eigen::VectorXd& eigenvalues_real() const { return wr_; }
  const Eigen::VectorXd& eigenvalues_imag() const { return wi_; }
  /// T, U and the eigenvalues for in-place post-processing (LAPACK's reordering dtrsen works
  /// on them directly, saving two n x n copies per ordered Schur form); any change voids the
  /// decomposition's invariants, which are the caller's to keep.
  Eigen::MatrixXd& mutable_matrix_t() { return t_; }
  Eigen::MatrixXd& mutable_matrix_u() { return u_; }
  Eigen::VectorXd& mutable_eigenvalues_real() { return wr_; }
  Eigen::VectorXd& mutable_eigenvalues_imag() { return wi_; }

 private:
  void resize(Eigen::Index size);
  void reduce_to_hessenberg(bool compute_u);
  bool francis_qr(bool compute_u);
  void apply_rotation(Eigen::Index k, double cs, double sn, bool compute_u);

  Eigen::MatrixXd t_, u_;
  Eigen::VectorXd wr_, wi_, work_, tau_, row_;
};

}  // namespace cablerobot
