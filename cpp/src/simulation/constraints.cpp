#include "cablerobot/simulation/constraints.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "cablerobot/model/format.hpp"

namespace cablerobot {

std::string to_string(Constraint constraint) {
  switch (constraint) {
    case Constraint::kTorque:
      return "torque";
    case Constraint::kAccuracy:
      return "accuracy";
    case Constraint::kTension:
      return "tension";
    case Constraint::kInterference:
      return "interference";
  }
  return "unknown";
}

std::string limit_name(Constraint constraint) {
  switch (constraint) {
    case Constraint::kTorque:
      return "torque_envelope";
    case Constraint::kAccuracy:
      return "max_tracking_error";
    case Constraint::kTension:
      return "min_tension";
    case Constraint::kInterference:
      return "min_cable_distance";
  }
  return "unknown";
}

Constraint parse_constraint(const std::string& name) {
  for (Constraint c : kAllConstraints)
    if (to_string(c) == name) return c;
  throw std::invalid_argument(
      "parse_constraint fails: expected 'torque', 'accuracy', 'tension' "
      "or 'interference', got '" +
      name + "'");
}

bool Constraints::is_active(Constraint constraint) const {
  switch (constraint) {
    case Constraint::kTorque:
      return torque;
    case Constraint::kAccuracy:
      return accuracy;
    case Constraint::kTension:
      return tension;
    case Constraint::kInterference:
      return interference;
  }
  return false;
}

Limits Constraints::resolve(const Limits& robot) const {
  Limits l = robot;
  if (max_tracking_error) l.max_tracking_error = *max_tracking_error;
  if (min_tension) l.min_tension = *min_tension;
  if (min_cable_distance) l.min_cable_distance = *min_cable_distance;
  return l;
}

void Constraints::validate() const {
  if (max_tracking_error && !(std::isfinite(*max_tracking_error) && *max_tracking_error > 0.0))
    throw std::invalid_argument(
        "Constraints fails: max_tracking_error must be finite and > 0 m, got " +
        format_number(*max_tracking_error));
  if (min_tension && !std::isfinite(*min_tension))
    throw std::invalid_argument("Constraints fails: min_tension must be finite, got " +
                                format_number(*min_tension));
  if (min_cable_distance && !(std::isfinite(*min_cable_distance) && *min_cable_distance >= 0.0))
    throw std::invalid_argument(
        "Constraints fails: min_cable_distance must be finite and >= 0 m, got " +
        format_number(*min_cable_distance));
}

double ConstraintReport::excess() const {
  // The margin is value - limit for the lower bounds and limit - value for the error bound.
  return constraint == Constraint::kAccuracy ? worst.value - limit : limit - worst.value;
}

ConstraintMonitor::ConstraintMonitor(const Constraints& constraints, const Limits& robot_limits,
                                     int capacity) {
  constraints.validate();
  const Limits limits = constraints.resolve(robot_limits);
  const double inf = std::numeric_limits<double>::infinity();
  for (int k = 0; k < kNumConstraints; ++k) {
    ConstraintReport& r = reports_[k];
    r.constraint = kAllConstraints[k];
    r.active = constraints.is_active(r.constraint);
    r.margin.resize(capacity);
    r.worst.value = r.constraint == Constraint::kAccuracy ? -inf : inf;
  }
  reports_[0].limit = 0.0;
  reports_[1].limit = limits.max_tracking_error;
  reports_[2].limit = limits.min_tension;
  reports_[3].limit = limits.min_cable_distance;
}

const ConstraintReport* ConstraintMonitor::add(int row, const ConstraintSample& s) {
  if (row != rows_ || row >= reports_[0].margin.size())
    throw std::invalid_argument("ConstraintMonitor::add fails: sample " + std::to_string(row) +
                                " out of order or beyond the capacity");
  rows_ = row + 1;
  // Per constraint: the sample's value, where, and its margin (>= 0 satisfied).
  const WorstSample samples[kNumConstraints] = {{s.torque_margin, s.time, s.motor, -1},
                                                {s.position_error, s.time, -1, -1},
                                                {s.tension, s.time, s.cable, -1},
                                                {s.cable_distance, s.time, s.cable_a, s.cable_b}};
  const ConstraintReport* broken = nullptr;
  for (int k = 0; k < kNumConstraints; ++k) {
    ConstraintReport& r = reports_[k];
    const WorstSample& v = samples[k];
    const bool upper = r.constraint == Constraint::kAccuracy;
    const double margin = upper ? r.limit - v.value : v.value - r.limit;
    r.margin(row) = margin;
    if (upper ? v.value > r.worst.value : v.value < r.worst.value) r.worst = v;
    if (margin < 0.0) {
      if (!r.violated) {
        r.violated = true;
        r.first_violation = v;
      }
      if (r.active && broken == nullptr) broken = &r;
    }
  }
  return broken;
}

void ConstraintMonitor::finish() {
  for (ConstraintReport& r : reports_) r.margin.conservativeResize(rows_);
}

ConstraintReports evaluate_constraints(const Eigen::Ref<const Eigen::VectorXd>& t,
                                       const Eigen::Ref<const Eigen::MatrixXd>& torque_margin,
                                       const Eigen::Ref<const Eigen::VectorXd>& position_error,
                                       const Eigen::Ref<const Eigen::MatrixXd>& tensions,
                                       const Eigen::Ref<const Eigen::VectorXd>& min_cable_distance,
                                       const Eigen::Ref<const Eigen::MatrixXi>& cable_pair,
                                       const Constraints& constraints, const Limits& robot_limits) {
  const Eigen::Index N = t.size();
  auto require_rows = [N](const char* name, Eigen::Index rows) {
    if (rows != N)
      throw std::invalid_argument(std::string("evaluate_constraints fails: ") + name + " has " +
                                  std::to_string(rows) + " rows, t has " + std::to_string(N));
  };
  require_rows("torque_margin", torque_margin.rows());
  require_rows("position_error", position_error.size());
  require_rows("tensions", tensions.rows());
  require_rows("min_cable_distance", min_cable_distance.size());
  require_rows("cable_pair", cable_pair.rows());
  if (N == 0) throw std::invalid_argument("evaluate_constraints fails: no samples");
  if (torque_margin.cols() == 0 || tensions.cols() == 0 || cable_pair.cols() != 2)
    throw std::invalid_argument(
        "evaluate_constraints fails: torque_margin and tensions need a column per motor, "
        "cable_pair two columns");
  ConstraintMonitor monitor(constraints, robot_limits, static_cast<int>(N));
  for (Eigen::Index k = 0; k < N; ++k) {
    ConstraintSample s;
    s.time = t(k);
    s.torque_margin = torque_margin.row(k).minCoeff(&s.motor);
    s.position_error = position_error(k);
    s.tension = tensions.row(k).minCoeff(&s.cable);
    s.cable_distance = min_cable_distance(k);
    s.cable_a = cable_pair(k, 0);
    s.cable_b = cable_pair(k, 1);
    monitor.add(static_cast<int>(k), s);
  }
  monitor.finish();
  return monitor.reports();
}

}  // namespace cablerobot
