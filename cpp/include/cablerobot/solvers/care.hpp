// Continuous-time algebraic Riccati equation (CARE): the stabilising solution X of
//
//   A^T X + X A - X G X + Q = 0,   G = B R^-1 B^T,
//
// A (n x n), B (n x m), Q (n x n, symmetric, definite or not), R (m x m, symmetric positive
// definite). A - G X = A - B K is Hurwitz, K = R^-1 B^T X (m x n) being the LQR gain. The
// stabilising solution exists exactly when the Hamiltonian has no eigenvalue on the imaginary
// axis and (A, B) is stabilisable; it is then unique and symmetric (positive semi-definite
// when Q is).
//
// Ways in:
//  - solve_care(A, B, Q, R): the Schur method (Laub 1979) on the balanced Hamiltonian
//    H = [[A, -G], [-Q, -A^T]]: ordered real Schur form H U = U T with the n stable
//    eigenvalues first, X = U21 U11^-1. See docs/care.md.
//  - solve_generalized_care(A, B, Q, R, E, S): the generalised CARE with E (non-singular) and
//    a cross term S, reduced to the standard one (docs/care.md).
//  - CareSolver: a reusable object for a sequence of nearby problems (the SDRE control loop):
//    Newton-Kleinman from the previous solution, falling back to the Schur method when the
//    warm start is not stabilising or Newton does not converge. It keeps all workspaces, so a
//    warm solve allocates nothing once the sizes are set.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <stdexcept>
#include <string>

namespace cablerobot {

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
  /// After every solve, estimate the condition number and a forward error bound of X
  /// (CareInfo::condition_estimate, forward_error_bound; about the cost of one more cold
  /// solve at n = 24) and apply one Newton refinement step, kept when it lowers the residual.
  bool estimate_accuracy = false;
  /// CareInfo::accuracy_limited is set when the forward error bound exceeds this.
  double accuracy_threshold = 1e-8;
  /// Bounded worst case for a real-time loop: a warm solve of a sequence that would fall back
  /// to the Schur method keeps the previous solution and gain instead (CareInfo::kept_previous;
  /// its residual for the new problem is reported), so that its cost is bounded by
  /// max_iterations Newton corrections. Never twice in a row: after a kept step the next
  /// failure runs the Schur method.
  bool keep_previous_on_failure = false;

  /// Calls f(name, member pointer, doc) for every field, in declaration order: the one list
  /// of the fields that the bindings (attributes, keyword arguments, pickling, repr) use.
  template <class F>
  static void for_each_field(F&& f) {
    f("tolerance", &CareOptions::tolerance, "Newton stops at this relative residual.");
    f("max_iterations", &CareOptions::max_iterations,
      "Newton corrections per warm solve before the Schur fallback.");
    f("max_refinements", &CareOptions::max_refinements,
      "Newton corrections refining a Schur solution above the tolerance.");
    f("balance", &CareOptions::balance, "Symplectic balancing of the Hamiltonian.");
    f("reuse_schur", &CareOptions::reuse_schur,
      "Lagged closed-loop Schur forms in the Newton corrections.");
    f("extrapolate", &CareOptions::extrapolate, "Polynomial predictor along a sequence.");
    f("estimate_accuracy", &CareOptions::estimate_accuracy,
      "Estimate the condition and a forward error bound; one refinement step.");
    f("accuracy_threshold", &CareOptions::accuracy_threshold,
      "Forward error bound above which accuracy_limited is set.");
    f("keep_previous_on_failure", &CareOptions::keep_previous_on_failure,
      "A failed warm step keeps the previous solution and gain instead of the Schur method.");
  }
};

/// Why a warm solve fell back to the Schur method.
enum class CareFallback {
  kNone,            ///< no fallback
  kNotStabilising,  ///< the warm start's closed loop A - G X0 is not Hurwitz
  kNotConverged,    ///< Newton did not reach the tolerance within max_iterations
  kLyapunovFailed,  ///< a Lyapunov solve was singular (closed-loop eigenvalues l_i + l_j ~ 0)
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
  /// The warm start was the predictor through the last solutions (see CareOptions).
  bool predicted = false;
  /// Relative residual of the warm start (NaN for a cold solve).
  double initial_residual = 0.0;
  /// The Schur method ran (always for a cold solve).
  bool schur_method = false;
  /// A warm solve fell back to the Schur method; fallback_reason says why.
  bool fallback = false;
  CareFallback fallback_reason = CareFallback::kNone;
  /// max Re(eig(A - B K)) when the solve computed it (Schur method: the stable Hamiltonian
  /// eigenvalues), NaN otherwise (Newton: stability is then certified by a Lyapunov
  /// inequality, see lyapunov_certified; CareSolver::closed_loop_abscissa() computes it).
  double closed_loop_abscissa = 0.0;
  /// Newton's result is certified stabilising by X > 0 and -(Acl^T X + X Acl) > 0.
  bool lyapunov_certified = false;
  /// Schur method: min |Re(lambda(H))| / ||H_balanced||_1 (distance of the spectrum from the
  /// imaginary axis), 1 / cond_1(U11) estimate, ||X - X^T||_1 / ||X||_1 before
  /// symmetrisation (deviation of the computed subspace from a Lagrangian one) and
  /// max(d) / min(d) of the balancing D (1: none; from 1024 on, one Newton refinement runs
  /// whatever the residual). NaN otherwise.
  double hamiltonian_gap = 0.0;
  double u11_rcond = 0.0;
  double asymmetry = 0.0;
  double balance_spread = 0.0;
  /// With CareOptions::estimate_accuracy (NaN otherwise): the relative condition number of X,
  /// ||Omega^-1|| (||Q|| + 2 ||A|| ||X|| + ||G|| ||X||^2) / ||X|| (Byers' bound; Omega the
  /// closed-loop Lyapunov operator on symmetric matrices, its norm estimated as LAPACK's
  /// dlacn2 does), and the first-order forward error bound max|X - X_exact| / max|X| from
  /// the computed residual and a bound of its rounding (as LAPACK's dgerfs and SLICOT's
  /// SB02QD); accuracy_limited: forward_error_bound > CareOptions::accuracy_threshold.
  double condition_estimate = 0.0;
  double forward_error_bound = 0.0;
  bool accuracy_limited = false;
  /// With CareOptions::keep_previous_on_failure: the warm solve failed (fallback,
  /// fallback_reason) and the previous solution and gain were kept (relative_residual is the
  /// kept solution's for the new problem).
  bool kept_previous = false;

  /// Calls f(name, member pointer, doc) for every field (see CareOptions::for_each_field).
  template <class F>
  static void for_each_field(F&& f) {
    f("relative_residual", &CareInfo::relative_residual,
      "||Res||_F / (||Q||_F + 2 ||A^T X||_F + ||X G X||_F).");
    f("iterations", &CareInfo::iterations, "Newton corrections of the warm solve.");
    f("refinements", &CareInfo::refinements, "Newton corrections refining a Schur solution.");
    f("closed_loop_factorizations", &CareInfo::closed_loop_factorizations,
      "n x n closed-loop Schur forms computed.");
    f("warm_start", &CareInfo::warm_start, "The solve started from a previous or given X.");
    f("predicted", &CareInfo::predicted, "The start was the predictor along the sequence.");
    f("initial_residual", &CareInfo::initial_residual, "Relative residual of the warm start.");
    f("schur_method", &CareInfo::schur_method, "The Schur method ran.");
    f("fallback", &CareInfo::fallback, "A warm solve fell back to the Schur method.");
    f("fallback_reason", &CareInfo::fallback_reason, "Why it fell back.");
    f("closed_loop_abscissa", &CareInfo::closed_loop_abscissa,
      "max Re eig(A - B K) when computed, NaN otherwise.");
    f("lyapunov_certified", &CareInfo::lyapunov_certified,
      "Newton's X certified stabilising by the Lyapunov inequality.");
    f("hamiltonian_gap", &CareInfo::hamiltonian_gap, "min |Re eig(H)| / ||H||_1 (Schur method).");
    f("u11_rcond", &CareInfo::u11_rcond, "1 / cond_1(U11) (Schur method).");
    f("asymmetry", &CareInfo::asymmetry, "||Y - Y^T||_1 / ||Y||_1 (Schur method).");
    f("balance_spread", &CareInfo::balance_spread, "max d / min d of the balancing.");
    f("condition_estimate", &CareInfo::condition_estimate,
      "Relative condition number of X (estimate_accuracy), NaN otherwise.");
    f("forward_error_bound", &CareInfo::forward_error_bound,
      "Bound of max|X - X_exact| / max|X| (estimate_accuracy), NaN otherwise.");
    f("accuracy_limited", &CareInfo::accuracy_limited,
      "forward_error_bound > accuracy_threshold: the problem's conditioning limits accuracy.");
    f("kept_previous", &CareInfo::kept_previous,
      "A failed warm step kept the previous solution and gain (keep_previous_on_failure).");
  }
};

/// Name of a fallback reason ("none", "not_stabilising", "not_converged", "lyapunov_failed").
const char* to_string(CareFallback reason);

/// The stabilising solution X (n x n) of A^T X + X A - X B R^-1 B^T X + Q = 0 by the Schur
/// method on the balanced Hamiltonian; optionally fills `info`.
/// @throws std::invalid_argument mismatched shapes, NaN/Inf entries, Q not symmetric, R not
///         symmetric positive definite.
/// @throws CareError no stabilising solution (Hamiltonian eigenvalues within
///         100 (2n) eps ||H||_1 of the imaginary axis, (A, B) not stabilisable: U11 singular)
///         or a LAPACK failure.
Eigen::MatrixXd solve_care(const Eigen::Ref<const Eigen::MatrixXd>& A,
                           const Eigen::Ref<const Eigen::MatrixXd>& B,
                           const Eigen::Ref<const Eigen::MatrixXd>& Q,
                           const Eigen::Ref<const Eigen::MatrixXd>& R, CareInfo* info = nullptr,
                           const CareOptions& options = {});

/// The stabilising solution X of the generalised CARE
///   A^T X E + E^T X A - (E^T X B + S) R^-1 (B^T X E + S^T) + Q = 0
/// with the pencil (A - B K, E) stable, K = R^-1 (B^T X E + S^T), as SciPy's
/// solve_continuous_are(a, b, q, r, e, s). E (n x n, non-singular) or S (n x m) may be empty
/// (0 x 0): E = I, S = 0. Reduced to the standard CARE of (E^-1 (A - B R^-1 S^T), E^-1 B,
/// Q - S R^-1 S^T) for E^T X E. info->relative_residual is that of the generalised equation
/// (terms ||Q||_F + 2 ||A^T X E||_F + ||(E^T X B + S) R^-1 (B^T X E + S^T)||_F); the forward
/// error bound (if estimated) is that of E^T X E times cond_1(E)^2.
/// @throws std::invalid_argument as solve_care, E or S of the wrong shape or not finite,
///         E singular (reciprocal condition number <= n eps).
/// @throws CareError as solve_care.
Eigen::MatrixXd solve_generalized_care(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                       const Eigen::Ref<const Eigen::MatrixXd>& B,
                                       const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                       const Eigen::Ref<const Eigen::MatrixXd>& R,
                                       const Eigen::Ref<const Eigen::MatrixXd>& E,
                                       const Eigen::Ref<const Eigen::MatrixXd>& S,
                                       CareInfo* info = nullptr, const CareOptions& options = {});

/// Reusable CARE solver for sequences of nearby problems (workspaces kept; a warm solve of the
/// same sizes allocates nothing). Not thread-safe: one solver per thread (the Python binding
/// serialises calls on one solver with a mutex).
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
  friend class CareSolverAccess;  // solve_care and solve_generalized_care reuse the workspace
  struct Workspace;
  std::unique_ptr<Workspace> ws_;
};

}  // namespace cablerobot
