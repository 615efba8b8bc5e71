#include "cablerobot/simulation/constraints.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "cablerobot/base/format.hpp"
#include "cablerobot/simulation/simulator.hpp"

namespace cablerobot {

namespace {

// Names in kAllConstraints order.
constexpr const char* kNames[kNumConstraints] = {"torque", "accuracy", "tension", "interference"};
constexpr const char* kLimitNames[kNumConstraints] = {"torque_envelope", "max_tracking_error",
                                                      "min_tension", "min_cable_distance"};

int index_of(Constraint constraint) { return static_cast<int>(constraint); }

}  // namespace

std::string to_string(Constraint constraint) { return kNames[index_of(constraint)]; }

std::string limit_name(Constraint constraint) { return kLimitNames[index_of(constraint)]; }

Constraint parse_constraint(const std::string& name) {
  for (Constraint c : kAllConstraints)
    if (to_string(c) == name) return c;
  throw std::invalid_argument(
      "parse_constraint fails: expected 'torque', 'accuracy', 'tension' or 'interference', got '" +
      name + "'");
}

bool Constraints::is_active(Constraint constraint) const {
  const bool active[kNumConstraints] = {torque, accuracy, tension, interference};
  return active[index_of(constraint)];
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

ConstraintReports evaluate_constraints(const SimulationResult& samples,
                                       const Constraints& constraints, const Limits& robot_limits) {
  const SimulationResult& r = samples;
  const Eigen::Index N = r.t.size();
  if (N == 0) throw std::invalid_argument("evaluate_constraints fails: no samples");
  const Eigen::Index rows[] = {r.torque_margin.rows(), r.position_error.size(), r.tensions.rows(),
                               r.min_cable_distance.size(), r.cable_pair.rows()};
  for (Eigen::Index k : rows)
    if (k != N)
      throw std::invalid_argument("evaluate_constraints fails: an array has " + std::to_string(k) +
                                  " rows, t has " + std::to_string(N));
  if (r.torque_margin.cols() == 0 || r.tensions.cols() == 0 || r.cable_pair.cols() != 2)
    throw std::invalid_argument(
        "evaluate_constraints fails: torque_margin and tensions need a column per motor, "
        "cable_pair two columns");
  ConstraintMonitor monitor(constraints, robot_limits, static_cast<int>(N));
  for (Eigen::Index k = 0; k < N; ++k) {
    ConstraintSample s;
    s.time = r.t(k);
    s.torque_margin = r.torque_margin.row(k).minCoeff(&s.motor);
    s.position_error = r.position_error(k);
    s.tension = r.tensions.row(k).minCoeff(&s.cable);
    s.cable_distance = r.min_cable_distance(k);
    s.cable_a = r.cable_pair(k, 0);
    s.cable_b = r.cable_pair(k, 1);
    monitor.add(static_cast<int>(k), s);
  }
  monitor.finish();
  return monitor.reports();
}

}  // namespace cablerobot
