// The closed loop as an ODE, the motors' saturation and the stability check of the sampled
// loop (closed_loop.hpp).
#include "closed_loop.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <unsupported/Eigen/MatrixFunctions>

#include "cablerobot/base/format.hpp"
#include "cablerobot/simulation/simulation_error.hpp"
#include "simulator_common.hpp"

namespace cablerobot::simulator_detail {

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

ClosedLoop::ClosedLoop(const Robot& robot, const Trajectory& trajectory, Controller& controller,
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

void ClosedLoop::rhs(double t, const Eigen::Ref<const VectorXd>& y, Eigen::Ref<VectorXd> ydot) {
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

const DesiredMotion& ClosedLoop::desired(double t) {
  if (!desired_valid_ || desired_.t != t) {
    trajectory_.evaluate(t, desired_.X, desired_.Xd, desired_.Xdd);
    desired_.t = t;
    desired_valid_ = true;
  }
  return desired_;
}

void ClosedLoop::feedback(double t, const Eigen::Ref<const VectorXd>& y, Eigen::Ref<VectorXd> tau) {
  const DesiredMotion& d = desired(t);
  const auto start = Clock::now();
  controller_.torques(d, y, tau);
  feedback_times.add(seconds_since(start));
}

void ClosedLoop::update_gain(double t, const Eigen::Ref<const VectorXd>& y) {
  if (!controller_.has_state_dependent_gain()) return;
  const auto start = Clock::now();
  controller_.update_gain(t, y);
  gain_times.add(seconds_since(start));
}

void ClosedLoop::control_update(double t, const Eigen::Ref<const VectorXd>& y, bool gain_due,
                                const AppliedTorques* applied) {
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

void ClosedLoop::plant_acceleration(const Eigen::Ref<const VectorXd>& y,
                                    const Eigen::Ref<const VectorXd>& tau,
                                    Eigen::Ref<VectorXd> Xdd) {
  robot_.evaluate(y.head(n_), y.tail(n_), settings_.payload, plant_);
  robot_.forward_dynamics(plant_, tau, Xdd);
}

const AppliedTorques* ClosedLoop::close_interval(const VectorXd& x) {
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

void ClosedLoop::open_interval(const VectorXd& x) {
  if (!track_applied_) return;
  deliver(held_tau_, x);
  open_start_ = delivered_;
  interval_open_ = true;
}

void ClosedLoop::hold_computed_torques(const VectorXd& tau) {
  if (!settings_.computation_delay) {
    held_tau_ = tau;
    return;
  }
  held_tau_ = computed_any_ ? pending_tau_ : tau;
  pending_tau_ = tau;
  computed_any_ = true;
}

void ClosedLoop::apply(const VectorXd& commanded, VectorXd& applied, VectorXd& clipping) {
  if (settings_.saturate_motors) {
    saturate(robot_, plant_, commanded, applied, speeds_, limits_);
    clipping = commanded - applied;
  } else {
    applied = commanded;
    clipping.setZero();
  }
}

void ClosedLoop::deliver(const VectorXd& commanded, const VectorXd& x) {
  if (settings_.saturate_motors) {
    robot_.evaluate(x.head(n_), x.tail(n_), settings_.payload, plant_);
    saturate(robot_, plant_, commanded, delivered_, speeds_, limits_);
  } else {
    delivered_ = commanded;
  }
}

namespace {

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

}  // namespace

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

}  // namespace cablerobot::simulator_detail
