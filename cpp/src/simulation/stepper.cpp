#include "cablerobot/simulation/stepper.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "cablerobot/base/format.hpp"

namespace cablerobot {

HeldTorquePlant::HeldTorquePlant(const Robot& robot, double payload)
    : tau(Eigen::VectorXd::Zero(robot.num_cables())),
      robot_(robot),
      payload_(payload),
      n_(robot.num_coordinates()),
      ws_(robot.make_workspace()),
      xdd_(Eigen::VectorXd::Zero(n_)) {}

void HeldTorquePlant::rhs(double, const Eigen::Ref<const Eigen::VectorXd>& y,
                          Eigen::Ref<Eigen::VectorXd> ydot) {
  robot_.evaluate(y.head(n_), y.tail(n_), payload_, ws_);
  robot_.forward_dynamics(ws_, tau, xdd_);
  ydot.head(n_) = y.tail(n_);
  ydot.tail(n_) = xdd_;
}

namespace {

constexpr const char* kFails = "ClosedLoopStepper fails: ";

[[noreturn]] void bad(const std::string& what) { throw std::invalid_argument(kFails + what); }

double checked_rate(double rate) {
  if (!(rate > 0.0) || !std::isfinite(rate) || rate > 1e7)
    bad("control_rate must be > 0 Hz and at most 1e7 Hz, got " + format_number(rate));
  return rate;
}

long checked_steps(double duration, double rate) {
  if (!(duration > 0.0) || !std::isfinite(duration))
    bad("duration must be > 0 s, got " + format_number(duration));
  const double steps = std::floor(duration * rate + 1e-9);
  if (!(steps >= 1.0) || steps > 1e8)
    bad("duration " + format_number(duration) + " s at " + format_number(rate) + " Hz gives " +
        format_number(steps) + " steps, expected 1 to 1e8");
  return static_cast<long>(steps);
}

CvodeOptions integrator_options(const StepperSettings& s, int n) {
  if (!(s.atol_velocity >= 0.0) || !std::isfinite(s.atol_velocity))
    bad("atol_velocity must be >= 0, got " + format_number(s.atol_velocity));
  CvodeOptions options;
  options.rtol = s.rtol;
  options.atol = s.atol;
  options.max_steps = s.max_steps;
  // As the simulator: the velocities' tolerance atol / 1 ms unless given.
  options.atol_per_state.resize(2 * n);
  options.atol_per_state.head(n).setConstant(s.atol);
  options.atol_per_state.tail(n).setConstant(s.atol_velocity > 0.0 ? s.atol_velocity
                                                                   : s.atol / 1e-3);
  options.context = "ClosedLoopStepper";
  return options;
}

void check_mass(const char* name, double value) {
  if (!(value >= 0.0) || !std::isfinite(value))
    bad(std::string(name) + " must be a finite mass >= 0 kg, got " + format_number(value));
}

}  // namespace

ClosedLoopStepper::ClosedLoopStepper(const Robot& robot, TrajectoryPtr trajectory,
                                     const ControllerSettings& controller,
                                     const StepperSettings& settings)
    : robot_(robot),
      trajectory_(std::move(trajectory)),
      controller_settings_(controller),
      settings_(settings),
      n_(robot_.num_coordinates()),
      m_(robot_.num_cables()),
      h_(1.0 / checked_rate(settings.control_rate)),
      num_steps_(0),
      plant_ws_(robot_.make_workspace()),
      plant_(robot_, 0.0),
      interference_(robot_.description()),
      points_(interference_.num_points()),
      desired_(n_),
      x_(Eigen::VectorXd::Zero(2 * n_)),
      desired_state_(Eigen::VectorXd::Zero(2 * n_)),
      tau_(Eigen::VectorXd::Zero(m_)),
      tau_controller_(Eigen::VectorXd::Zero(m_)),
      speeds_(Eigen::VectorXd::Zero(m_)),
      tensions_(Eigen::VectorXd::Zero(m_)),
      limits_(Eigen::VectorXd::Zero(m_)),
      acceleration_(Eigen::VectorXd::Zero(n_)) {
  if (!trajectory_) bad("no trajectory");
  if (trajectory_->num_coordinates() != n_)
    bad("the trajectory has " + std::to_string(trajectory_->num_coordinates()) +
        " coordinates, the robot " + std::to_string(n_));
  const double duration = settings.duration < 0.0 ? trajectory_->duration() : settings.duration;
  num_steps_ = checked_steps(duration, settings.control_rate);
  settings_.constraints.validate();
  resolved_limits_ = settings_.constraints.resolve(robot_.description().limits);
  check_mass("model_payload", controller_settings_.model_payload);
  controller_ = make_controller(robot_, controller_settings_);
  if (controller_->has_internal_state())
    bad("the controller keeps an internal state (integral action or payload estimator), which "
        "a step with an outside torque cannot advance consistently; use one without");
  integrator_ = std::make_unique<CvodeIntegrator>(plant_, integrator_options(settings_, n_));
}

void ClosedLoopStepper::evaluate_desired(double t) {
  desired_.t = t;
  trajectory_->evaluate(t, desired_.X, desired_.Xd, desired_.Xdd);
  desired_state_.head(n_) = desired_.X;
  desired_state_.tail(n_) = desired_.Xd;
}

void ClosedLoopStepper::reset(const Eigen::Ref<const Eigen::VectorXd>& x0, double payload,
                              double model_payload) {
  check_mass("payload", payload);
  check_mass("model_payload", model_payload);
  if (x0.size() != 0 && x0.size() != 2 * n_)
    bad("the initial state has " + std::to_string(x0.size()) + " values, expected " +
        std::to_string(2 * n_) + " ([X; X']) or none");
  if (!x0.allFinite()) bad("the initial state is not finite");
  if (model_payload != controller_settings_.model_payload) {
    controller_settings_.model_payload = model_payload;
    controller_ = make_controller(robot_, controller_settings_);
  } else {
    controller_->reset();
  }
  payload_ = payload;
  plant_.set_payload(payload);
  k_ = 0;
  evaluate_desired(0.0);
  if (x0.size() == 0)
    x_ = desired_state_;
  else
    x_ = x0;
  tau_.setZero();
  tau_controller_.setZero();
  monitor_ = std::make_unique<ConstraintMonitor>(settings_.constraints, robot_.description().limits,
                                                 static_cast<int>(num_steps_));
  outcome_ = StepOutcome{};
}

const StepOutcome& ClosedLoopStepper::step(const Eigen::Ref<const Eigen::VectorXd>& input,
                                           bool residual) {
  if (!monitor_) throw std::logic_error("ClosedLoopStepper::step fails: reset() first");
  if (input.size() != m_)
    bad("the input has " + std::to_string(input.size()) + " values, expected one per motor (" +
        std::to_string(m_) + ")");
  if (!input.allFinite()) bad("the input is not finite");
  if (k_ >= num_steps_)
    bad("the episode ended at t = " + format_number(time()) + " s (" + std::to_string(num_steps_) +
        " steps); reset() first");
  const double t = time();
  // desired_ holds the desired motion at t (reset or the previous step).
  if (residual) {
    if (controller_->has_state_dependent_gain()) controller_->update_gain(t, x_);
    controller_->torques(desired_, x_, tau_controller_);
    tau_ = tau_controller_ + input;
  } else {
    tau_controller_.setZero();
    tau_ = input;
  }

  // The sample (t_k, x_k, tau_k): the quantities the constraints bound, as the simulator's
  // recorder computes them.
  const auto X = x_.head(n_);
  robot_.evaluate(X, x_.tail(n_), payload_, plant_ws_);
  robot_.forward_dynamics(plant_ws_, tau_, acceleration_);
  robot_.motor_speeds(plant_ws_, speeds_);
  robot_.tensions_from_torques(plant_ws_, acceleration_, tau_, tensions_);
  robot_.torque_limits(speeds_, limits_);
  ConstraintSample& s = outcome_.sample;
  s.time = t;
  s.torque_margin = limits_(0) - std::abs(tau_(0));
  s.motor = 0;
  for (int i = 1; i < m_; ++i) {
    const double margin = limits_(i) - std::abs(tau_(i));
    if (margin < s.torque_margin) {
      s.torque_margin = margin;
      s.motor = i;
    }
  }
  const int ee = 6 * robot_.description().end_effector;
  s.position_error = (X.segment<3>(ee) - desired_.X.segment<3>(ee)).norm();
  s.tension = tensions_.minCoeff(&s.cable);
  waypoint_positions(robot_.description(), X, points_);
  const CableClearance clearance = interference_.closest(points_);
  s.cable_distance = clearance.distance;
  s.cable_a = clearance.cable_a;
  s.cable_b = clearance.cable_b;
  const ConstraintReport* broken = monitor_->add(static_cast<int>(k_), s);
  outcome_.broken.reset();
  outcome_.limit = 0.0;
  if (broken != nullptr) {
    outcome_.broken = broken->constraint;
    outcome_.limit = broken->limit;
  }

  // tau_k held over [t_k, t_k+1].
  const double t_next = static_cast<double>(k_ + 1) * h_;
  plant_.tau = tau_;
  if (settings_.restart_at_steps || k_ == 0) integrator_->restart(t, x_);
  x_ = integrator_->advance(t_next, t_next);
  ++k_;
  evaluate_desired(t_next);
  return outcome_;
}

const ConstraintReports& ClosedLoopStepper::reports() const {
  if (!monitor_) throw std::logic_error("ClosedLoopStepper::reports fails: reset() first");
  return monitor_->reports();
}

}  // namespace cablerobot
