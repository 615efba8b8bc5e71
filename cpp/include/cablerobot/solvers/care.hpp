// Continuous-time algebraic Riccati equation (CARE): the stabilising solution X of
//
//   A^T X + X A - X G X + Q = 0,   G = B R^-1 B^T,
//
// A (n x n), B (n x m), Q (n x n, symmetric positive semi-definite), R (m x m, symmetric
// positive definite). X is symmetric positive semi-definite and A - G X = A - B K is Hurwitz,
// K = R^-1 B^T X (m x n) being the LQR gain.
//
// Two ways in:
//  - solve_care(A, B, Q, R): the Schur method (Laub 1979) on the balanced Hamiltonian
//    H = [[A, -G], [-Q, -A^T]]: ordered real Schur form H U = U T with the n stable
//    eigenvalues first, X = U21 U11^-1. See docs/care.md.
//  - CareSolver: a reusable object for a sequence of nearby problems (the SDRE control loop):
//    Newton-Kleinman from the previous solution, falling back to the Schur method when the
//    warm start is not stabilising or Newton does not converge. It keeps all workspaces, so a
//    warm solve allocates nothing once the sizes are set.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <stdexcept>
#include <string>

namespace cablerobot::solvers {

/// Numerical failure of a CARE solve: no stabilising solution (Hamiltonian eigenvalues on or
/// near the imaginary axis, (A, B) not stabilisable, U11 singular) or a LAPACK failure.
class CareError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Settings of the solvers (defaults suit the SDRE loop).
struct CareOptions {
  /// Newton stops when the relative residual (see CareInfo) is at most this.
  double tolerance = 1e-12;
  /// Newton corrections allowed per warm solve before falling back to the Schur method.
  int max_iterations = 8;
  /// Newton corrections applied after a Schur solve whose residual is above the tolerance
  /// (each kept only if it lowers the residual).
  int max_refinements = 2;
  /// Symplectic diagonal balancing of the Hamiltonian before the Schur method.
  bool balance = true;
  /// Reuse the real Schur form of a previous closed-loop matrix in the Newton corrections
  /// (a lagged Jacobian, refreshed when more than two further corrections would be needed at
  /// the observed contraction) instead of factorising the new closed loop at every
  /// iteration. Same fixed point, checked by the same residual.
  bool reuse_schur = true;
  /// Start a warm solve of a sequence from the polynomial predictor through the last solutions
  /// (quadratic 3 X_k - 3 X_{k-1} + X_{k-2} once three exist, linear 2 X_k - X_{k-1} before)
  /// when its residual is smaller than that of X_k.
  bool extrapolate = true;
};

/// Why a warm solve fell back to the Schur method.
enum class CareFallback {
  none,             ///< no fallback
  not_stabilising,  ///< the warm start's closed loop A - G X0 is not Hurwitz
  not_converged,    ///< Newton did not reach the tolerance within max_iterations
  lyapunov_failed,  ///< a Lyapunov solve was singular (closed-loop eigenvalues l_i + l_j ~ 0)
};

/// Per-solve diagnostics.
struct CareInfo {
  /// ||A^T X + X A - X G X + Q||_F / (||Q||_F + 2 ||A^T X||_F + ||X G X||_F): the residual
  /// relative to the size of the terms that cancel in it (dimensionless, ~eps when exact).
  double relative_residual = 0.0;
  /// Newton corrections applied (0: Schur method alone, or warm start already converged).
  int iterations = 0;
  /// Newton corrections applied to refine a Schur solution.
  int refinements = 0;
  /// Real Schur forms of closed-loop matrices computed by Newton (n x n each).
  int closed_loop_factorizations = 0;
  /// The solve started from a previous or given solution.
  bool warm_start = false;
  /// Relative residual of the warm start (NaN for a cold solve).
  double initial_residual = 0.0;
  /// The warm start was the predictor through the last solutions (see CareOptions).
  bool predicted = false;
  /// The Schur method ran (always for a cold solve).
  bool schur_method = false;
  /// A warm solve fell back to the Schur method; fallback_reason says why.
  bool fallback = false;
  CareFallback fallback_reason = CareFallback::none;
  /// max Re(eig(A - B K)) when the solve computed it (Schur method: the stable Hamiltonian
  /// eigenvalues), NaN otherwise (Newton: stability is then certified by a Lyapunov
  /// inequality, see lyapunov_certified; CareSolver::closed_loop_abscissa() computes it).
  double closed_loop_abscissa = 0.0;
  /// Newton's result is certified stabilising by X > 0 and -(Acl^T X + X Acl) > 0.
  bool lyapunov_certified = false;
  /// Schur method: min |Re(lambda(H))| / ||H_balanced||_1 (distance of the spectrum from the
  /// imaginary axis), 1 / cond_1(U11) estimate, and ||X - X^T||_1 / ||X||_1 before
  /// symmetrisation (deviation of the computed subspace from a Lagrangian one). NaN otherwise.
  double hamiltonian_gap = 0.0;
  /// Schur method: max(d) / min(d) of the balancing D (1: none); from 1024 on, one Newton
  /// refinement runs whatever the residual. NaN otherwise.
  double balance_spread = 0.0;
  double u11_rcond = 0.0;
  double asymmetry = 0.0;
};

/// Name of a fallback reason ("none", "not_stabilising", ...).
const char* to_string(CareFallback reason);

/// The stabilising solution X (n x n) of A^T X + X A - X B R^-1 B^T X + Q = 0 by the Schur
/// method on the balanced Hamiltonian; optionally fills `info`.
/// @throws std::invalid_argument mismatched shapes, NaN/Inf entries, Q not symmetric positive
///         semi-definite, R not symmetric positive definite.
/// @throws CareError no stabilising solution (Hamiltonian eigenvalues within
///         100 (2n) eps ||H||_1 of the imaginary axis, (A, B) not stabilisable: U11 singular)
///         or a LAPACK failure.
Eigen::MatrixXd solve_care(const Eigen::Ref<const Eigen::MatrixXd>& A,
                           const Eigen::Ref<const Eigen::MatrixXd>& B,
                           const Eigen::Ref<const Eigen::MatrixXd>& Q,
                           const Eigen::Ref<const Eigen::MatrixXd>& R, CareInfo* info = nullptr,
                           const CareOptions& options = {});

/// Reusable CARE solver for sequences of nearby problems (workspaces kept; a warm solve of the
/// same sizes allocates nothing). Not thread-safe: one solver per thread.
class CareSolver {
 public:
  explicit CareSolver(const CareOptions& options = {});
  /// Pre-sizes the workspaces for n states and m inputs.
  CareSolver(int num_states, int num_inputs, const CareOptions& options = {});
  CareSolver(const CareSolver& other);
  CareSolver& operator=(const CareSolver& other);
  CareSolver(CareSolver&&) noexcept;
  CareSolver& operator=(CareSolver&&) noexcept;
  ~CareSolver();

  /// Solves, warm-started from the previous solution when there is one of the same size
  /// (Newton-Kleinman, Schur fallback), cold (Schur method) otherwise. Returns the solution
  /// (a reference to the solver's storage, valid until the next call).
  /// @throws as solve_care (the message names CareSolver::solve).
  const Eigen::MatrixXd& solve(const Eigen::Ref<const Eigen::MatrixXd>& A,
                               const Eigen::Ref<const Eigen::MatrixXd>& B,
                               const Eigen::Ref<const Eigen::MatrixXd>& Q,
                               const Eigen::Ref<const Eigen::MatrixXd>& R);
  /// Solves warm-started from X0 (n x n, symmetrised first).
  /// @throws std::invalid_argument X0 of the wrong size or not finite; otherwise as solve.
  const Eigen::MatrixXd& solve(const Eigen::Ref<const Eigen::MatrixXd>& A,
                               const Eigen::Ref<const Eigen::MatrixXd>& B,
                               const Eigen::Ref<const Eigen::MatrixXd>& Q,
                               const Eigen::Ref<const Eigen::MatrixXd>& R,
                               const Eigen::Ref<const Eigen::MatrixXd>& X0);
  /// Solves by the Schur method, ignoring any previous solution.
  const Eigen::MatrixXd& solve_cold(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                    const Eigen::Ref<const Eigen::MatrixXd>& B,
                                    const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                    const Eigen::Ref<const Eigen::MatrixXd>& R);

  /// Last solution X (n x n); empty before the first successful solve.
  const Eigen::MatrixXd& solution() const;
  /// Gain K = R^-1 B^T X (m x n) of the last solution.
  const Eigen::MatrixXd& gain() const;
  /// Diagnostics of the last solve.
  const CareInfo& info() const;
  bool has_solution() const;
  /// max Re(eig(A - B K)) of the last solve's problem and solution (an n x n eigenvalue
  /// computation; negative means the closed loop is Hurwitz).
  /// @throws std::logic_error before a successful solve; CareError if LAPACK fails.
  double closed_loop_abscissa();
  /// Forgets the previous solution (the next solve is cold).
  void reset();
  const CareOptions& options() const;
  void set_options(const CareOptions& options);

 private:
  friend Eigen::MatrixXd solve_care(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                    const Eigen::Ref<const Eigen::MatrixXd>& B,
                                    const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                    const Eigen::Ref<const Eigen::MatrixXd>& R, CareInfo* info,
                                    const CareOptions& options);
  struct Workspace;
  std::unique_ptr<Workspace> ws_;
};

}  // namespace cablerobot::solvers
