// CARE solvers: the cold (Schur method) and warm (Newton-Kleinman) solves composed from the
// steps of care_steps.hpp, the solver's state (workspaces, the history of a sequence), and the
// generalised CARE. Method and choices: docs/care.md.
#include "cablerobot/solvers/care.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

#include "care_steps.hpp"

namespace cablerobot {

using namespace care_steps;  // NOLINT(build/namespaces): the steps of this file's solves

namespace {

// Balancing spread max(d) / min(d) from which a Schur solution is refined once (see refine).
constexpr double kSpreadForRefinement = 1024.0;
// R with (max l_ii / min l_ii)^2 above this gets the extended-precision refinement.
constexpr double kIllConditionedR = 1e6;

void check_options(const CareOptions& o) {
  if (!(o.tolerance > 0.0) || !std::isfinite(o.tolerance))
    throw std::invalid_argument("CareOptions fails: tolerance must be positive and finite, got " +
                                format_number(o.tolerance));
  if (o.max_refinements < 0)
    throw std::invalid_argument("CareOptions fails: max_refinements must be >= 0, got " +
                                std::to_string(o.max_refinements));
  if (o.max_iterations < 0)
    throw std::invalid_argument("CareOptions fails: max_iterations must be >= 0, got " +
                                std::to_string(o.max_iterations));
  if (!(o.accuracy_threshold > 0.0))
    throw std::invalid_argument("CareOptions fails: accuracy_threshold must be positive, got " +
                                format_number(o.accuracy_threshold));
}

CareInfo fresh_info() {
  CareInfo info;
  info.closed_loop_abscissa = kNaN;
  info.hamiltonian_gap = kNaN;
  info.u11_rcond = kNaN;
  info.asymmetry = kNaN;
  info.initial_residual = kNaN;
  info.balance_spread = kNaN;
  info.condition_estimate = kNaN;
  info.forward_error_bound = kNaN;
  return info;
}

}  // namespace

const char* to_string(CareFallback reason) {
  switch (reason) {
    case CareFallback::kNone:
      return "none";
    case CareFallback::kNotStabilising:
      return "not_stabilising";
    case CareFallback::kNotConverged:
      return "not_converged";
    case CareFallback::kLyapunovFailed:
      return "lyapunov_failed";
  }
  return "unknown";
}

// ---------------------------------------------------------------------------------------------
// The solver's state: the problem, the iterate and every workspace, sized once per (n, m).
struct CareSolver::Workspace {
  CareOptions options;
  Problem problem;
  ValidatedWeights weights;
  Residual terms;
  MatrixXd X, K, Kt;
  bool has_solution = false;
  // The solutions of the last three solves of a warm sequence, for the predictor.
  MatrixXd X_last, X_before_last, X_third_last;
  bool has_history = false;
  int history_depth = 0;   // valid entries among X_last, X_before_last, X_third_last
  bool kept_last = false;  // the last solve kept its predecessor (keep_previous_on_failure)
  CareInfo info;
  SchurMethodWorkspace schur;
  ClosedLoopSchur closed_loop;
  NewtonScratch scratch;
  AccuracyWorkspace accuracy;

  explicit Workspace(const CareOptions& opts) : options(opts) { check_options(options); }

  NewtonState newton_state() { return NewtonState{X, terms, closed_loop, scratch}; }

  void resize(int n, int m) {
    if (n == problem.n && m == problem.m) return;
    problem.resize(n, m);
    weights = ValidatedWeights{};
    terms.resize(n, m);
    X.resize(n, n);
    K.resize(m, n);
    Kt.resize(n, m);
    X_last.resize(n, n);
    X_before_last.resize(n, n);
    X_third_last.resize(n, n);
    history_depth = 0;
    has_history = false;
    has_solution = false;
    schur.resize(n);
    closed_loop.resize(n);
    scratch.resize(n);
    accuracy.resize(n);
  }

  void prepare(const char* fn, const ConstRef& A, const ConstRef& B, const ConstRef& Q,
               const ConstRef& R) {
    check_shapes(fn, A, B, Q, R);
    resize(static_cast<int>(A.rows()), static_cast<int>(B.cols()));
    set_problem(fn, A, B, Q, R, weights, problem);
  }

  // Schur method, residual, refinement (into info, which the caller has initialised).
  void schur_solve(const char* fn) {
    schur_method(fn, problem, options.balance, schur, X, info);
    closed_loop.valid = false;
    info.relative_residual = evaluate_residual(problem, X, terms);
    // Above the tolerance: first one correction in the Hamiltonian's Schur basis (no
    // closed-loop Schur form: about a third of the cost of a refine() step), kept if it
    // lowers the residual; refine() continues from there if still needed.
    int cheap = 0;
    if (options.max_refinements > 0 && info.relative_residual > options.tolerance) {
      scratch.X_previous = X;
      const bool solved =
          hamiltonian_basis_correction(problem, schur, terms.Res, X, scratch.C, scratch.Tmp);
      const double residual = solved ? evaluate_residual(problem, X, terms) : kNaN;
      if (residual < info.relative_residual) {
        info.relative_residual = residual;
        ++info.refinements;
        cheap = 1;
      } else {
        X = scratch.X_previous;
        evaluate_residual(problem, X, terms);
      }
    }
    const bool badly_scaled = info.balance_spread >= kSpreadForRefinement;
    const bool accuracy = options.estimate_accuracy;
    // Badly scaled: kept unless the residual rises above max(2 x, tolerance); with the accuracy
    // estimate (which needs the closed-loop Schur form anyway): kept if it lowers the residual.
    const double first_acceptance = badly_scaled
                                        ? std::max(2.0 * info.relative_residual, options.tolerance)
                                        : info.relative_residual;
    refine(fn, problem, options, std::max(options.max_refinements - cheap, accuracy ? 1 : 0),
           badly_scaled || accuracy, first_acceptance, newton_state(), info);
    if (problem.r_spread > kIllConditionedR) refine_extended(fn);
  }

  // R ill-conditioned: G formed in double precision is off by cond(R) eps, which bounds the
  // true residual of X. Newton corrections with the residual formed in extended precision
  // (kept while they lower it); the residual reported (and used by the error bound) is that
  // one.
  void refine_extended(const char* fn) {
    MatrixXd& accurate = scratch.X_previous;  // reused below; the final residual goes to terms
    double residual = evaluate_residual_extended(problem, X, terms.Res);
    MatrixXd start;
    for (int k = 0; k < std::max(1, options.max_refinements); ++k) {
      ++info.closed_loop_factorizations;
      if (!factorize_closed_loop(fn, problem, terms.W, closed_loop, scratch)) break;
      start = X;
      if (!newton_correction(closed_loop, terms.Res, X, scratch)) {
        X = start;
        break;
      }
      const double trial = evaluate_residual_extended(problem, X, accurate);
      if (!(trial < residual)) {
        X = start;
        break;
      }
      residual = trial;
      ++info.refinements;
      evaluate_residual(problem, X, terms);  // W for the next closed loop
      terms.Res = accurate;
    }
    evaluate_residual(problem, X, terms);
    info.relative_residual = evaluate_residual_extended(problem, X, terms.Res);
  }

  // Accuracy estimate (if asked), gain, solution valid.
  void finish(const char* fn) {
    if (options.estimate_accuracy) {
      if (!info.schur_method)  // one refinement step with a fresh closed-loop Schur form
        refine(fn, problem, options, 1, true, info.relative_residual, newton_state(), info);
      estimate_accuracy(problem, options, X, terms, closed_loop, accuracy, scratch, info);
    }
    compute_gain(problem, terms.W, Kt, K);
    has_solution = true;
  }

  void run_cold(const char* fn) {
    kept_last = false;
    info = fresh_info();
    has_solution = false;
    has_history = false;
    schur_solve(fn);
    finish(fn);
  }

  // X = the polynomial predictor through the last solutions of the sequence.
  void predict() {
    if (history_depth >= 3) {  // quadratic through the last three
      X = 3.0 * (X_last - X_before_last) + X_third_last;
    } else {
      X = 2.0 * X_last - X_before_last;
    }
  }

  // Residual of the start: X as given, or the predictor through the last solutions when it is
  // better (residual O(h^3) for the quadratic one, O(h) for the previous solution). The
  // predictor is kept when its residual is below sqrt(tolerance) (then far below that of X_k on
  // any smooth sequence, which is not evaluated), otherwise only if it is the smaller of the two.
  // The predictor is only used along a sequence, where X = X_last on entry (run_warm), so X is
  // restored from X_last (no copy of it is kept).
  double choose_start(bool use_predictor) {
    if (!use_predictor) return evaluate_residual(problem, X, terms);
    predict();
    const double predicted = evaluate_residual(problem, X, terms);
    info.predicted = true;
    if (predicted <= std::sqrt(options.tolerance)) return predicted;
    X = X_last;
    const double residual = evaluate_residual(problem, X, terms);
    if (predicted < residual) {
      predict();
      return evaluate_residual(problem, X, terms);
    }
    info.predicted = false;
    return residual;
  }

  // Warm solve from X; `sequence`: X is the previous solution of this solver (enables the
  // predictor and records the history), otherwise a start given by the caller.
  void run_warm(const char* fn, bool sequence) {
    info = fresh_info();
    has_solution = false;
    if (!has_history) history_depth = 0;
    if (sequence) {  // shift the history by swapping storage (O(1), no copies)
      if (history_depth >= 2) X_third_last.swap(X_before_last);
      if (history_depth >= 1) X_before_last.swap(X_last);
      X_last = X;
      history_depth = std::min(history_depth + 1, 3);
      has_history = false;  // set again below on success
    }
    const bool predictor = sequence && options.extrapolate && history_depth >= 2;
    info.warm_start = true;
    const double residual = choose_start(predictor);
    info.initial_residual = residual;
    const CareFallback reason =
        newton_iterate(fn, problem, options, residual, newton_state(), info);
    if (reason != CareFallback::kNone && sequence && options.keep_previous_on_failure &&
        !kept_last) {
      // Bounded worst case: keep the previous solution (pushed to X_last above) and gain.
      X = X_last;
      info.fallback = true;
      info.fallback_reason = reason;
      info.kept_previous = true;
      info.lyapunov_certified = false;
      info.closed_loop_abscissa = kNaN;
      info.relative_residual = evaluate_residual(problem, X, terms);
      closed_loop.valid = false;
      has_solution = true;
      has_history = true;
      kept_last = true;
      return;
    }
    kept_last = false;
    if (reason != CareFallback::kNone) {
      CareInfo warm = info;
      info = fresh_info();
      info.initial_residual = warm.initial_residual;
      info.predicted = warm.predicted;
      info.warm_start = true;
      info.iterations = warm.iterations;
      info.closed_loop_factorizations = warm.closed_loop_factorizations;
      info.fallback = true;
      info.fallback_reason = reason;
      schur_solve(fn);
    }
    finish(fn);
    has_history = sequence;
  }
};

// ---------------------------------------------------------------------------------------------
CareSolver::CareSolver(const CareOptions& options) : ws_(std::make_unique<Workspace>(options)) {}

CareSolver::CareSolver(int num_states, int num_inputs, const CareOptions& options)
    : ws_(std::make_unique<Workspace>(options)) {
  if (num_states < 1 || num_inputs < 1)
    throw std::invalid_argument("CareSolver fails: num_states and num_inputs must be >= 1, got " +
                                std::to_string(num_states) + " and " + std::to_string(num_inputs));
  ws_->resize(num_states, num_inputs);
}

CareSolver::CareSolver(const CareSolver& other) : ws_(std::make_unique<Workspace>(*other.ws_)) {}

CareSolver& CareSolver::operator=(const CareSolver& other) {
  if (this != &other) ws_ = std::make_unique<Workspace>(*other.ws_);
  return *this;
}

CareSolver::CareSolver(CareSolver&&) noexcept = default;
CareSolver& CareSolver::operator=(CareSolver&&) noexcept = default;
CareSolver::~CareSolver() = default;

const Eigen::MatrixXd& CareSolver::solve(const ConstRef& A, const ConstRef& B, const ConstRef& Q,
                                         const ConstRef& R) {
  constexpr const char* fn = "CareSolver::solve";
  Workspace& w = *ws_;
  const bool warm = w.has_solution && A.rows() == w.problem.n && B.cols() == w.problem.m;
  w.prepare(fn, A, B, Q, R);
  if (warm) {
    w.run_warm(fn, true);  // X still holds the previous solution
  } else {
    w.run_cold(fn);
  }
  return w.X;
}

const Eigen::MatrixXd& CareSolver::solve(const ConstRef& A, const ConstRef& B, const ConstRef& Q,
                                         const ConstRef& R, const ConstRef& X0) {
  constexpr const char* fn = "CareSolver::solve";
  Workspace& w = *ws_;
  w.prepare(fn, A, B, Q, R);
  const int n = w.problem.n;
  if (X0.rows() != n || X0.cols() != n)
    throw std::invalid_argument(std::string(fn) + " fails: X0 must be " + std::to_string(n) + "x" +
                                std::to_string(n) + " (as A), got " + shape(X0));
  check_finite(fn, "X0", X0);
  for (int j = 0; j < n; ++j)
    for (int i = j; i < n; ++i) {
      const double x = 0.5 * (X0(i, j) + X0(j, i));
      w.X(i, j) = x;
      w.X(j, i) = x;
    }
  w.has_history = false;
  w.run_warm(fn, false);
  return w.X;
}

const Eigen::MatrixXd& CareSolver::solve_cold(const ConstRef& A, const ConstRef& B,
                                              const ConstRef& Q, const ConstRef& R) {
  constexpr const char* fn = "CareSolver::solve_cold";
  ws_->prepare(fn, A, B, Q, R);
  ws_->run_cold(fn);
  return ws_->X;
}

const Eigen::MatrixXd& CareSolver::solution() const {
  static const Eigen::MatrixXd empty;
  return ws_->has_solution ? ws_->X : empty;
}

const Eigen::MatrixXd& CareSolver::gain() const {
  static const Eigen::MatrixXd empty;
  return ws_->has_solution ? ws_->K : empty;
}

const CareInfo& CareSolver::info() const { return ws_->info; }

bool CareSolver::has_solution() const { return ws_->has_solution; }

double CareSolver::closed_loop_abscissa() {
  if (!ws_->has_solution)
    throw std::logic_error("CareSolver::closed_loop_abscissa fails: no solution yet");
  // Into the closed-loop form's own storage: T, Z (a lagged Schur form) stay valid.
  return care_steps::closed_loop_abscissa("CareSolver::closed_loop_abscissa", ws_->problem,
                                          ws_->terms.W, ws_->closed_loop.schur, ws_->scratch);
}

void CareSolver::reset() {
  ws_->has_solution = false;
  ws_->has_history = false;
  ws_->closed_loop.valid = false;
}

const CareOptions& CareSolver::options() const { return ws_->options; }

void CareSolver::set_options(const CareOptions& options) {
  check_options(options);
  ws_->options = options;
}

// The free functions' way into a solver's workspace.
class CareSolverAccess {
 public:
  static auto& workspace(CareSolver& solver) { return *solver.ws_; }
};

namespace {

Eigen::MatrixXd cold_solve(const char* fn, CareSolver& solver, const ConstRef& A, const ConstRef& B,
                           const ConstRef& Q, const ConstRef& R, CareInfo* info) {
  auto& w = CareSolverAccess::workspace(solver);
  w.prepare(fn, A, B, Q, R);
  w.run_cold(fn);
  if (info != nullptr) *info = w.info;
  return std::move(w.X);
}

}  // namespace

Eigen::MatrixXd solve_care(const ConstRef& A, const ConstRef& B, const ConstRef& Q,
                           const ConstRef& R, CareInfo* info, const CareOptions& options) {
  CareSolver solver(options);
  return cold_solve("solve_care", solver, A, B, Q, R, info);
}

// The generalised CARE, reduced to the standard one (docs/care.md): with R = L L^T,
// Shat = S L^-T, A1 = A - Bhat Shat^T, Q1 = Q - Shat Shat^T, the equation for Y = E^T X E is
// the standard CARE of (E^-1 A1, E^-1 B, Q1, R).
Eigen::MatrixXd solve_generalized_care(const ConstRef& A, const ConstRef& B, const ConstRef& Q,
                                       const ConstRef& R, const ConstRef& E, const ConstRef& S,
                                       CareInfo* info, const CareOptions& options) {
  constexpr const char* fn = "solve_generalized_care";
  check_shapes(fn, A, B, Q, R);
  const Eigen::Index n = A.rows(), m = B.cols();
  const bool has_e = E.size() > 0, has_s = S.size() > 0;
  if (has_e && (E.rows() != n || E.cols() != n))
    throw std::invalid_argument(std::string(fn) + " fails: E must be " + std::to_string(n) + "x" +
                                std::to_string(n) + " (as A) or empty, got " + shape(E));
  if (has_s && (S.rows() != n || S.cols() != m))
    throw std::invalid_argument(std::string(fn) + " fails: S must be " + std::to_string(n) + "x" +
                                std::to_string(m) + " (as B) or empty, got " + shape(S));
  if (has_e) check_finite(fn, "E", E);
  if (has_s) check_finite(fn, "S", S);
  // Validates A, B, Q, R and gives L, Bhat.
  Problem p;
  ValidatedWeights cache;
  p.resize(static_cast<int>(n), static_cast<int>(m));
  set_problem(fn, A, B, Q, R, cache, p);

  MatrixXd A1 = p.A, Q1 = p.Q, B1 = B;
  if (has_s) {
    const MatrixXd Shat =
        p.L.triangularView<Eigen::Lower>().solve(S.transpose()).transpose();  // S L^-T
    A1.noalias() -= p.Bhat * Shat.transpose();
    Q1.noalias() -= Shat * Shat.transpose();
    Q1 = (0.5 * (Q1 + Q1.transpose())).eval();
  }
  Eigen::PartialPivLU<MatrixXd> lu;
  MatrixXd E_inverse;
  double e_condition = 1.0;
  if (has_e) {
    lu.compute(E);
    const double rcond = lu.rcond();
    if (!(rcond > n * kEps))
      throw std::invalid_argument(std::string(fn) +
                                  " fails: E must be non-singular, got reciprocal condition "
                                  "number " +
                                  format_number(rcond) + " <= n eps");
    A1 = lu.solve(A1);
    B1 = lu.solve(B1);
    E_inverse = lu.inverse();
    e_condition = norm1(E) * norm1(E_inverse);
  }
  CareSolver solver(options);
  CareInfo reduced;
  const MatrixXd Y = cold_solve(fn, solver, A1, B1, Q1, R, &reduced);
  MatrixXd X = Y;
  if (has_e) {  // X = E^-T Y E^-1
    X = E_inverse.transpose() * Y * E_inverse;
    X = (0.5 * (X + X.transpose())).eval();
  }
  if (info != nullptr) {
    *info = reduced;
    // Relative residual of the generalised equation.
    const MatrixXd E_eff = has_e ? MatrixXd(E) : MatrixXd::Identity(n, n);
    const MatrixXd P = A.transpose() * X * E_eff;
    MatrixXd N = E_eff.transpose() * X * B;  // E^T X B + S
    if (has_s) N += S;
    const MatrixXd NL = p.L.triangularView<Eigen::Lower>().solve(N.transpose()).transpose();
    const MatrixXd quadratic = NL * NL.transpose();
    const MatrixXd residual = P + P.transpose() - quadratic + p.Q;
    const double scale = p.Q.norm() + 2.0 * P.norm() + quadratic.norm();
    info->relative_residual = scale > 0.0 ? residual.norm() / scale : residual.norm();
    // max|X - X_exact| <= ||E^-1||_1^2 max|Y - Y_exact|, max|Y| <= ||E||_1^2 max|X|.
    info->forward_error_bound *= e_condition * e_condition;
    if (options.estimate_accuracy)
      info->accuracy_limited =
          info->accuracy_limited || !(info->forward_error_bound <= options.accuracy_threshold);
  }
  return X;
}

}  // namespace cablerobot
