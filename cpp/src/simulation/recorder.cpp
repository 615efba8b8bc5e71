// The records of a run (recorder.hpp).
#include "recorder.hpp"

#include <limits>
#include <type_traits>

namespace cablerobot::simulator_detail {

Recorder::Recorder(const Robot& robot, const Constraints& constraints, int capacity)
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

bool Recorder::record(int row, double t, const VectorXd& x, const DesiredMotion& desired,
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

void Recorder::record_clipping(int row, double t, const VectorXd& clipping) {
  SimulationResult& r = result;
  r.torque_clipping.row(row) = clipping.transpose();
  int motor = 0;
  const double worst = clipping.cwiseAbs().maxCoeff(&motor);
  if (!(worst > 0.0)) return;
  TorqueClippingSummary& summary = r.torque_clipping_summary;
  if (summary.clipped_samples++ == 0) summary.first_time = t;
  if (worst > summary.max.value) summary.max = {worst, t, motor, -1};
}

void Recorder::finish() {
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

}  // namespace cablerobot::simulator_detail
