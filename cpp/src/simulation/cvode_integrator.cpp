#include "cablerobot/simulation/cvode_integrator.hpp"

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <cmath>
#include <cstdlib>
#include <sstream>
#include <stdexcept>

#include "cablerobot/base/format.hpp"

namespace cablerobot {
CvodeIntegrator::CvodeIntegrator(OdeSystem& system, const CvodeOptions& options)
    : system_(system),
      options_(options),
      n_(system.size()),
      interrupt_(options.interrupt, options.context) {
  const std::string where = options_.context + " fails: ";
  if (n_ <= 0) throw std::invalid_argument(where + "the ODE system has no states");
  if (!(options_.rtol > 0.0) || !std::isfinite(options_.rtol))
    throw std::invalid_argument(where + "rtol must be a positive number, got " +
                                format_number(options_.rtol));
  if (!(options_.atol > 0.0) || !std::isfinite(options_.atol))
    throw std::invalid_argument(where + "atol must be a positive number, got " +
                                format_number(options_.atol));
  if (options_.atol_per_state.size() != 0) {
    if (options_.atol_per_state.size() != n_)
      throw std::invalid_argument(where + "atol_per_state has size " +
                                  std::to_string(options_.atol_per_state.size()) + ", expected " +
                                  std::to_string(n_));
    if (!options_.atol_per_state.allFinite() || !(options_.atol_per_state.minCoeff() > 0.0))
      throw std::invalid_argument(where + "every absolute tolerance must be a positive number");
  }
  if (options_.max_steps <= 0) throw std::invalid_argument(where + "max_steps must be positive");
  if (!(options_.max_step >= 0.0))
    throw std::invalid_argument(where + "max_step must be >= 0 (0 = no limit)");
  if (options_.max_order < 1 || options_.max_order > 5)
    throw std::invalid_argument(where + "max_order must be in 1..5");
  y_ = Eigen::VectorXd::Zero(n_);

  // Whatever was allocated before a failing step is released again before the throw.
  try {
    if (SUNContext_Create(nullptr, &context_) != 0 || context_ == nullptr)
      throw SimulationError(where + "CVODE SUNContext_Create failed");
    y_vector_ = N_VNew_Serial(n_, context_);
    if (y_vector_ == nullptr) throw SimulationError(where + "CVODE N_VNew_Serial failed");
    N_VConst(0.0, y_vector_);
    dense_vector_ = N_VNew_Serial(n_, context_);
    if (dense_vector_ == nullptr) throw SimulationError(where + "CVODE N_VNew_Serial failed");
    cvode_ = CVodeCreate(CV_BDF, context_);
    if (cvode_ == nullptr) throw SimulationError(where + "CVODE CVodeCreate failed");
    check(CVodeSetErrHandlerFn(cvode_, &CvodeIntegrator::error_callback, this),
          "CVodeSetErrHandlerFn");
    check(CVodeInit(cvode_, &CvodeIntegrator::rhs_callback, 0.0, y_vector_), "CVodeInit");
    check(CVodeSetUserData(cvode_, this), "CVodeSetUserData");
    if (options_.atol_per_state.size() == 0) {
      check(CVodeSStolerances(cvode_, options_.rtol, options_.atol), "CVodeSStolerances");
    } else {
      // CVODE copies the vector: a temporary one is enough.
      N_Vector atol = N_VNew_Serial(n_, context_);
      if (atol == nullptr) throw SimulationError(where + "CVODE N_VNew_Serial failed");
      Eigen::Map<Eigen::VectorXd>(N_VGetArrayPointer(atol), n_) = options_.atol_per_state;
      const int flag = CVodeSVtolerances(cvode_, options_.rtol, atol);
      N_VDestroy(atol);
      check(flag, "CVodeSVtolerances");
    }
    check(CVodeSetMaxNumSteps(cvode_, options_.max_steps), "CVodeSetMaxNumSteps");
    check(CVodeSetMaxOrd(cvode_, options_.max_order), "CVodeSetMaxOrd");
    if (options_.max_step > 0.0)
      check(CVodeSetMaxStep(cvode_, options_.max_step), "CVodeSetMaxStep");
    matrix_ = SUNDenseMatrix(n_, n_, context_);
    if (matrix_ == nullptr) throw SimulationError(where + "CVODE SUNDenseMatrix failed");
    linear_solver_ = SUNLinSol_Dense(y_vector_, matrix_, context_);
    if (linear_solver_ == nullptr) throw SimulationError(where + "CVODE SUNLinSol_Dense failed");
    check(CVodeSetLinearSolver(cvode_, linear_solver_, matrix_), "CVodeSetLinearSolver");
    num_roots_ = system_.num_roots();
    if (num_roots_ < 0) throw std::invalid_argument(where + "num_roots must be >= 0");
    root_directions_ = Eigen::VectorXi::Zero(num_roots_);
    root_info_scratch_ = Eigen::VectorXi::Zero(num_roots_);
    if (num_roots_ > 0) {
      check(CVodeRootInit(cvode_, num_roots_, &CvodeIntegrator::root_callback), "CVodeRootInit");
    }
  } catch (...) {
    release();
    throw;
  }
}

CvodeIntegrator::~CvodeIntegrator() { release(); }

void CvodeIntegrator::release() {
  if (cvode_ != nullptr) CVodeFree(&cvode_);
  if (linear_solver_ != nullptr) SUNLinSolFree(linear_solver_);
  if (matrix_ != nullptr) SUNMatDestroy(matrix_);
  if (y_vector_ != nullptr) N_VDestroy(y_vector_);
  if (dense_vector_ != nullptr) N_VDestroy(dense_vector_);
  if (context_ != nullptr) SUNContext_Free(&context_);
  cvode_ = nullptr;
  linear_solver_ = nullptr;
  matrix_ = nullptr;
  y_vector_ = nullptr;
  dense_vector_ = nullptr;
  context_ = nullptr;
}

void CvodeIntegrator::restart(double t0, const Eigen::Ref<const Eigen::VectorXd>& y0) {
  if (y0.size() != n_)
    throw std::invalid_argument(options_.context + " fails: initial state has size " +
                                std::to_string(y0.size()) + ", expected " + std::to_string(n_));
  if (!y0.allFinite() || !std::isfinite(t0))
    throw std::invalid_argument(options_.context + " fails: the state at t = " +
                                format_number(t0, kTimeDigits) + " is not finite");
  Eigen::Map<Eigen::VectorXd>(N_VGetArrayPointer(y_vector_), n_) = y0;
  // CVodeReInit zeroes CVODE's counters: keep what they counted so far.
  if (initialised_) {
    accumulated_ = statistics();
    ++reinitialisations_;
  }
  check(CVodeReInit(cvode_, t0, y_vector_), "CVodeReInit");
  initialised_ = true;
  t_ = t0;
  y_ = y0;
}

const Eigen::VectorXd& CvodeIntegrator::advance(double tout, double tstop) {
  if (!initialised_)
    throw std::logic_error(options_.context + " fails: CvodeIntegrator::advance before restart");
  if (!(tout <= tstop) || !(tout >= t_))
    throw std::invalid_argument(
        options_.context + " fails: advance(tout = " + format_number(tout, kTimeDigits) +
        ", tstop = " + format_number(tstop, kTimeDigits) +
        ") from t = " + format_number(t_, kTimeDigits) + ": expected t <= tout <= tstop");
  if (tout == t_) return y_;
  check(CVodeSetStopTime(cvode_, tstop), "CVodeSetStopTime");
  non_finite_rhs_ = false;
  non_finite_state_ = false;
  last_message_.clear();
  double t_reached = t_;
  const int flag = CVode(cvode_, tout, y_vector_, &t_reached, CV_NORMAL);
  if (pending_) {
    std::exception_ptr error = pending_;
    pending_ = nullptr;
    std::rethrow_exception(error);
  }
  t_ = t_reached;
  if (flag < 0) fail(flag, "CVode");
  root_found_ = flag == CV_ROOT_RETURN;
  if (root_found_) {
    check(CVodeGetRootInfo(cvode_, root_info_scratch_.data()), "CVodeGetRootInfo");
    root_directions_ = root_info_scratch_;
  } else if (num_roots_ > 0) {
    root_directions_.setZero();
  }
  y_ = Eigen::Map<const Eigen::VectorXd>(N_VGetArrayPointer(y_vector_), n_);
  return y_;
}

const Eigen::VectorXd& CvodeIntegrator::step(double tstop) {
  if (!initialised_)
    throw std::logic_error(options_.context + " fails: CvodeIntegrator::step before restart");
  if (!(tstop > t_))
    throw std::invalid_argument(
        options_.context + " fails: step(tstop = " + format_number(tstop, kTimeDigits) +
        ") from t = " + format_number(t_, kTimeDigits) + ": expected tstop > t");
  check(CVodeSetStopTime(cvode_, tstop), "CVodeSetStopTime");
  non_finite_rhs_ = false;
  non_finite_state_ = false;
  last_message_.clear();
  double t_reached = t_;
  const int flag = CVode(cvode_, tstop, y_vector_, &t_reached, CV_ONE_STEP);
  if (pending_) {
    std::exception_ptr error = pending_;
    pending_ = nullptr;
    std::rethrow_exception(error);
  }
  t_ = t_reached;
  if (flag < 0) fail(flag, "CVode");
  y_ = Eigen::Map<const Eigen::VectorXd>(N_VGetArrayPointer(y_vector_), n_);
  return y_;
}

void CvodeIntegrator::interpolate(double t, Eigen::Ref<Eigen::VectorXd> y) const {
  check(CVodeGetDky(cvode_, t, 0, dense_vector_), "CVodeGetDky");
  y = Eigen::Map<const Eigen::VectorXd>(N_VGetArrayPointer(dense_vector_), n_);
}

CvodeStatistics CvodeIntegrator::statistics() const {
  CvodeStatistics s;
  if (cvode_ == nullptr || !initialised_) return accumulated_;
  check(CVodeGetNumSteps(cvode_, &s.steps), "CVodeGetNumSteps");
  check(CVodeGetNumRhsEvals(cvode_, &s.rhs_evaluations), "CVodeGetNumRhsEvals");
  check(CVodeGetNumLinRhsEvals(cvode_, &s.jacobian_rhs_evaluations), "CVodeGetNumLinRhsEvals");
  check(CVodeGetNumJacEvals(cvode_, &s.jacobian_evaluations), "CVodeGetNumJacEvals");
  check(CVodeGetNumLinSolvSetups(cvode_, &s.linear_solver_setups), "CVodeGetNumLinSolvSetups");
  check(CVodeGetNumNonlinSolvIters(cvode_, &s.nonlinear_iterations), "CVodeGetNumNonlinSolvIters");
  check(CVodeGetNumNonlinSolvConvFails(cvode_, &s.nonlinear_convergence_failures),
        "CVodeGetNumNonlinSolvConvFails");
  check(CVodeGetNumErrTestFails(cvode_, &s.error_test_failures), "CVodeGetNumErrTestFails");
  s.steps += accumulated_.steps;
  s.rhs_evaluations += accumulated_.rhs_evaluations;
  s.jacobian_rhs_evaluations += accumulated_.jacobian_rhs_evaluations;
  s.jacobian_evaluations += accumulated_.jacobian_evaluations;
  s.linear_solver_setups += accumulated_.linear_solver_setups;
  s.nonlinear_iterations += accumulated_.nonlinear_iterations;
  s.nonlinear_convergence_failures += accumulated_.nonlinear_convergence_failures;
  s.error_test_failures += accumulated_.error_test_failures;
  s.reinitialisations = reinitialisations_;
  return s;
}

int CvodeIntegrator::root_callback(double t, N_Vector y, double* g, void* user_data) {
  auto* self = static_cast<CvodeIntegrator*>(user_data);
  Eigen::Map<const Eigen::VectorXd> y_map(N_VGetArrayPointer(y), self->n_);
  Eigen::Map<Eigen::VectorXd> g_map(g, self->num_roots_);
  ++self->root_evaluations_;
  try {
    self->system_.roots(t, y_map, g_map);
  } catch (...) {
    self->pending_ = std::current_exception();
    return -1;
  }
  return 0;
}

int CvodeIntegrator::rhs_callback(double t, N_Vector y, N_Vector ydot, void* user_data) {
  auto* self = static_cast<CvodeIntegrator*>(user_data);
  const int n = self->n_;
  Eigen::Map<const Eigen::VectorXd> y_map(N_VGetArrayPointer(y), n);
  Eigen::Map<Eigen::VectorXd> ydot_map(N_VGetArrayPointer(ydot), n);
  if (!y_map.allFinite()) {
    // A state CVODE tried that has overflowed: numerical divergence, reported as such
    // (the system would call it a bad argument).
    self->non_finite_state_ = true;
    self->non_finite_time_ = t;
    return -1;
  }
  try {
    self->interrupt_.poll(t);
    self->system_.rhs(t, y_map, ydot_map);
  } catch (...) {
    self->pending_ = std::current_exception();
    return -1;  // unrecoverable: CVODE returns at once, advance() rethrows
  }
  if (!ydot_map.allFinite()) {
    // Unrecoverable: with a recoverable flag CVODE shrinks the step towards zero and only
    // gives up after max_steps, which hides where the state diverged.
    self->non_finite_rhs_ = true;
    self->non_finite_time_ = t;
    return -1;
  }
  return 0;
}

void CvodeIntegrator::error_callback(int code, const char* /*module*/, const char* /*function*/,
                                     char* msg, void* user_data) {
  if (code == CV_WARNING) return;  // warnings (e.g. t + h == t) are not failures
  auto* self = static_cast<CvodeIntegrator*>(user_data);
  self->last_message_ = (msg != nullptr) ? msg : "";
}

void CvodeIntegrator::check(int flag, const char* function) const {
  if (flag < 0) fail(flag, function);
}

void CvodeIntegrator::fail(int flag, const char* function) const {
  std::string message = options_.context + " fails: CVODE " + function + " returned ";
  char* name = CVodeGetReturnFlagName(flag);
  message += (name != nullptr) ? name : std::to_string(flag);
  // CVodeGetReturnFlagName returns a malloc'ed string.
  std::free(name);
  message += " at t = " + format_number(t_, kTimeDigits);
  if (non_finite_state_)
    message += " (the state was not finite at t = " + format_number(non_finite_time_, kTimeDigits) +
               ": the run diverged)";
  if (non_finite_rhs_)
    message += " (the right-hand side was not finite at t = " +
               format_number(non_finite_time_, kTimeDigits) + ": the state diverged)";
  if (!last_message_.empty()) message += " (CVODE: " + last_message_ + ")";
  throw SimulationError(message);
}

}  // namespace cablerobot
