// The steps of the CARE solvers, each a function with explicit inputs and outputs (one file per
// step, OSQP-style), composed by care.cpp into the cold (Schur) and warm (Newton) solves.
// Internal to the solvers layer. Method and choices: docs/care.md.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

#include "cablerobot/base/format.hpp"
#include "cablerobot/solvers/care.hpp"
#include "cablerobot/solvers/real_schur.hpp"
#include "lapack.hpp"

namespace cablerobot::care_steps {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using ConstRef = Eigen::Ref<const Eigen::MatrixXd>;

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// ---- Small helpers (care_util.cpp) ---------------------------------------------------------
std::string shape(const ConstRef& M);
// Numbers in messages: cablerobot::format_number (base/format.hpp), as in every layer.
/// ||M||_1 (largest column sum of |m_ij|).
double norm1(const ConstRef& M);
/// ||M - M^T||_1.
double asymmetry_norm1(const ConstRef& M);
/// M = L L^T in place (lower triangle); false when a pivot is not positive.
bool cholesky_lower_in_place(MatrixXd& M);
/// Copies the lower triangle onto the upper one.
void mirror_lower(MatrixXd& M);
/// @throws std::invalid_argument naming the matrix and the first non-finite entry.
void check_finite(const char* fn, const char* name, const ConstRef& M);
/// @throws std::invalid_argument when ||M - M^T||_1 > 100 eps ||M||_1.
void check_symmetric(const char* fn, const char* name, const ConstRef& M);
/// Smallest eigenvalue of a symmetric matrix (error messages only: allocates).
double smallest_eigenvalue(const MatrixXd& symmetric);

// ---- 1. The problem (care_problem.cpp) -----------------------------------------------------
/// The validated problem: Q, R symmetrised, R = L L^T (Cholesky), Bhat = B L^-T (so that
/// G = Bhat Bhat^T, X G X = W W^T with W = X Bhat, K = L^-T W^T).
struct Problem {
  int n = 0, m = 0;
  MatrixXd A, B, Q, R, L, Bhat;
  double q_norm = 0.0;    // ||Q||_F
  double r_spread = 1.0;  // (max l_ii / min l_ii)^2 <= cond_2(R)
  void resize(int states, int inputs);
};

/// Q and R as last validated, so that a sequence with fixed weights skips their O(n^3) checks.
struct ValidatedWeights {
  MatrixXd Q_input, R_input;
  bool q_valid = false, r_valid = false;
};

/// @throws std::invalid_argument A not square and non-empty, B, Q, R of the wrong shapes.
void check_shapes(const char* fn, const ConstRef& A, const ConstRef& B, const ConstRef& Q,
                  const ConstRef& R);

/// Checks finiteness, symmetry of Q and R, R positive definite (validation skipped for weights
/// equal to `cache`'s) and sets `problem` (sized by the caller to A's and B's sizes).
void set_problem(const char* fn, const ConstRef& A, const ConstRef& B, const ConstRef& Q,
                 const ConstRef& R, ValidatedWeights& cache, Problem& problem);

// ---- 2. Residual and gain (care_residual.cpp) ----------------------------------------------
/// The terms of the residual of X: W = X Bhat, P = X A, XGX = W W^T,
/// Res = P + P^T - XGX + Q.
struct Residual {
  MatrixXd W, P, XGX, Res;
  void resize(int n, int m);
};

/// Evaluates the residual terms of X (symmetric) into `out`; returns the relative residual
/// ||Res||_F / (||Q||_F + 2 ||P||_F + ||XGX||_F).
double evaluate_residual(const Problem& problem, const MatrixXd& X, Residual& out);

/// The residual with X B R^-1 B^T X formed in extended precision (long double) into Res;
/// returns the relative residual. For an ill-conditioned R, whose Cholesky factor in double
/// precision carries cond(R) eps into G (cold path only: allocates).
double evaluate_residual_extended(const Problem& problem, const MatrixXd& X, MatrixXd& Res);

/// K = R^-1 B^T X = L^-T W^T (m x n), through Kt (n x m) scratch.
void compute_gain(const Problem& problem, const MatrixXd& W, MatrixXd& Kt, MatrixXd& K);

// ---- 3. Symplectic balancing (care_balance.cpp) --------------------------------------------
/// Balances the Hamiltonian [[Ab, -Gb], [-Qb, -Ab^T]] in place by T = diag(D, D^-1),
/// D = diag(d), every d_i a power of 2; returns d.
void balance_hamiltonian(MatrixXd& Ab, MatrixXd& Qb, MatrixXd& Gb, VectorXd& d);

// ---- 4. The Schur method (care_schur_method.cpp) -------------------------------------------
struct SchurMethodWorkspace {
  MatrixXd G, Ab, Qb, Gb, H, LU, Y;  // T, U, eigenvalues: in `schur` (reordered in place)
  VectorXd d, work, work_con;
  std::vector<lapack::Logical> select;
  std::vector<int> ipiv, iwork;
  RealSchurForm schur;
  void resize(int n);
};

/// X = U21 U11^-1 from the ordered real Schur form of the (balanced) Hamiltonian, symmetrised
/// and unbalanced. Sets info's schur_method, hamiltonian_gap, u11_rcond, asymmetry,
/// balance_spread and closed_loop_abscissa.
/// @throws CareError no stabilising solution, QR or LAPACK failure.
void schur_method(const char* fn, const Problem& problem, bool balance, SchurMethodWorkspace& ws,
                  MatrixXd& X, CareInfo& info);

/// One Newton correction of the Schur solution X (residual `Res`) without a closed-loop Schur
/// form: the ordered Hamiltonian Schur form left in `ws` by schur_method gives
/// A - G X = V T11 V^-1 with V = D U11 (D the balancing), so Acl^T Delta + Delta Acl = -Res
/// becomes T11^T Y + Y T11 = -V^T Res V, Delta = V^-T Y V^-1, with the LU of U11 that
/// schur_method kept (docs/care.md). Adds Delta (symmetrised) to X. False when the Lyapunov
/// equation is singular to working precision, LAPACK fails or Delta is not finite (X is then
/// undefined). `C`, `Tmp` (n x n) are scratch.
bool hamiltonian_basis_correction(const Problem& problem, SchurMethodWorkspace& ws,
                                  const MatrixXd& Res, MatrixXd& X, MatrixXd& C, MatrixXd& Tmp);

// ---- 5. Newton-Kleinman (care_newton.cpp) --------------------------------------------------
/// The real Schur form Acl = Z T Z^T of a closed-loop matrix (possibly of an earlier iterate:
/// a lagged Jacobian).
struct ClosedLoopSchur {
  MatrixXd T, Z;
  RealSchurForm schur;
  bool valid = false;
  void resize(int n);
};

/// Scratch of the Newton steps (n x n each).
struct NewtonScratch {
  MatrixXd Acl, C, Tmp, Chol, X_previous;
  void resize(int n);
};

/// The Schur form of Acl = A - Bhat W^T into `out`; returns whether Acl is Hurwitz.
/// @throws CareError QR did not converge.
bool factorize_closed_loop(const char* fn, const Problem& problem, const MatrixXd& W,
                           ClosedLoopSchur& out, NewtonScratch& scratch);

/// One correction X += D, Acl^T D + D Acl = -Res with Acl = Z T Z^T. False when the Lyapunov
/// equation is singular to working precision or D is not finite (X is then undefined).
bool newton_correction(const ClosedLoopSchur& schur, const MatrixXd& Res, MatrixXd& X,
                       NewtonScratch& scratch);

/// Lyapunov certificate that A - G X is Hurwitz: X > 0 and -(Acl^T X + X Acl) > 0, from the
/// current residual terms.
bool certify_stabilising(const MatrixXd& X, const Residual& terms, MatrixXd& chol);

/// max Re eig(A - Bhat W^T) (in `schur`'s storage, without U).
double closed_loop_abscissa(const char* fn, const Problem& problem, const MatrixXd& W,
                            RealSchurForm& schur, NewtonScratch& scratch);

/// The Newton state of one solve: the iterate and its residual terms.
struct NewtonState {
  MatrixXd& X;
  Residual& terms;
  ClosedLoopSchur& schur;
  NewtonScratch& scratch;
};

/// Newton-Kleinman from state.X (residual `residual`, terms evaluated), with lagged Schur forms.
/// Updates info (iterations, closed_loop_factorizations, relative_residual,
/// lyapunov_certified, closed_loop_abscissa). Returns kNone when converged and stabilising.
CareFallback newton_iterate(const char* fn, const Problem& problem, const CareOptions& options,
                            double residual, NewtonState state, CareInfo& info);

/// Up to `max_steps` Newton corrections of a Schur solution while its residual is above the
/// tolerance (or the first regardless, `force_first`), each kept only if it lowers the
/// residual (the forced one: if its residual is below `first_acceptance`). Leaves state.schur
/// the closed-loop Schur form of the last iterate a correction started from. Updates
/// info.refinements, closed_loop_factorizations and relative_residual (which must hold the
/// residual of state.X, whose terms are in state.terms, on entry).
void refine(const char* fn, const Problem& problem, const CareOptions& options, int max_steps,
            bool force_first, double first_acceptance, NewtonState state, CareInfo& info);

// ---- 6. Accuracy: condition and forward error (care_accuracy.cpp) --------------------------
struct AccuracyWorkspace {
  MatrixXd S;        // P T^T P (P the reversal): the adjoint's equation in the kernel's form
  MatrixXd M, Work;  // n x n
  VectorXd v, x, weights;
  std::vector<int> isgn;
  void resize(int n);
};

/// Sets info.condition_estimate, forward_error_bound, accuracy_limited for X with residual
/// terms `terms` (of X), from the closed-loop Schur form `schur` (of X or of the iterate just
/// before one refinement step).
void estimate_accuracy(const Problem& problem, const CareOptions& options, const MatrixXd& X,
                       const Residual& terms, const ClosedLoopSchur& schur, AccuracyWorkspace& ws,
                       NewtonScratch& scratch, CareInfo& info);

}  // namespace cablerobot::care_steps
