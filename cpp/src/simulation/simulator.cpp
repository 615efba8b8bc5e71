#include "cablerobot/simulation/simulator.hpp"

#include "cablerobot/simulation/csv.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <new>
#include <random>
#include <sstream>
#include <stdexcept>
#include <type_traits>
#include <unsupported/Eigen/MatrixFunctions>

#include "cablerobot/base/format.hpp"
#include "cablerobot/model/cable_geometry.hpp"
#include "cablerobot/simulation/duration_recorder.hpp"
#include "cablerobot/simulation/normal_source.hpp"

namespace cablerobot {
namespace {

using Clock = std::chrono::steady_clock;
using Eigen::MatrixXd;
using Eigen::VectorXd;

// Two event times closer than this are the same instant [s].
constexpr double kTimeTolerance = 1e-9;
constexpr double kMinPeriod = 1e-6;          // 1000 kTimeTolerance
constexpr double kMaxRecordedValues = 32e6;  // 256 MB of samples
constexpr long kMaxSteps = 1000000000;       // CVODE steps between two stops
// Default absolute tolerance of the velocities: atol / this [s] (see SimulationSettings).
constexpr double kVelocityTolerancePeriod = 1e-3;
// A sampled loop whose linearised spectral radius exceeds 1 by more than this is unstable.
constexpr double kSpectralRadiusTolerance = 1e-6;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

void require_positive(const char* name, double value, const char* unit) {
  if (!(value > 0.0) || !std::isfinite(value))
    throw std::invalid_argument(std::string("simulate fails: ") + name +
                                " must be a positive number" + unit + ", got " +
                                format_number(value));
}

// ---- plant options (docs/simulation.md "Plant options") ----------------------------------

// What the motors deliver for the command `commanded` with saturate_motors: clipped to the
// torque-speed envelope at the plant's motor speeds (`plant` evaluated at the state; the
// envelope is Robot::torque_limits, its one definition). Beyond the free speed the envelope
// is empty (a negative limit) and the motor delivers nothing. `speeds` and `limits` are
// scratch (m).
void saturate(const Robot& robot, const ModelEvaluation& plant,
              const Eigen::Ref<const VectorXd>& commanded, Eigen::Ref<VectorXd> applied,
              VectorXd& speeds, VectorXd& limits) {
  robot.motor_speeds(plant, speeds);
  robot.torque_limits(speeds, limits);
  for (Eigen::Index k = 0; k < commanded.size(); ++k) {
    const double bound = std::max(limits(k), 0.0);
    applied(k) = std::min(std::max(commanded(k), -bound), bound);
  }
}

// NormalSource: cablerobot/simulation/normal_source.hpp (shared with the elastic plant).

// The whole number of control periods in the measurement delay, checked by validate.
int delay_samples(const SimulationSettings& s) {
  return static_cast<int>(std::llround(s.measurement_delay * s.control_rate));
}

// The state the controller sees: the plant's state plus Gaussian noise, measurement_delay
// old. Sampled timing: one measurement per control sample, kept in a ring buffer of the
// last delay + 1 (allocated here, before the loop). Continuous timing (no delay): the noise
// drawn at each gain update is added to the current state until the next one.
class Measurement {
 public:
  Measurement(const SimulationSettings& s, int n)
      : position_std_(s.measurement_noise_position),
        velocity_std_(s.measurement_noise_velocity),
        noisy_(s.measurement_noise_position > 0.0 || s.measurement_noise_velocity > 0.0),
        delay_(s.timing == TimingMode::kSampled ? delay_samples(s) : 0),
        n_(n),
        normals_(s.noise_seed),
        noise_(VectorXd::Zero(2 * n)),
        seen_(VectorXd::Zero(2 * n)),
        ring_(MatrixXd::Zero(2 * n, delay_ + 1)) {}

  // Whether the controller sees anything but the plant's state.
  bool active() const { return noisy_ || delay_ > 0; }
  bool noisy() const { return noisy_; }

  // Sampled timing, at control sample k (k = 0, 1, ...): measures x, returns what the
  // controller sees (the measurement of sample k - delay; before the first one, sample 0's).
  const VectorXd& at_control_sample(const VectorXd& x) {
    draw_noise();
    const int slots = delay_ + 1;
    ring_.col(static_cast<Eigen::Index>(samples_ % slots)) = x + noise_;
    if (samples_ == 0)
      for (int j = 1; j < slots; ++j) ring_.col(j) = ring_.col(0);
    const long seen = std::max(0L, samples_ - delay_);
    ++samples_;
    seen_ = ring_.col(static_cast<Eigen::Index>(seen % slots));
    return seen_;
  }

  // Continuous timing, at a gain update: new noise, held until the next update.
  void at_gain_update() { draw_noise(); }

  // Continuous timing: what the controller sees at the plant's state y.
  const VectorXd& seen(const Eigen::Ref<const VectorXd>& y) {
    seen_ = y + noise_;
    return seen_;
  }

 private:
  void draw_noise() {
    if (!noisy_) return;
    for (int i = 0; i < 2 * n_; ++i)
      noise_(i) = (i < n_ ? position_std_ : velocity_std_) * normals_.next();
  }

  double position_std_, velocity_std_;
  bool noisy_;
  int delay_, n_;
  NormalSource normals_;
  VectorXd noise_, seen_;
  MatrixXd ring_;  // (2n x delay + 1) measurements, column k mod (delay + 1)
  long samples_ = 0;
};

// The closed loop as an ODE: x' = [X'; X''], X'' from the plant's motor-augmented dynamics
// under the controller's torques.
class ClosedLoop final : public OdeSystem {
 public:
  ClosedLoop(const Robot& robot, const Trajectory& trajectory, Controller& controller,
             const SimulationSettings& settings)
      : robot_(robot),
        trajectory_(trajectory),
        controller_(controller),
        settings_(settings),
        n_(robot.num_coordinates()),
        m_(robot.num_cables()),
        plant_(robot.make_workspace()),
        desired_(n_),
        measurement_(settings, n_),
        tau_(VectorXd::Zero(m_)),
        held_tau_(VectorXd::Zero(m_)),
        pending_tau_(VectorXd::Zero(m_)),
        applied_(VectorXd::Zero(m_)),
        speeds_(VectorXd::Zero(m_)),
        limits_(VectorXd::Zero(m_)),
        acceleration_(VectorXd::Zero(n_)),
        track_applied_(settings.timing == TimingMode::kSampled && controller.has_internal_state()),
        interval_delay_(settings.timing == TimingMode::kSampled ? delay_samples(settings) : 0),
        interval_start_(MatrixXd::Zero(m_, interval_delay_ + 1)),
        interval_end_(MatrixXd::Zero(m_, interval_delay_ + 1)),
        open_start_(VectorXd::Zero(m_)),
        delivered_(VectorXd::Zero(m_)),
        applied_interval_(m_) {}

  int size() const override { return 2 * n_; }

  void rhs(double t, const Eigen::Ref<const VectorXd>& y, Eigen::Ref<VectorXd> ydot) override {
    if (settings_.timing == TimingMode::kSampled) {
      tau_ = held_tau_;
    } else {
      if (settings_.timing == TimingMode::kExact) update_gain(t, y);
      if (measurement_.active())
        feedback(t, measurement_.seen(y), tau_);
      else
        feedback(t, y, tau_);
    }
    if (settings_.saturate_motors) {
      robot_.evaluate(y.head(n_), y.tail(n_), settings_.payload, plant_);
      saturate(robot_, plant_, tau_, applied_, speeds_, limits_);
      robot_.forward_dynamics(plant_, applied_, acceleration_);
    } else {
      plant_acceleration(y, tau_, acceleration_);
    }
    ydot.head(n_) = y.tail(n_);
    ydot.tail(n_) = acceleration_;
  }

  // The desired motion at t (cached: many evaluations share one time).
  const DesiredMotion& desired(double t) {
    if (!desired_valid_ || desired_.t != t) {
      trajectory_.evaluate(t, desired_.X, desired_.Xd, desired_.Xdd);
      desired_.t = t;
      desired_valid_ = true;
    }
    return desired_;
  }

  // Controller torques at (t, y), timed.
  void feedback(double t, const Eigen::Ref<const VectorXd>& y, Eigen::Ref<VectorXd> tau) {
    const DesiredMotion& d = desired(t);
    const auto start = Clock::now();
    controller_.torques(d, y, tau);
    feedback_times.add(seconds_since(start));
  }

  void update_gain(double t, const Eigen::Ref<const VectorXd>& y) {
    if (!controller_.has_state_dependent_gain()) return;
    const auto start = Clock::now();
    controller_.update_gain(t, y);
    gain_times.add(seconds_since(start));
  }

  // A gain update (continuous timing) or control sample (sampled timing) at t: the
  // controller's internal state (integral, payload estimate) advanced to t, then the gain
  // re-solved if `gain_due`; timed together as one gain update.
  // `applied`: the torques the plant received over the interval that ended at the
  // measurement y (sampled timing, close_interval), or null (the controller's own commands).
  void control_update(double t, const Eigen::Ref<const VectorXd>& y, bool gain_due,
                      const AppliedTorques* applied = nullptr) {
    if (!controller_.has_internal_state()) {
      if (gain_due) update_gain(t, y);
      return;
    }
    const auto start = Clock::now();
    const double dt = advanced_ ? t - last_advance_ : 0.0;
    if (applied != nullptr)
      controller_.advance(t, desired(t), y, dt, *applied);
    else
      controller_.advance(t, desired(t), y, dt);
    advanced_ = true;
    last_advance_ = t;
    if (gain_due && controller_.has_state_dependent_gain()) controller_.update_gain(t, y);
    gain_times.add(seconds_since(start));
  }

  // X'' of the plant (with its payload) at state y under torques tau; leaves the plant's
  // model evaluated at y in plant().
  void plant_acceleration(const Eigen::Ref<const VectorXd>& y,
                          const Eigen::Ref<const VectorXd>& tau, Eigen::Ref<VectorXd> Xdd) {
    robot_.evaluate(y.head(n_), y.tail(n_), settings_.payload, plant_);
    robot_.forward_dynamics(plant_, tau, Xdd);
  }

  // ---- the torques the plant received, per control interval (sampled timing) -------------
  // For a controller with internal state (the payload estimator's regressor): each interval
  // [t_k, t_k+1) holds one torque; what the plant received at its two ends (clipped at the
  // speeds there with saturate_motors) is kept for the last delay + 1 intervals, since the
  // controller's measurement at sample k ends the interval of sample k - delay - 1.

  // At control sample k, in state x, before the controller runs: closes the interval of
  // sample k - 1 and returns the torques of the interval that ended at what the controller
  // sees now (known = false before the first), or null when not tracked.
  const AppliedTorques* close_interval(const VectorXd& x) {
    if (!track_applied_) return nullptr;
    const int slots = interval_delay_ + 1;
    if (interval_open_) {
      deliver(held_tau_, x);
      const auto slot = static_cast<Eigen::Index>(intervals_ % slots);
      interval_start_.col(slot) = open_start_;
      interval_end_.col(slot) = delivered_;
      ++intervals_;
    }
    const long seen = intervals_ - interval_delay_ - 1;  // the interval ending at the measurement
    applied_interval_.known = seen >= 0;
    if (applied_interval_.known) {
      const auto slot = static_cast<Eigen::Index>(seen % slots);
      applied_interval_.start = interval_start_.col(slot);
      applied_interval_.end = interval_end_.col(slot);
    }
    return &applied_interval_;
  }

  // At control sample k, in state x, once the torques of the sample are held: opens its
  // interval with what the plant receives from now on.
  void open_interval(const VectorXd& x) {
    if (!track_applied_) return;
    deliver(held_tau_, x);
    open_start_ = delivered_;
    interval_open_ = true;
  }

  void set_held_torques(const Eigen::Ref<const VectorXd>& tau) { held_tau_ = tau; }
  // Sampled timing, at control sample k with the torques `tau` computed there: holds them,
  // or, with computation_delay, the ones computed at sample k - 1 (at k = 0: `tau`).
  void hold_computed_torques(const VectorXd& tau) {
    if (!settings_.computation_delay) {
      held_tau_ = tau;
      return;
    }
    held_tau_ = computed_any_ ? pending_tau_ : tau;
    pending_tau_ = tau;
    computed_any_ = true;
  }
  // At an output sample: the torques applied for the command `commanded` at the plant's
  // state (plant() evaluated there) into `applied`, the clipping into `clipping`.
  void apply(const VectorXd& commanded, VectorXd& applied, VectorXd& clipping) {
    if (settings_.saturate_motors) {
      saturate(robot_, plant_, commanded, applied, speeds_, limits_);
      clipping = commanded - applied;
    } else {
      applied = commanded;
      clipping.setZero();
    }
  }
  Measurement& measurement() { return measurement_; }
  const VectorXd& held_torques() const { return held_tau_; }
  const VectorXd& last_torques() const { return tau_; }
  ModelEvaluation& plant() { return plant_; }

  DurationRecorder feedback_times;
  DurationRecorder gain_times;

 private:
  // What the plant receives for the command `commanded` at state x, into delivered_.
  void deliver(const VectorXd& commanded, const VectorXd& x) {
    if (settings_.saturate_motors) {
      robot_.evaluate(x.head(n_), x.tail(n_), settings_.payload, plant_);
      saturate(robot_, plant_, commanded, delivered_, speeds_, limits_);
    } else {
      delivered_ = commanded;
    }
  }

  const Robot& robot_;
  const Trajectory& trajectory_;
  Controller& controller_;
  const SimulationSettings& settings_;
  int n_, m_;
  ModelEvaluation plant_;
  DesiredMotion desired_;
  bool desired_valid_ = false;
  bool advanced_ = false;
  double last_advance_ = 0.0;
  bool computed_any_ = false;  // a control sample has computed torques (computation_delay)
  Measurement measurement_;
  VectorXd tau_, held_tau_, pending_tau_, applied_, speeds_, limits_, acceleration_;
  // The applied torques per control interval (close_interval, open_interval).
  bool track_applied_;
  int interval_delay_;
  MatrixXd interval_start_, interval_end_;  // (m x delay + 1), interval k in column k mod
  VectorXd open_start_, delivered_;
  long intervals_ = 0;  // closed intervals
  bool interval_open_ = false;
  AppliedTorques applied_interval_;
};

// The discrete closed loop x_{k+1} = Phi x_k + Gamma u_k, u_k = K x_{k-delay}, as one
// transition matrix (see zoh_spectral_radius).
MatrixXd zoh_closed_loop(const MatrixXd& Phi, const MatrixXd& Gamma, const MatrixXd& K, int delay) {
  if (delay == 0) return Phi + Gamma * K;
  const Eigen::Index s = Phi.rows(), m = Gamma.cols();
  MatrixXd closed = MatrixXd::Zero(s + m * delay, s + m * delay);
  closed.topLeftCorner(s, s) = Phi;
  closed.block(0, s + m * (delay - 1), s, m) = Gamma;
  closed.block(s, 0, m, s) = K;
  for (int i = 1; i < delay; ++i) closed.block(s + m * i, s + m * (i - 1), m, m).setIdentity();
  return closed;
}

// Spectral radius of the zero-order-hold closed loop linearised at (t, x): the plant's
// Jacobians (A_p, B_p) and the controller's dtau/dx (gain frozen) by central differences,
// [Phi Gamma] = the top of exp([[A_p, B_p], [0, 0]] h), closed loop Phi + Gamma dtau/dx.
// A loop delay of D >= 1 samples (measurement + computation) applies u_k = K x_{k-D}: the
// loop is augmented with the D torques in flight, z = [x_k; K x_{k-1}; ...; K x_{k-D}],
// z_{k+1} = [[Phi, 0 ... 0, Gamma], [K, 0 ... 0], [0, I, 0 ...], ...] z_k (s + m D states).
// Integral action (k states, Controller::integral_linearisation): at each sample the
// controller first integrates, z += h S x_seen, then computes tau = K x_seen + K_z z. With
// zeta_j the integral before the sample that sees measurement j, the torque from it is
// u_j = (K + h K_z S) x_j + K_z zeta_j and zeta_{j+1} = zeta_j + h S x_j: the plant's state is
// extended to [x; zeta] with Phi_e = [[Phi, 0], [h S, I]], Gamma_e = [Gamma; 0] and the gain
// K_e = [K + h K_z S, K_z], and the delay is handled as above (s + k + m D states).
double zoh_spectral_radius(ClosedLoop& loop, Controller& controller, double t, const VectorXd& x,
                           const VectorXd& tau, double period, int delay) {
  const int s = static_cast<int>(x.size());
  const int m = static_cast<int>(tau.size());
  const int n = s / 2;
  MatrixXd Ap(s, s), Bp(s, m), K(m, s);
  VectorXd xp = x, f_plus(n), f_minus(n), tau_plus(m), tau_minus(m), u = tau;
  const DesiredMotion desired = loop.desired(t);
  for (int i = 0; i < s; ++i) {
    const double h = 1e-7 * std::max(1.0, std::abs(x(i)));
    xp(i) = x(i) + h;
    loop.plant_acceleration(xp, tau, f_plus);
    controller.torques(desired, xp, tau_plus);
    xp(i) = x(i) - h;
    loop.plant_acceleration(xp, tau, f_minus);
    controller.torques(desired, xp, tau_minus);
    xp(i) = x(i);
    Ap.col(i).head(n) = VectorXd::Unit(s, i).tail(n);  // d X' / d x
    Ap.col(i).tail(n) = (f_plus - f_minus) / (2 * h);
    K.col(i) = (tau_plus - tau_minus) / (2 * h);
  }
  for (int j = 0; j < m; ++j) {
    const double h = 1e-6 * std::max(1.0, std::abs(tau(j)));
    u(j) = tau(j) + h;
    loop.plant_acceleration(x, u, f_plus);
    u(j) = tau(j) - h;
    loop.plant_acceleration(x, u, f_minus);
    u(j) = tau(j);
    Bp.col(j).head(n).setZero();
    Bp.col(j).tail(n) = (f_plus - f_minus) / (2 * h);
  }
  MatrixXd augmented = MatrixXd::Zero(s + m, s + m);
  augmented.topLeftCorner(s, s) = Ap * period;
  augmented.topRightCorner(s, m) = Bp * period;
  const MatrixXd transition = augmented.exp();
  const int k = controller.num_integral_states();
  MatrixXd closed;
  if (k == 0) {
    closed =
        zoh_closed_loop(transition.topLeftCorner(s, s), transition.topRightCorner(s, m), K, delay);
  } else {
    MatrixXd S(k, s), Kz(m, k);
    controller.integral_linearisation(S, Kz);
    MatrixXd Phi_e = MatrixXd::Zero(s + k, s + k), Gamma_e = MatrixXd::Zero(s + k, m),
             K_e(m, s + k);
    Phi_e.topLeftCorner(s, s) = transition.topLeftCorner(s, s);
    Phi_e.bottomLeftCorner(k, s) = period * S;
    Phi_e.bottomRightCorner(k, k).setIdentity();
    Gamma_e.topRows(s) = transition.topRightCorner(s, m);
    K_e.leftCols(s) = K + period * Kz * S;
    K_e.rightCols(k) = Kz;
    closed = zoh_closed_loop(Phi_e, Gamma_e, K_e, delay);
  }
  const Eigen::EigenSolver<MatrixXd> eig(closed, false);
  if (eig.info() != Eigen::Success)
    throw SimulationError(
        "simulate fails: eigenvalues of the sampled closed loop did not "
        "converge at t = " +
        format_number(t) + " s");
  return eig.eigenvalues().cwiseAbs().maxCoeff();
}

// Times k / rate of a periodic event.
struct Periodic {
  double rate = 0.0;
  long k = 0;
  double time() const { return static_cast<double>(k) / rate; }
};

// The events of a run where the right-hand side may jump, in time order: gain updates
// (continuous timing, state-dependent gain), control samples (sampled timing) and the
// trajectory's breakpoints. Holds only counters; what an event does is handle_events'.
class EventClock {
 public:
  EventClock(const SimulationSettings& s, bool state_dependent_gain, const Trajectory& trajectory,
             double duration)
      : mode_(s.timing),
        state_dependent_gain_(state_dependent_gain),
        duration_(duration),
        gains_{s.gain_rate, 0},
        controls_{s.control_rate, 0} {
    for (double b : trajectory.breakpoints())
      if (b > kTimeTolerance && b < duration - kTimeTolerance) breakpoints_.push_back(b);
  }

  // The next time after the events handled so far where the right-hand side may jump (the
  // end of the run at the latest).
  double next_stop() const {
    double next = duration_;
    if (mode_ == TimingMode::kContinuous && state_dependent_gain_)
      next = std::min(next, gains_.time());
    if (mode_ == TimingMode::kSampled) next = std::min(next, controls_.time());
    if (next_breakpoint_ < breakpoints_.size())
      next = std::min(next, breakpoints_[next_breakpoint_]);
    return duration_ - next <= kTimeTolerance ? duration_ : next;
  }

  // Passes a breakpoint at t if there is one; returns whether there was.
  bool pass_breakpoint(double t) {
    if (next_breakpoint_ >= breakpoints_.size() ||
        std::abs(breakpoints_[next_breakpoint_] - t) > kTimeTolerance)
      return false;
    ++next_breakpoint_;
    return true;
  }

  // Continuous timing: whether a gain update is due at t; passes it.
  bool take_continuous_gain_update(double t) {
    if (mode_ != TimingMode::kContinuous || !state_dependent_gain_ ||
        std::abs(gains_.time() - t) > kTimeTolerance)
      return false;
    ++gains_.k;
    return true;
  }

  // Sampled timing: whether a control sample is due at t; passes it.
  bool take_control_sample(double t) {
    if (mode_ != TimingMode::kSampled || std::abs(controls_.time() - t) > kTimeTolerance)
      return false;
    ++controls_.k;
    return true;
  }

  // Sampled timing: whether a gain update is due at or before t; passes every one up to t
  // (the gain is re-solved at the first control sample at or after each update).
  bool take_sampled_gain_updates(double t) {
    if (gains_.time() > t + kTimeTolerance) return false;
    while (gains_.time() <= t + kTimeTolerance) ++gains_.k;
    return true;
  }

 private:
  TimingMode mode_;
  bool state_dependent_gain_;
  double duration_;
  Periodic gains_, controls_;
  std::vector<double> breakpoints_;
  std::size_t next_breakpoint_ = 0;
};

// The output sample times, every output_dt and the end, and the next one due.
class OutputSchedule {
 public:
  OutputSchedule(double duration, double output_dt) {
    const long last = static_cast<long>(std::floor(duration / output_dt + 1e-9));
    times_.reserve(last + 2);
    for (long j = 0; j <= last; ++j) times_.push_back(static_cast<double>(j) * output_dt);
    if (times_.back() < duration - kTimeTolerance) times_.push_back(duration);
  }
  int size() const { return static_cast<int>(times_.size()); }
  bool done() const { return next_ >= times_.size(); }
  int next_row() const { return static_cast<int>(next_); }
  double next_time() const { return times_[next_]; }
  // Whether the next sample is due at t.
  bool due(double t) const { return !done() && std::abs(times_[next_] - t) <= kTimeTolerance; }
  // Whether the next sample lies before t (and is to be interpolated by the integrator).
  bool before(double t) const { return !done() && times_[next_] < t - kTimeTolerance; }
  void advance() { ++next_; }

 private:
  std::vector<double> times_;
  std::size_t next_ = 0;
};

// The records of a run, filled sample by sample.
class Recorder {
 public:
  Recorder(const Robot& robot, const Constraints& constraints, int capacity)
      : robot_(robot),
        monitor_(constraints, robot.description().limits, capacity),
        n_(robot.num_coordinates()),
        m_(robot.num_cables()),
        interference_(robot.description()),
        points_(interference_.num_points()),
        speeds_(VectorXd::Zero(m_)),
        tensions_(VectorXd::Zero(m_)),
        limits_(VectorXd::Zero(m_)),
        acceleration_(VectorXd::Zero(n_)) {
    SimulationResult& r = result;
    for_each_record(r, [capacity](auto& array, Eigen::Index cols) {
      if constexpr (std::decay_t<decltype(array)>::ColsAtCompileTime == 1) {
        array.resize(capacity);
      } else {
        array.resize(capacity, cols);
      }
    });
    const double inf = std::numeric_limits<double>::infinity();
    r.max_position_error.value = -inf;
    r.min_torque_margin.value = inf;
    r.min_tension_worst.value = inf;
    r.min_cable_distance_worst.value = inf;
    r.max_abs_torque.value = -inf;
    r.torque_clipping_summary.max.value = 0.0;
  }

  // Records sample `row` at (t, x) with torques tau; the plant's model must be evaluated at
  // x in `plant`. Returns true if the sample breaks an active constraint (the first one is
  // kept).
  bool record(int row, double t, const VectorXd& x, const DesiredMotion& desired,
              const VectorXd& tau, const VectorXd& clipping, ModelEvaluation& plant) {
    SimulationResult& r = result;
    const auto X = x.head(n_);
    const auto V = x.tail(n_);
    robot_.forward_dynamics(plant, tau, acceleration_);
    robot_.motor_speeds(plant, speeds_);
    robot_.tensions_from_torques(plant, acceleration_, tau, tensions_);
    r.t(row) = t;
    r.X.row(row) = X.transpose();
    r.Xd.row(row) = V.transpose();
    r.X_desired.row(row) = desired.X.transpose();
    r.torques.row(row) = tau.transpose();
    record_clipping(row, t, clipping);
    r.tensions.row(row) = tensions_.transpose();
    r.motor_speeds.row(row) = speeds_.transpose();
    robot_.torque_limits(speeds_, limits_);
    r.torque_margin.row(row) = (limits_ - tau.cwiseAbs()).transpose();
    int cable = 0;
    r.min_tension(row) = tensions_.minCoeff(&cable);
    r.min_tension_cable(row) = cable;
    waypoint_positions(robot_.description(), X, points_);
    const CableClearance clearance = interference_.closest(points_);
    r.min_cable_distance(row) = clearance.distance;
    r.cable_pair(row, 0) = clearance.cable_a;
    r.cable_pair(row, 1) = clearance.cable_b;
    const int ee = 6 * robot_.description().end_effector;
    r.position_error(row) = (X.segment<3>(ee) - desired.X.segment<3>(ee)).norm();
    rows = row + 1;

    // Worst values so far.
    if (r.position_error(row) > r.max_position_error.value)
      r.max_position_error = {r.position_error(row), t, -1, -1};
    int margin_motor = 0;
    const double margin = r.torque_margin.row(row).minCoeff(&margin_motor);
    if (margin < r.min_torque_margin.value) r.min_torque_margin = {margin, t, margin_motor, -1};
    if (r.min_tension(row) < r.min_tension_worst.value)
      r.min_tension_worst = {r.min_tension(row), t, cable, -1};
    if (clearance.distance < r.min_cable_distance_worst.value)
      r.min_cable_distance_worst = {clearance.distance, t, clearance.cable_a, clearance.cable_b};
    int peak_motor = 0;
    const double peak = tau.cwiseAbs().maxCoeff(&peak_motor);
    if (peak > r.max_abs_torque.value) r.max_abs_torque = {peak, t, peak_motor, -1};

    // The constraints.
    ConstraintSample sample;
    sample.time = t;
    sample.torque_margin = margin;
    sample.motor = margin_motor;
    sample.position_error = r.position_error(row);
    sample.tension = r.min_tension(row);
    sample.cable = cable;
    sample.cable_distance = clearance.distance;
    sample.cable_a = clearance.cable_a;
    sample.cable_b = clearance.cable_b;
    const ConstraintReport* broken = monitor_.add(row, sample);
    if (broken != nullptr && !r.has_violation) {
      r.has_violation = true;
      r.violation = {broken->constraint,
                     limit_name(broken->constraint),
                     t,
                     broken->first_violation.value,
                     broken->limit,
                     broken->first_violation.index,
                     broken->first_violation.index2};
    }
    return broken != nullptr;
  }

  // The clipping of saturating motors at sample `row` and its summary.
  void record_clipping(int row, double t, const VectorXd& clipping) {
    SimulationResult& r = result;
    r.torque_clipping.row(row) = clipping.transpose();
    int motor = 0;
    const double worst = clipping.cwiseAbs().maxCoeff(&motor);
    if (!(worst > 0.0)) return;
    TorqueClippingSummary& summary = r.torque_clipping_summary;
    if (summary.clipped_samples++ == 0) summary.first_time = t;
    if (worst > summary.max.value) summary.max = {worst, t, motor, -1};
  }

  void finish() {
    monitor_.finish();
    result.constraints = monitor_.reports();
    for_each_record(result, [this](auto& array, Eigen::Index cols) {
      if constexpr (std::decay_t<decltype(array)>::ColsAtCompileTime == 1) {
        array.conservativeResize(rows);
      } else {
        array.conservativeResize(rows, cols);
      }
    });
  }

  SimulationResult result;
  int rows = 0;

 private:
  // Calls f(array, columns) for every per-sample array of the result (one row per sample), so
  // that sizing them at the start and trimming them at the end cannot disagree.
  template <class F>
  void for_each_record(SimulationResult& r, F&& f) const {
    f(r.t, 1);
    f(r.X, n_);
    f(r.Xd, n_);
    f(r.X_desired, n_);
    f(r.torques, m_);
    f(r.torque_clipping, m_);
    f(r.tensions, m_);
    f(r.motor_speeds, m_);
    f(r.torque_margin, m_);
    f(r.min_tension, 1);
    f(r.min_tension_cable, 1);
    f(r.min_cable_distance, 1);
    f(r.cable_pair, 2);
    f(r.position_error, 1);
  }

  const Robot& robot_;
  ConstraintMonitor monitor_;
  int n_, m_;
  CableInterference interference_;
  std::vector<Eigen::Vector3d> points_;
  VectorXd speeds_, tensions_, limits_, acceleration_;  // per-sample scratch
};

// What happens at time t in state x (before the integrator continues from t): a gain update
// (continuous timing), or a control sample with its torques held and, after a gain update,
// the stability check of the sampled loop (the largest spectral radius goes into
// max_spectral_radius). `tau` is scratch. Returns whether the right-hand side jumps at t
// so that the integrator is to be restarted there.
bool handle_events(double t, const VectorXd& x, const SimulationSettings& settings,
                   EventClock& clock, ClosedLoop& loop, Controller& controller, VectorXd& tau,
                   double& max_spectral_radius) {
  Measurement& measurement = loop.measurement();
  if (clock.take_continuous_gain_update(t)) {
    measurement.at_gain_update();
    loop.control_update(t, measurement.active() ? measurement.seen(x) : x, true);
    return settings.restart_at_gain_update;
  }
  if (!clock.take_control_sample(t)) return false;
  const VectorXd& seen = measurement.active() ? measurement.at_control_sample(x) : x;
  const bool gain_updated = clock.take_sampled_gain_updates(t);
  loop.control_update(t, seen, gain_updated, loop.close_interval(x));
  loop.feedback(t, seen, tau);
  loop.hold_computed_torques(tau);
  loop.open_interval(x);
  if (gain_updated && controller.has_feedback()) {
    const int delay = delay_samples(settings) + (settings.computation_delay ? 1 : 0);
    const double radius =
        zoh_spectral_radius(loop, controller, t, x, tau, 1.0 / settings.control_rate, delay);
    max_spectral_radius = std::max(max_spectral_radius, radius);
    if (radius > 1.0 + kSpectralRadiusTolerance)
      throw SimulationError(
          "simulate fails: the sampled-data loop is unstable at " +
          format_number(settings.control_rate) + " Hz: spectral radius " + format_number(radius) +
          " of the zero-order-hold closed loop linearised at t = " + format_number(t) + " s (" +
          controller.name() + " controller); raise control_rate or use timing='continuous'");
  }
  return settings.restart_at_gain_update;
}

// Per-sample vectors of record_due_sample (m each), kept for the run.
struct SampleScratch {
  explicit SampleScratch(int m)
      : commanded(VectorXd::Zero(m)), applied(VectorXd::Zero(m)), clipping(VectorXd::Zero(m)) {}
  VectorXd commanded, applied, clipping;
};

// Records the output sample due at t in state x, if one is: the torques applied there (held
// in sampled timing, else the feedback, with the gain re-solved first in exact timing) and
// the monitors. `tau` is scratch. Returns whether the sample broke an active constraint.
bool record_due_sample(double t, const VectorXd& x, const Robot& robot,
                       const SimulationSettings& settings, OutputSchedule& outputs,
                       ClosedLoop& loop, Recorder& recorder, SampleScratch& scratch) {
  if (!outputs.due(t)) return false;
  const int n = robot.num_coordinates();
  const DesiredMotion& d = loop.desired(t);
  VectorXd& tau = scratch.commanded;
  if (settings.timing == TimingMode::kSampled) {
    tau = loop.held_torques();
  } else {
    if (settings.timing == TimingMode::kExact) loop.update_gain(t, x);
    Measurement& measurement = loop.measurement();
    if (measurement.active())
      loop.feedback(t, measurement.seen(x), tau);
    else
      loop.feedback(t, x, tau);
  }
  robot.evaluate(x.head(n), x.tail(n), settings.payload, loop.plant());
  loop.apply(tau, scratch.applied, scratch.clipping);
  const bool broken = recorder.record(outputs.next_row(), outputs.next_time(), x, d,
                                      scratch.applied, scratch.clipping, loop.plant());
  outputs.advance();
  return broken;
}

// The first-order gain hold's run from t = 0 (state x, gain updated there) to T: one CVODE
// step at a time, never past the next breakpoint or the end; the output samples inside a
// step are CVODE's interpolation (recorded before the gain changes at the step's end); the
// gain updated at a step's end when 1/gain_rate has passed since the last update (the
// integrator's largest step is max_gain_interval). The right-hand side changes only at a
// step's end, where CVODE continues with its history (as at a zero-order update). At most
// max_steps steps between two breakpoints. Returns whether a sample stopped the run.
bool run_first_order(VectorXd& x, double T, const Robot& robot, const SimulationSettings& settings,
                     EventClock& clock, OutputSchedule& outputs, CvodeIntegrator& integrator,
                     ClosedLoop& loop, Recorder& recorder, SampleScratch& scratch, bool stop) {
  const bool stops = settings.stop_on_violation;
  const double gain_period = 1.0 / settings.gain_rate;
  double t = 0.0, last_gain = 0.0;
  long steps = 0;
  while (!stop && t < T - kTimeTolerance) {
    const double next_stop = clock.next_stop();
    integrator.step(next_stop);
    const double t_step = integrator.time();
    if (++steps > settings.max_steps)
      throw SimulationError(
          "simulate fails: CVODE CVode returned CV_TOO_MUCH_WORK at t = " + format_number(t_step) +
          " (more than max_steps = " + std::to_string(settings.max_steps) +
          " steps before t = " + format_number(next_stop) + ")");
    while (!stop && outputs.before(t_step)) {
      const double t_out = outputs.next_time();
      integrator.interpolate(t_out, x);
      stop =
          record_due_sample(t_out, x, robot, settings, outputs, loop, recorder, scratch) && stops;
    }
    if (stop) break;
    x = integrator.state();
    t = t_step;
    const bool at_stop = std::abs(t - next_stop) <= kTimeTolerance;
    const bool restart = at_stop && clock.pass_breakpoint(t);
    if (at_stop) steps = 0;
    if (t < T - kTimeTolerance && t - last_gain >= gain_period - kTimeTolerance) {
      loop.update_gain(t, x);
      last_gain = t;
    }
    if (restart) integrator.restart(t, x);
    stop = record_due_sample(t, x, robot, settings, outputs, loop, recorder, scratch) && stops;
  }
  return stop;
}

// What a run can resolve and hold: times closer than kTimeTolerance are one event, so
// durations and periods below kMinPeriod would silently drop samples or simulate nothing
// (duration = 1e-12, gain_rate = 1e9); the recorded table is bounded in memory.
void validate_resolution(const Robot& robot, const SimulationSettings& s, double duration) {
  // "at least" for a duration or period, "at most" for a rate: one phrase, the bound, the unit.
  const auto too_fine = [](const char* name, double value, const char* unit, const char* side,
                           double bound) {
    return std::invalid_argument(
        std::string("simulate fails: ") + name + " " + format_number(value) + unit +
        " is beyond what the run resolves (" + side + " " + format_number(bound) + unit +
        ": events closer than 1e-9 s are merged)");
  };
  if (duration < kMinPeriod) throw too_fine("duration", duration, " s", "at least", kMinPeriod);
  if (s.output_dt < kMinPeriod)
    throw too_fine("output_dt", s.output_dt, " s", "at least", kMinPeriod);
  if (s.gain_rate > 1.0 / kMinPeriod)
    throw too_fine("gain_rate", s.gain_rate, " Hz", "at most", 1.0 / kMinPeriod);
  if (s.control_rate > 1.0 / kMinPeriod)
    throw too_fine("control_rate", s.control_rate, " Hz", "at most", 1.0 / kMinPeriod);
  if (s.max_steps > kMaxSteps)
    throw std::invalid_argument("simulate fails: max_steps must be at most " +
                                format_number(kMaxSteps) + ", got " + std::to_string(s.max_steps));
  const double columns = 1.0 + 3.0 * robot.num_coordinates() + 5.0 * robot.num_cables() + 6.0;
  const double samples = std::floor(duration / s.output_dt) + 2.0;
  if (samples * columns > kMaxRecordedValues)
    throw std::invalid_argument(
        "simulate fails: output_dt " + format_number(s.output_dt) + " s over " +
        format_number(duration) + " s records " + format_number(samples) + " samples of " +
        format_number(columns) + " values, more than " + format_number(kMaxRecordedValues) +
        " values (" + format_number(kMaxRecordedValues * 8 / 1e6) + " MB); raise output_dt");
}

// The plant options: standard deviations >= 0; delays only where the loop has them (the
// measurement delay in sampled timing, a whole number of control periods: a delayed
// continuous feedback would be a delay differential equation, which CVODE does not
// integrate); noise not with "exact" timing (no instants to draw it at).
void validate_plant_options(const SimulationSettings& s) {
  const auto fail = [](const std::string& what) {
    return std::invalid_argument("simulate fails: " + what);
  };
  for (auto [name, value] :
       {std::pair<const char*, double>{"measurement_noise_position", s.measurement_noise_position},
        {"measurement_noise_velocity", s.measurement_noise_velocity},
        {"measurement_delay", s.measurement_delay}})
    if (!(value >= 0.0) || !std::isfinite(value))
      throw fail(std::string(name) + " must be a finite number >= 0, got " + format_number(value));
  const bool noisy = s.measurement_noise_position > 0.0 || s.measurement_noise_velocity > 0.0;
  if (noisy && s.timing == TimingMode::kExact)
    throw fail(
        "measurement noise needs timing 'continuous' (drawn at every gain update) or "
        "'sampled' (at every control sample), got timing 'exact'");
  if (s.computation_delay && s.timing != TimingMode::kSampled)
    throw fail("computation_delay needs timing 'sampled', got timing '" + to_string(s.timing) +
               "'");
  if (s.measurement_delay == 0.0) return;
  if (s.timing != TimingMode::kSampled)
    throw fail(
        "measurement_delay needs timing 'sampled' (a delayed continuous feedback is a "
        "delay differential equation), got " +
        format_number(s.measurement_delay) + " s with timing '" + to_string(s.timing) + "'");
  if (!(s.control_rate > 0.0) || !std::isfinite(s.control_rate)) return;  // reported elsewhere
  const double periods = s.measurement_delay * s.control_rate;
  const int limit = kMaxLoopDelaySamples - (s.computation_delay ? 1 : 0);
  if (!(periods <= limit + 0.5))
    throw fail("measurement_delay must be at most " + std::to_string(limit) + " control periods (" +
               format_number(limit / s.control_rate) + " s at " + format_number(s.control_rate) +
               " Hz), got " + format_number(s.measurement_delay) + " s (" + format_number(periods) +
               " periods)");
  if (std::abs(periods - std::round(periods)) > 1e-6 * std::max(1.0, periods))
    throw fail("measurement_delay must be a whole number of control periods (1/control_rate = " +
               format_number(1.0 / s.control_rate) + " s), got " +
               format_number(s.measurement_delay) + " s (" + format_number(periods) + " periods)");
}

void validate(const Robot& robot, const Trajectory& trajectory, const SimulationSettings& s,
              double duration) {
  const int n = robot.num_coordinates();
  if (trajectory.num_coordinates() != n)
    throw std::invalid_argument(
        "simulate fails: the trajectory has " + std::to_string(trajectory.num_coordinates()) +
        " coordinates, robot '" + robot.description().name + "' has " + std::to_string(n));
  if (!std::isfinite(s.payload) || s.payload < 0.0)
    throw std::invalid_argument("simulate fails: payload must be a finite mass >= 0 kg, got " +
                                format_number(s.payload));
  require_positive("duration", duration, " of seconds");
  if (duration > trajectory.duration() * (1.0 + 1e-12) + kTimeTolerance)
    throw std::invalid_argument("simulate fails: duration " + format_number(duration) +
                                " s is longer than the trajectory (" +
                                format_number(trajectory.duration()) + " s)");
  require_positive("gain_rate", s.gain_rate, " (Hz)");
  require_positive("control_rate", s.control_rate, " (Hz)");
  require_positive("output_dt", s.output_dt, " of seconds");
  require_positive("rtol", s.rtol, "");
  require_positive("atol", s.atol, "");
  if (!(s.atol_velocity >= 0.0) || !std::isfinite(s.atol_velocity))
    throw std::invalid_argument(
        "simulate fails: atol_velocity must be >= 0 (0: atol / 1 ms), got " +
        format_number(s.atol_velocity));
  if (s.max_steps <= 0) throw std::invalid_argument("simulate fails: max_steps must be > 0");
  require_positive("max_gain_interval", s.max_gain_interval, " of seconds");
  if (!(s.max_step >= 0.0) || !std::isfinite(s.max_step))
    throw std::invalid_argument(
        "simulate fails: max_step must be a finite number >= 0 (0: unlimited), got " +
        format_number(s.max_step));
  if (!(s.gain_tolerance >= 0.0) || !std::isfinite(s.gain_tolerance))
    throw std::invalid_argument(
        "simulate fails: gain_tolerance must be a finite number >= 0 (0: every gain update "
        "solves), got " +
        format_number(s.gain_tolerance));
  validate_resolution(robot, s, duration);
  validate_plant_options(s);
  if (s.initial_state.size() != 0) {
    if (s.initial_state.size() != 2 * n)
      throw std::invalid_argument("simulate fails: initial_state has size " +
                                  std::to_string(s.initial_state.size()) + ", expected " +
                                  std::to_string(2 * n) + " ([X; X'])");
    if (!s.initial_state.allFinite())
      throw std::invalid_argument("simulate fails: initial_state is not finite");
  }
}

}  // namespace

TimingMode parse_timing_mode(const std::string& name) {
  if (name == "continuous") return TimingMode::kContinuous;
  if (name == "exact") return TimingMode::kExact;
  if (name == "sampled") return TimingMode::kSampled;
  throw std::invalid_argument(
      "simulate fails: timing must be 'continuous', 'exact' or "
      "'sampled', got '" +
      name + "'");
}

std::string to_string(TimingMode mode) {
  switch (mode) {
    case TimingMode::kContinuous:
      return "continuous";
    case TimingMode::kExact:
      return "exact";
    case TimingMode::kSampled:
      return "sampled";
  }
  return "unknown";
}

GainHold parse_gain_hold(const std::string& name) {
  if (name == "zero_order") return GainHold::kZeroOrder;
  if (name == "first_order") return GainHold::kFirstOrder;
  throw std::invalid_argument(
      "simulate fails: gain_hold must be 'zero_order' or 'first_order', got '" + name + "'");
}

std::string to_string(GainHold hold) {
  return hold == GainHold::kFirstOrder ? "first_order" : "zero_order";
}

static SimulationResult run_closed_loop(const Robot& robot, const Trajectory& trajectory,
                                        Controller& controller,
                                        const SimulationSettings& settings) {
  const auto wall_start = Clock::now();
  if (&controller.robot() != &robot &&
      (controller.robot().num_coordinates() != robot.num_coordinates() ||
       controller.robot().num_cables() != robot.num_cables()))
    throw std::invalid_argument(
        "simulate fails: the controller was made for a robot with other "
        "sizes");
  const double T = settings.duration < 0.0 ? trajectory.duration() : settings.duration;
  validate(robot, trajectory, settings, T);
  const int n = robot.num_coordinates();
  const TimingMode mode = settings.timing;

  OutputSchedule outputs(T, settings.output_dt);
  // A controller with internal state is advanced at the gain-update events as well; noise
  // in continuous timing is drawn there: then they happen for any controller.
  const bool noisy =
      settings.measurement_noise_position > 0.0 || settings.measurement_noise_velocity > 0.0;
  const bool noise_updates = mode == TimingMode::kContinuous && noisy;
  // The first-order hold: gain updates at the integrator's steps, no stops (GainHold).
  const bool first_order =
      mode == TimingMode::kContinuous && settings.gain_hold == GainHold::kFirstOrder &&
      controller.has_state_dependent_gain() && !controller.has_internal_state() && !noise_updates;
  GainUpdatePolicy policy;
  policy.first_order_hold = first_order;
  policy.reuse_tolerance = settings.gain_tolerance;
  controller.set_gain_update_policy(policy);
  controller.reset();
  ClosedLoop loop(robot, trajectory, controller, settings);
  Recorder recorder(robot, settings.constraints, outputs.size());
  SimulationResult& result = recorder.result;
  result.controller_name = controller.name();
  result.timing = to_string(mode);
  result.gain_hold = to_string(first_order ? GainHold::kFirstOrder : GainHold::kZeroOrder);

  VectorXd x(2 * n);
  if (settings.initial_state.size() != 0) {
    x = settings.initial_state;
  } else {
    const DesiredMotion& d0 = loop.desired(0.0);
    x << d0.X, d0.Xd;
  }

  CvodeOptions options;
  options.rtol = settings.rtol;
  options.atol = settings.atol;
  options.atol_per_state.resize(2 * n);
  options.atol_per_state.head(n).setConstant(settings.atol);
  options.atol_per_state.tail(n).setConstant(settings.atol_velocity > 0.0
                                                 ? settings.atol_velocity
                                                 : settings.atol / kVelocityTolerancePeriod);
  options.max_steps = settings.max_steps;
  options.interrupt = settings.interrupt;
  options.max_step = settings.max_step;
  if (first_order && !(settings.max_step > 0.0 && settings.max_step < settings.max_gain_interval))
    options.max_step = settings.max_gain_interval;
  CvodeIntegrator integrator(loop, options);

  EventClock clock(settings,
                   !first_order && (controller.has_state_dependent_gain() ||
                                    controller.has_internal_state() || noise_updates),
                   trajectory, T);
  VectorXd tau(robot.num_cables());
  SampleScratch scratch(robot.num_cables());
  // A sample that breaks an active constraint ends the run with stop_on_violation.
  const bool stops = settings.stop_on_violation;

  double t = 0.0;
  handle_events(0.0, x, settings, clock, loop, controller, tau, result.max_spectral_radius);
  if (mode == TimingMode::kExact || first_order) loop.update_gain(0.0, x);
  integrator.restart(0.0, x);
  bool stop = record_due_sample(0.0, x, robot, settings, outputs, loop, recorder, scratch) && stops;

  if (first_order) {
    stop = run_first_order(x, T, robot, settings, clock, outputs, integrator, loop, recorder,
                           scratch, stop);
  }
  while (!first_order && !stop && t < T - kTimeTolerance) {
    const double next_stop = clock.next_stop();
    // Samples before it, interpolated by CVODE.
    while (!stop && outputs.before(next_stop)) {
      const double t_out = outputs.next_time();
      x = integrator.advance(t_out, next_stop);
      stop =
          record_due_sample(t_out, x, robot, settings, outputs, loop, recorder, scratch) && stops;
    }
    if (stop) break;
    x = integrator.advance(next_stop, next_stop);
    t = next_stop;
    bool restart = clock.pass_breakpoint(t);
    if (t < T - kTimeTolerance)
      restart =
          handle_events(t, x, settings, clock, loop, controller, tau, result.max_spectral_radius) ||
          restart;
    if (restart) integrator.restart(t, x);
    stop = record_due_sample(t, x, robot, settings, outputs, loop, recorder, scratch) && stops;
  }

  result.stopped_early = stop && !outputs.done();
  recorder.finish();
  result.gain_update_time = loop.gain_times.statistics();
  result.feedback_time = loop.feedback_times.statistics();
  result.controller = controller.diagnostics();
  result.integrator = integrator.statistics();
  result.wall_time_s = seconds_since(wall_start);
  return result;
}

// Bad settings are std::invalid_argument, found before the run starts; whatever fails once
// it runs is numerical (the model at a singular pose, a non-finite state, a gain): a
// SimulationError that says so, never an "input error" (issue: an overflowing state read
// "evaluate fails: X[0] is not finite", a ValueError, and the CLI called it a usage error).
SimulationResult simulate(const Robot& robot, const Trajectory& trajectory, Controller& controller,
                          const SimulationSettings& settings) {
  if (&controller.robot() != &robot &&
      (controller.robot().num_coordinates() != robot.num_coordinates() ||
       controller.robot().num_cables() != robot.num_cables()))
    throw std::invalid_argument(
        "simulate fails: the controller was made for a robot with other "
        "sizes");
  validate(robot, trajectory, settings,
           settings.duration < 0.0 ? trajectory.duration() : settings.duration);
  if (settings.timing == TimingMode::kExact && controller.has_internal_state())
    throw std::invalid_argument(
        "simulate fails: timing 'exact' has no update events to advance "
        "the " +
        controller.name() +
        " controller's integral or payload estimate; use 'continuous' "
        "or 'sampled'");
  try {
    return run_closed_loop(robot, trajectory, controller, settings);
  } catch (const SimulationError&) {
    throw;
  } catch (const Interrupted&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::exception& error) {
    throw SimulationError(std::string("simulate fails: the run failed numerically: ") +
                          error.what());
  }
}

SimulationResult simulate(const Robot& robot, const Trajectory& trajectory,
                          const ControllerSettings& controller_settings,
                          const SimulationSettings& settings) {
  const auto start = Clock::now();
  std::unique_ptr<Controller> controller = make_controller(robot, controller_settings);
  SimulationResult result = simulate(robot, trajectory, *controller, settings);
  result.wall_time_s = seconds_since(start);
  return result;
}

SimulationResult simulate(const Robot& plant, const Robot& model, const Trajectory& trajectory,
                          const ControllerSettings& controller_settings,
                          const SimulationSettings& settings) {
  if (model.num_bodies() != plant.num_bodies() || model.num_cables() != plant.num_cables())
    throw std::invalid_argument(
        "simulate fails: the controller's model robot '" + model.description().name + "' has " +
        std::to_string(model.num_bodies()) + " bodies and " + std::to_string(model.num_cables()) +
        " cables, the plant '" + plant.description().name + "' has " +
        std::to_string(plant.num_bodies()) + " bodies and " + std::to_string(plant.num_cables()));
  const auto start = Clock::now();
  std::unique_ptr<Controller> controller = make_controller(model, controller_settings);
  SimulationResult result = simulate(plant, trajectory, *controller, settings);
  result.wall_time_s = seconds_since(start);
  return result;
}

// ---- sample table, CSV --------------------------------------------------------------------

std::vector<std::string> sample_column_names(const Robot& robot) {
  static const char* kCoordinates[6] = {"x", "y", "z", "psi", "theta", "phi"};
  const RobotDescription& d = robot.description();
  std::vector<std::string> coordinate_names, cable_names;
  for (const Body& body : d.bodies)
    for (const char* c : kCoordinates) coordinate_names.push_back(body.name + "." + c);
  for (const Cable& cable : d.cables) cable_names.push_back(cable.name);
  std::vector<std::string> names{"t"};
  for (const char* group : {"X", "Xd", "X_desired"})
    for (const auto& c : coordinate_names) names.push_back(std::string(group) + "[" + c + "]");
  for (const char* group : {"torque", "tension", "motor_speed", "torque_margin"})
    for (const auto& c : cable_names) names.push_back(std::string(group) + "[" + c + "]");
  for (const char* extra : {"min_tension", "min_tension_cable", "min_cable_distance",
                            "cable_pair_a", "cable_pair_b", "position_error"})
    names.push_back(extra);
  return names;
}

Eigen::MatrixXd sample_table(const SimulationResult& r) {
  const Eigen::Index N = r.t.size();
  const Eigen::Index n = r.X.cols(), m = r.torques.cols();
  MatrixXd table(N, 1 + 3 * n + 4 * m + 6);
  table.col(0) = r.t;
  table.middleCols(1, n) = r.X;
  table.middleCols(1 + n, n) = r.Xd;
  table.middleCols(1 + 2 * n, n) = r.X_desired;
  table.middleCols(1 + 3 * n, m) = r.torques;
  table.middleCols(1 + 3 * n + m, m) = r.tensions;
  table.middleCols(1 + 3 * n + 2 * m, m) = r.motor_speeds;
  table.middleCols(1 + 3 * n + 3 * m, m) = r.torque_margin;
  const Eigen::Index e = 1 + 3 * n + 4 * m;
  table.col(e) = r.min_tension;
  table.col(e + 1) = r.min_tension_cable.cast<double>();
  table.col(e + 2) = r.min_cable_distance;
  table.col(e + 3) = r.cable_pair.col(0).cast<double>();
  table.col(e + 4) = r.cable_pair.col(1).cast<double>();
  table.col(e + 5) = r.position_error;
  return table;
}

void write_samples_csv(const Robot& robot, const SimulationResult& result,
                       const std::string& path) {
  write_csv_table(path, sample_column_names(robot), sample_table(result));
}

}  // namespace cablerobot
