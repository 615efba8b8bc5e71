// The constraints of a run: the recorder's reports against the stored samples evaluated
// independently, and stop_on_violation per constraint: a run stops at the first violation of
// the active constraint only (the inactive ones, broken from the start, do not stop it), with
// the same reports as the full run up to that sample.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/simulation/constraints.hpp"
#include "cablerobot/simulation/simulator.hpp"
#include "cablerobot/trajectory/trajectory.hpp"

namespace cablerobot {
namespace {

using Eigen::VectorXd;

// Open loop with an exact model on the paper's path: fast and deterministic.
SimulationResult run(const Robot& robot, const Constraints& constraints, bool stop,
                     double duration = 1.0) {
  SimulationSettings s;
  s.payload = 0.5;  // the model's payload too: an exact model
  s.duration = duration;
  s.output_dt = 2e-3;
  s.constraints = constraints;
  s.stop_on_violation = stop;
  return simulate(robot, *make_paper_path(robot, PaperPathSettings{}),
                  ControllerSettings{ControllerType::kOpenLoop, s.payload}, s);
}

// Only `active` applies; the other three have limits broken from the first samples on.
Constraints only(Constraint active) {
  Constraints c;
  c.torque = active == Constraint::kTorque;
  c.accuracy = active == Constraint::kAccuracy;
  c.tension = active == Constraint::kTension;
  c.interference = active == Constraint::kInterference;
  c.max_tracking_error = 1e-15;
  c.min_tension = 1e6;
  c.min_cable_distance = 10.0;
  return c;
}

const ConstraintReport& report(const SimulationResult& r, Constraint c) {
  return r.constraints[static_cast<int>(c)];
}

// The worst value, first violation and margins of the samples, computed here from the stored
// arrays (not with the monitor).
void expect_matches_samples(const SimulationResult& r, const ConstraintReport& rep) {
  const Eigen::Index N = r.t.size();
  ASSERT_EQ(rep.margin.size(), N);
  // The bounded quantity of each sample, in kAllConstraints order.
  const VectorXd values[kNumConstraints] = {r.torque_margin.rowwise().minCoeff(), r.position_error,
                                            r.tensions.rowwise().minCoeff(), r.min_cable_distance};
  const VectorXd& value = values[static_cast<int>(rep.constraint)];
  const bool upper = rep.constraint == Constraint::kAccuracy;
  const VectorXd margin = upper ? VectorXd((rep.limit - value.array()).matrix())
                                : VectorXd((value.array() - rep.limit).matrix());
  EXPECT_EQ((margin - rep.margin).cwiseAbs().maxCoeff(), 0.0) << to_string(rep.constraint);
  Eigen::Index worst = 0;
  if (upper) value.maxCoeff(&worst);
  if (!upper) value.minCoeff(&worst);
  EXPECT_EQ(rep.worst.value, value(worst));
  EXPECT_EQ(rep.worst.time, r.t(worst));
  Eigen::Index first = 0;
  while (first < N && margin(first) >= 0.0) ++first;
  EXPECT_EQ(rep.violated, first < N);
  if (first < N) EXPECT_EQ(rep.first_violation.time, r.t(first));
}

// A robot whose motors reach their free speed just above the path's top motor speed, so that
// the torque envelope closes mid-path (the stock motors keep a wide margin there).
Robot slow_motor_robot() {
  const Robot stock = load_robot("dual_stage");
  const SimulationResult reference = run(stock, Constraints{}, false);
  RobotDescription d = stock.description();
  const double top = reference.motor_speeds.cwiseAbs().maxCoeff();
  for (Cable& cable : d.cables) cable.motor.free_speed = 1.02 * top;
  return Robot(d);
}

void expect_stops_at_first_violation_of(const Robot& robot, Constraint active,
                                        const Constraints& constraints, double duration = 1.0) {
  SCOPED_TRACE(to_string(active));
  const SimulationResult full = run(robot, constraints, false, duration);
  const ConstraintReport& rep = report(full, active);
  ASSERT_TRUE(rep.violated);
  ASSERT_GT(rep.first_violation.time, 0.05);  // mid-run, not at the first sample
  ASSERT_LT(rep.first_violation.time, duration - 0.01);
  for (const ConstraintReport& r : full.constraints) {
    EXPECT_EQ(r.active, r.constraint == active);
    expect_matches_samples(full, r);
    // The inactive ones with limits set to be broken are broken before (from the first
    // samples on) and do not count.
    if (r.constraint != active && r.constraint != Constraint::kTorque) {
      EXPECT_TRUE(r.violated);
      EXPECT_LT(r.first_violation.time, rep.first_violation.time);
    }
  }
  ASSERT_TRUE(full.has_violation);
  EXPECT_EQ(full.violation.constraint, active);
  EXPECT_EQ(full.violation.limit, limit_name(active));
  EXPECT_EQ(full.violation.time, rep.first_violation.time);
  EXPECT_FALSE(full.stopped_early);

  const SimulationResult stopped = run(robot, constraints, true, duration);
  EXPECT_TRUE(stopped.stopped_early);
  const Eigen::Index rows = stopped.t.size();
  EXPECT_EQ(stopped.t(rows - 1), rep.first_violation.time);
  // The same run up to there: the same samples and the same reports as the full run's
  // samples up to that one evaluated afterwards.
  EXPECT_EQ((stopped.X - full.X.topRows(rows)).cwiseAbs().maxCoeff(), 0.0);
  SimulationResult head;
  head.t = full.t.head(rows);
  head.torque_margin = full.torque_margin.topRows(rows);
  head.position_error = full.position_error.head(rows);
  head.tensions = full.tensions.topRows(rows);
  head.min_cable_distance = full.min_cable_distance.head(rows);
  head.cable_pair = full.cable_pair.topRows(rows);
  const ConstraintReports prefix =
      evaluate_constraints(head, constraints, robot.description().limits);
  for (int k = 0; k < kNumConstraints; ++k) {
    const ConstraintReport& a = stopped.constraints[k];
    const ConstraintReport& b = prefix[k];
    EXPECT_EQ(a.worst.value, b.worst.value);
    EXPECT_EQ(a.worst.time, b.worst.time);
    EXPECT_EQ(a.worst.index, b.worst.index);
    EXPECT_EQ(a.violated, b.violated);
    EXPECT_EQ(a.first_violation.time, b.first_violation.time);
    EXPECT_EQ((a.margin - b.margin).cwiseAbs().maxCoeff(), 0.0);
  }
  EXPECT_EQ(report(stopped, active).first_violation.value, rep.first_violation.value);
}

TEST(Constraints, DefaultsAreAllFourWithTheRobotFilesLimits) {
  const Robot robot = load_robot("dual_stage");
  const Constraints c;
  for (Constraint k : kAllConstraints) EXPECT_TRUE(c.is_active(k));
  const Limits l = c.resolve(robot.description().limits);
  EXPECT_EQ(l.max_tracking_error, robot.description().limits.max_tracking_error);
  EXPECT_EQ(l.min_tension, robot.description().limits.min_tension);
  EXPECT_EQ(l.min_cable_distance, robot.description().limits.min_cable_distance);
  const SimulationResult r = run(robot, c, false);
  EXPECT_EQ(report(r, Constraint::kAccuracy).limit, l.max_tracking_error);
  EXPECT_EQ(report(r, Constraint::kTension).limit, l.min_tension);
  EXPECT_EQ(report(r, Constraint::kInterference).limit, l.min_cable_distance);
  EXPECT_EQ(report(r, Constraint::kTorque).limit, 0.0);
  for (const ConstraintReport& rep : r.constraints) expect_matches_samples(r, rep);
  // The summary's worst values are the reports'.
  EXPECT_EQ(report(r, Constraint::kTorque).worst.value, r.min_torque_margin.value);
  EXPECT_EQ(report(r, Constraint::kAccuracy).worst.value, r.max_position_error.value);
  EXPECT_EQ(report(r, Constraint::kTension).worst.value, r.min_tension_worst.value);
  EXPECT_EQ(report(r, Constraint::kInterference).worst.value, r.min_cable_distance_worst.value);
}

TEST(Constraints, NamesAndBadLimits) {
  for (Constraint c : kAllConstraints) EXPECT_EQ(parse_constraint(to_string(c)), c);
  EXPECT_THROW(parse_constraint("speed"), std::invalid_argument);
  Constraints c;
  c.max_tracking_error = 0.0;
  EXPECT_THROW(c.validate(), std::invalid_argument);
  c.max_tracking_error.reset();
  c.min_cable_distance = -1.0;
  EXPECT_THROW(c.validate(), std::invalid_argument);
  c.min_cable_distance.reset();
  c.min_tension = std::numeric_limits<double>::quiet_NaN();
  try {
    c.validate();
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("min_tension"), std::string::npos) << e.what();
  }
}

TEST(Constraints, TorqueStopsAtItsFirstViolationOnly) {
  const Robot robot = slow_motor_robot();
  expect_stops_at_first_violation_of(robot, Constraint::kTorque, only(Constraint::kTorque));
}

TEST(Constraints, AccuracyStopsAtItsFirstViolationOnly) {
  const Robot robot = load_robot("dual_stage");
  // e_w between the first samples' error and the run's largest.
  const SimulationResult reference = run(robot, Constraints{}, false);
  Constraints c = only(Constraint::kAccuracy);
  c.max_tracking_error = 0.5 * reference.position_error.maxCoeff();
  expect_stops_at_first_violation_of(robot, Constraint::kAccuracy, c);
}

TEST(Constraints, TensionStopsAtItsFirstViolationOnly) {
  const Robot robot = load_robot("dual_stage");
  const SimulationResult reference = run(robot, Constraints{}, false);
  Constraints c = only(Constraint::kTension);
  c.min_tension = 0.5 * (reference.min_tension(0) + reference.min_tension.minCoeff());
  expect_stops_at_first_violation_of(robot, Constraint::kTension, c);
}

TEST(Constraints, InterferenceStopsAtItsFirstViolationOnly) {
  // The closest pair of cables is closest about 5.7 s into the path (4 um nearer than at the
  // start): 7 s of it.
  const Robot robot = load_robot("dual_stage");
  const SimulationResult reference = run(robot, Constraints{}, false, 7.0);
  Constraints c = only(Constraint::kInterference);
  c.min_cable_distance =
      0.5 * (reference.min_cable_distance(0) + reference.min_cable_distance.minCoeff());
  expect_stops_at_first_violation_of(robot, Constraint::kInterference, c, 7.0);
}

TEST(Constraints, NoActiveConstraintNeverStops) {
  const Robot robot = load_robot("dual_stage");
  Constraints c = only(Constraint::kTorque);
  c.torque = false;
  const SimulationResult r = run(robot, c, true);
  EXPECT_FALSE(r.stopped_early);
  EXPECT_FALSE(r.has_violation);
  EXPECT_TRUE(report(r, Constraint::kTension).violated);
  EXPECT_DOUBLE_EQ(r.t(r.t.size() - 1), 1.0);
}

}  // namespace
}  // namespace cablerobot
