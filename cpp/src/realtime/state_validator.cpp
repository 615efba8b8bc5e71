#include "cablerobot/realtime/state_validator.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <stdexcept>
#include <string>

#include "cablerobot/base/format.hpp"

namespace cablerobot::realtime {

namespace {

constexpr double kPi = 3.14159265358979323846;

const char* const kAxes[6] = {"x", "y", "z", "psi", "theta", "phi"};

}  // namespace

const char* to_string(Refusal reason) {
  switch (reason) {
    case Refusal::kTimeRange:
      return "time range";
    case Refusal::kTimeBackward:
      return "time backward";
    case Refusal::kTimeJump:
      return "time jump";
    case Refusal::kPose:
      return "pose";
    case Refusal::kSpeed:
      return "speed";
    case Refusal::kController:
      return "controller";
  }
  return "unknown";
}

StateValidator::StateValidator(const Robot& robot, double trajectory_duration, double max_time_step,
                               double speed_factor)
    : robot_(robot),
      duration_(trajectory_duration),
      max_time_step_(max_time_step),
      speed_factor_(speed_factor),
      max_speed_(robot.num_cables()),
      speeds_(Eigen::VectorXd::Zero(robot.num_cables())),
      accepted_speeds_(Eigen::VectorXd::Zero(robot.num_cables())),
      limits_(Eigen::VectorXd::Zero(robot.num_cables())),
      ws_(robot.make_workspace()) {
  if (!(max_time_step > 0.0) || !std::isfinite(max_time_step))
    throw std::invalid_argument(
        "StateValidator fails: max_time_step must be a finite time > 0 s, "
        "got " +
        format_number(max_time_step));
  if (!(speed_factor > 0.0) || !std::isfinite(speed_factor))
    throw std::invalid_argument(
        "StateValidator fails: speed_factor must be a finite number > 0, got " +
        format_number(speed_factor));
  robot.reach_box(lower_, upper_);
  for (int k = 0; k < robot.num_cables(); ++k)
    max_speed_(k) = speed_factor * robot.description().cables[k].motor.free_speed;
}

bool StateValidator::check(std::uint32_t sequence, double t,
                           const Eigen::Ref<const Eigen::VectorXd>& x, RefusalRecord& record) {
  const int n = robot_.num_coordinates();
  const auto refuse = [&](Refusal reason, int index, double value, double bound) {
    record.reason = reason;
    record.sequence = sequence;
    record.time = t;
    record.index = index;
    record.value = value;
    record.bound = bound;
    return false;
  };
  // Comparisons are written so that a NaN fails them.
  if (!has_accepted_) {
    if (!(t >= 0.0 && t <= duration_)) return refuse(Refusal::kTimeRange, -1, t, duration_);
  } else {
    if (!(t >= last_time_)) return refuse(Refusal::kTimeBackward, -1, t, last_time_);
    if (!(t - last_time_ <= max_time_step_)) return refuse(Refusal::kTimeJump, -1, t, last_time_);
  }
  for (int b = 0; b < robot_.num_bodies(); ++b) {
    for (int i = 0; i < 3; ++i) {
      const double p = x(6 * b + i);
      if (!(p >= lower_(i))) return refuse(Refusal::kPose, 6 * b + i, p, lower_(i));
      if (!(p <= upper_(i))) return refuse(Refusal::kPose, 6 * b + i, p, upper_(i));
    }
    for (int i = 3; i < 6; ++i) {
      const double a = x(6 * b + i);
      if (!(std::abs(a) <= kPi)) return refuse(Refusal::kPose, 6 * b + i, a, kPi);
    }
  }
  try {
    robot_.motor_speeds(x.head(n), x.tail(n), ws_, speeds_);
  } catch (const std::exception&) {  // a zero-length segment: no direction, no such pose
    return refuse(Refusal::kPose, -1, 0.0, 0.0);
  }
  for (int k = 0; k < robot_.num_cables(); ++k) {
    if (!(std::abs(speeds_(k)) <= max_speed_(k)))
      return refuse(Refusal::kSpeed, k, speeds_(k), max_speed_(k));
  }
  return true;
}

void StateValidator::accept(double t) {
  has_accepted_ = true;
  last_time_ = t;
  accepted_speeds_ = speeds_;
}

int StateValidator::limit(const Eigen::Ref<const Eigen::VectorXd>& speeds,
                          Eigen::Ref<Eigen::VectorXd> tau, double& excess) {
  robot_.torque_limits(speeds, limits_);
  int replaced = 0;
  excess = 0.0;
  for (Eigen::Index k = 0; k < tau.size(); ++k) {
    const double bound = std::max(limits_(k), 0.0);
    if (std::abs(tau(k)) > bound) {
      excess = std::max(excess, std::abs(tau(k)) - bound);
      tau(k) = tau(k) > 0.0 ? bound : -bound;
      ++replaced;
    }
  }
  return replaced;
}

std::string describe(const RefusalRecord& r, const StateValidator& v) {
  const std::string t = format_number(r.time);
  switch (r.reason) {
    case Refusal::kTimeRange:
      return "its time " + t + " s is outside the desired motion [0, " + format_number(r.bound) +
             "] s (the first state)";
    case Refusal::kTimeBackward:
      return "its time " + t +
             " s is earlier than the last accepted state's (t = " + format_number(r.bound) + " s)";
    case Refusal::kTimeJump:
      return "its time " + t + " s is " + format_number(r.time - r.bound) +
             " s after the last accepted state's (t = " + format_number(r.bound) +
             " s), more than the largest step of " + format_number(v.max_time_step()) + " s";
    case Refusal::kPose: {
      if (r.index < 0) return "the model has no cable directions there (a zero-length segment)";
      const auto& bodies = v.robot().description().bodies;
      const std::string name = "X[" + bodies[static_cast<std::size_t>(r.index / 6)].name + "." +
                               kAxes[r.index % 6] + "]";
      if (r.index % 6 >= 3) return name + " = " + format_number(r.value) + " rad is beyond +-pi";
      return name + " = " + format_number(r.value) + " m is outside the reach box [" +
             format_number(v.reach_lower()(r.index % 6)) + ", " +
             format_number(v.reach_upper()(r.index % 6)) + "] m";
    }
    case Refusal::kSpeed:
      return "motor " + std::to_string(r.index) + " ('" +
             v.robot().description().cables[static_cast<std::size_t>(r.index)].name +
             "') turns at " + format_number(r.value) + " rad/s, more than " +
             format_number(r.bound) + " rad/s (" + format_number(v.speed_factor()) +
             " x its no-load speed)";
    case Refusal::kController:
      return "the controller failed there";
  }
  return "unknown";
}

}  // namespace cablerobot::realtime
