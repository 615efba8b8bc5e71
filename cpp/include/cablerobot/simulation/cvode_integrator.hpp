// A small RAII front end to SUNDIALS CVODE (BDF, Newton iteration, dense direct linear
// solver): what the closed-loop simulation integrates with.
//
// The SUNDIALS objects (context, state vector, dense matrix, linear solver, CVODE memory)
// are owned by one CvodeIntegrator and freed in its destructor. Every CVODE return flag is
// checked; a failure becomes a SimulationError whose message names the CVODE function, its
// flag, CVODE's own explanation and the time reached, never an abort or a printout.
#pragma once

#include <Eigen/Core>
#include <exception>
#include <string>

#include "cablerobot/simulation/interrupt.hpp"
#include "cablerobot/simulation/simulation_error.hpp"

struct _generic_N_Vector;
struct _generic_SUNMatrix;
struct _generic_SUNLinearSolver;
struct _SUNContext;

namespace cablerobot {

/// A first-order system dy/dt = f(t, y) of fixed size.
class OdeSystem {
 public:
  virtual ~OdeSystem() = default;
  /// Number of states.
  virtual int size() const = 0;
  /// Writes f(t, y) into ydot. Called many times per step: it must not allocate. It may
  /// throw: the integrator stops and rethrows the exception from the call that integrates.
  virtual void rhs(double t, const Eigen::Ref<const Eigen::VectorXd>& y,
                   Eigen::Ref<Eigen::VectorXd> ydot) = 0;
  // The Jacobian df/dy comes from CVODE's difference quotients of rhs() (dense Newton).

  /// Number of root functions g(t, y) whose sign changes CVODE locates (CVodeRootInit);
  /// 0 (default): none, and the integrator behaves exactly as without root finding.
  virtual int num_roots() const { return 0; }
  /// Writes g(t, y) (num_roots()). Must not allocate; may throw as rhs().
  virtual void roots(double /*t*/, const Eigen::Ref<const Eigen::VectorXd>& /*y*/,
                     Eigen::Ref<Eigen::VectorXd> /*g*/) {}
};

/// Settings of the integrator.
struct CvodeOptions {
  double rtol = 1e-8;   ///< relative tolerance (> 0)
  double atol = 1e-10;  ///< absolute tolerance of every state (> 0) ...
  /// ... unless this is given: one absolute tolerance per state (each > 0).
  Eigen::VectorXd atol_per_state;
  long max_steps = 500000;  ///< internal steps allowed per advance() call
  double max_step = 0.0;    ///< largest step [s]; 0 = no limit
  int max_order = 5;        ///< BDF order limit, 1..5
  /// Name used as the prefix of error messages ("<context> fails: CVODE ...").
  std::string context = "simulate";
  /// Asked between right-hand-side evaluations (at most every InterruptPoll::kPeriod);
  /// true stops the integration: advance() throws Interrupted. Empty: never asked.
  InterruptCheck interrupt;
};

/// Counters CVODE keeps (cumulative since construction, across re-initialisations).
struct CvodeStatistics {
  long steps = 0;                     ///< internal time steps
  long rhs_evaluations = 0;           ///< f evaluations by the stepper
  long jacobian_rhs_evaluations = 0;  ///< f evaluations for difference-quotient Jacobians
  long jacobian_evaluations = 0;      ///< Jacobian evaluations
  long linear_solver_setups = 0;      ///< LU factorisations of I - gamma J
  long nonlinear_iterations = 0;      ///< Newton iterations
  long nonlinear_convergence_failures = 0;
  long error_test_failures = 0;
  long reinitialisations = 0;  ///< CVodeReInit calls (restarts)
};

/// CVODE with BDF and a dense Newton solver on an OdeSystem. Not copyable or movable (CVODE
/// keeps a pointer to it). The system must outlive the integrator.
class CvodeIntegrator {
 public:
  /// @throws std::invalid_argument for non-positive tolerances, max_steps or a bad order.
  CvodeIntegrator(OdeSystem& system, const CvodeOptions& options);
  ~CvodeIntegrator();
  CvodeIntegrator(const CvodeIntegrator&) = delete;
  CvodeIntegrator& operator=(const CvodeIntegrator&) = delete;

  /// Starts (or restarts: CVodeReInit, order 1, fresh step size) the integration at
  /// (t0, y0). A restart is what a discontinuity of f at t0 calls for.
  /// @throws std::invalid_argument if y0 has the wrong size or is not finite.
  void restart(double t0, const Eigen::Ref<const Eigen::VectorXd>& y0);

  /// Integrates from the current time to `tout` without stepping past `tstop`
  /// (tout <= tstop; f is never evaluated beyond tstop, so f may jump there). Returns the
  /// state at tout (interpolated by CVODE if tout < the last internal step).
  /// @throws SimulationError if CVODE fails (the message says how and at what time), or the
  ///         exception that OdeSystem::rhs threw. @throws std::logic_error before restart().
  const Eigen::VectorXd& advance(double tout, double tstop);

  /// With root functions (OdeSystem::num_roots() > 0): whether the last advance() stopped
  /// early, at time(), because some g_i changed sign, and the direction per root function
  /// (+1 rising, -1 falling, 0 not this one; CVodeGetRootInfo).
  bool root_found() const { return root_found_; }
  const Eigen::VectorXi& root_directions() const { return root_directions_; }
  /// Evaluations of the root functions so far (across restarts).
  long root_evaluations() const { return root_evaluations_; }
  /// One internal step from the current time, not past `tstop` (> time()): CVODE chooses its
  /// length. Returns the state at the step's end (time()). What a caller needs that acts
  /// between steps (the first-order gain hold, docs/simulation.md).
  /// @throws as advance.
  const Eigen::VectorXd& step(double tstop);

  /// The state at t within the last step [time() - last step, time()] from CVODE's
  /// interpolating polynomial, into y (size()). @throws SimulationError outside the step.
  void interpolate(double t, Eigen::Ref<Eigen::VectorXd> y) const;

  /// Current time and state (after restart() or advance()).
  double time() const { return t_; }
  const Eigen::VectorXd& state() const { return y_; }
  CvodeStatistics statistics() const;

 private:
  static int rhs_callback(double t, _generic_N_Vector* y, _generic_N_Vector* ydot, void* self);
  static int root_callback(double t, _generic_N_Vector* y, double* g, void* self);
  static void error_callback(int code, const char* module, const char* function, char* msg,
                             void* self);
  void release();
  void check(int flag, const char* function) const;
  [[noreturn]] void fail(int flag, const char* function) const;

  OdeSystem& system_;
  CvodeOptions options_;
  int n_;
  _SUNContext* context_ = nullptr;
  _generic_N_Vector* y_vector_ = nullptr;
  _generic_N_Vector* dense_vector_ = nullptr;  // interpolate()'s output
  _generic_SUNMatrix* matrix_ = nullptr;
  _generic_SUNLinearSolver* linear_solver_ = nullptr;
  void* cvode_ = nullptr;
  bool initialised_ = false;
  long reinitialisations_ = 0;
  CvodeStatistics accumulated_;  // counters up to the last restart
  double t_ = 0.0;
  Eigen::VectorXd y_;
  InterruptPoll interrupt_;
  std::exception_ptr pending_;     // thrown by the system inside a callback
  std::string last_message_;       // CVODE's explanation of its last error
  bool non_finite_rhs_ = false;    // the last failure was a non-finite f ...
  bool non_finite_state_ = false;  // ... or a non-finite state y
  double non_finite_time_ = 0.0;   // ... evaluated at this time
  int num_roots_ = 0;              // root functions (OdeSystem::num_roots)
  bool root_found_ = false;
  Eigen::VectorXi root_directions_;
  Eigen::VectorXi root_info_scratch_;
  long root_evaluations_ = 0;
};

}  // namespace cablerobot
