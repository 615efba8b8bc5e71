// The closed-form path capacity against a brute-force bisection on the payload with the
// model's own inverse dynamics (an independent use of Robot::inverse_dynamics at each trial
// payload, no affine decomposition), its screening against the every-sample evaluation, the
// affine dependence of the tensions on the payload with more cables than coordinates, and its
// errors.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>

#include "cablerobot/analysis/path_capacity.hpp"
#include "cablerobot/model/robot_file.hpp"

namespace cablerobot {
namespace {

using Eigen::VectorXd;

// Every constraint at every sample at payload m, by inverse dynamics at m.
bool feasible(const Robot& robot, const Trajectory& path, const VectorXd& times, double m,
              double t_min) {
  const int n = robot.num_coordinates(), c = robot.num_cables();
  ModelEvaluation ev = robot.make_workspace();
  VectorXd X(n), Xd(n), Xdd(n), T(c), tau(c), speeds(c), env(c);
  for (Eigen::Index k = 0; k < times.size(); ++k) {
    path.evaluate(times[k], X, Xd, Xdd);
    robot.evaluate(X, Xd, m, ev);
    robot.inverse_dynamics(ev, Xdd, T, tau);
    robot.motor_speeds(ev, speeds);
    robot.torque_limits(speeds, env);
    if ((tau.cwiseAbs() - env).maxCoeff() > 0.0 || T.minCoeff() < t_min) return false;
  }
  return true;
}

double bisect_capacity(const Robot& robot, const Trajectory& path, const VectorXd& times) {
  const double t_min = robot.description().limits.min_tension;
  double lo = 0.0, hi = 1.0;
  EXPECT_TRUE(feasible(robot, path, times, lo, t_min));
  while (feasible(robot, path, times, hi, t_min)) {
    lo = hi;
    hi *= 2.0;
    if (hi > 1e4) ADD_FAILURE() << "no upper bound found";
  }
  while (hi - lo > 1e-13 * hi) {
    const double mid = 0.5 * (lo + hi);
    (feasible(robot, path, times, mid, t_min) ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

struct Case {
  std::string robot;
  MiddleMotion middle;
  double middle_z;
  bool rotation;
};

class AgainstBisection : public ::testing::TestWithParam<Case> {};

TEST_P(AgainstBisection, SameCapacityTo1e9) {
  const Case& c = GetParam();
  const Robot robot = load_robot(c.robot);
  PaperPathSettings p;
  p.middle = c.middle;
  p.middle_offset = Eigen::Vector3d(0.0, 0.0, c.middle_z);
  p.rotation = c.rotation;
  const TrajectoryPtr path = make_paper_path(robot, p);
  PathCapacitySettings s;
  s.sample_dt = 0.02;  // 1001 samples: the bisection evaluates them ~50 times
  s.stride = 1;
  s.binding_tolerance = 0.0;  // the sample with the smallest bound
  const PathCapacity fast = path_capacity(robot, *path, s);
  ASSERT_EQ(fast.status, "bounded");
  const VectorXd times = capacity_sample_times(path->duration(), s.sample_dt);
  const double reference = bisect_capacity(robot, *path, times);
  EXPECT_NEAR(fast.payload, reference, 1e-9 * reference) << c.robot;
  // The named constraint is the one that breaks just above the capacity, at that sample.
  EXPECT_EQ(fast.binding.constraint, "torque");
  VectorXd X(robot.num_coordinates()), Xd(X.size()), Xdd(X.size());
  path->evaluate(fast.binding.time, X, Xd, Xdd);
  const InverseDynamicsResult above = robot.inverse_dynamics(X, Xd, Xdd, reference * 1.001);
  const VectorXd env = robot.torque_limits(robot.motor_speeds(X, Xd));
  const int k = fast.binding.index;
  EXPECT_GT(std::abs(above.torques[k]), env[k]);
  EXPECT_EQ(fast.binding.side, above.torques[k] > 0 ? 1 : -1);
  const InverseDynamicsResult below = robot.inverse_dynamics(X, Xd, Xdd, reference * 0.999);
  EXPECT_LT(std::abs(below.torques[k]), env[k]);
  // With a tolerance the binding sample is the first one in time that breaks at capacity +
  // tolerance: no earlier sample breaks there.
  s.binding_tolerance = 0.01;
  const PathCapacity first = path_capacity(robot, *path, s);
  EXPECT_LE(first.binding.time, fast.binding.time);
  EXPECT_LE(first.binding_bound, fast.payload + 0.01);
  for (Eigen::Index j = 0; j < times.size() && times[j] < first.binding.time - 1e-12; ++j) {
    path->evaluate(times[j], X, Xd, Xdd);
    const InverseDynamicsResult r = robot.inverse_dynamics(X, Xd, Xdd, fast.payload + 0.01);
    const VectorXd e = robot.torque_limits(robot.motor_speeds(X, Xd));
    EXPECT_LE((r.torques.cwiseAbs() - e).maxCoeff(), 0.0) << "t = " << times[j];
  }
}

INSTANTIATE_TEST_SUITE_P(BuiltIn, AgainstBisection,
                         ::testing::Values(Case{"single_stage", MiddleMotion::kFixed, -0.20, false},
                                           Case{"dual_stage", MiddleMotion::kFixed, -0.20, false},
                                           Case{"dual_stage", MiddleMotion::kFollow, -0.40, false},
                                           Case{"dual_stage", MiddleMotion::kFollow, -0.40, true}),
                         [](const ::testing::TestParamInfo<Case>& info) {
                           const Case& c = info.param;
                           return c.robot +
                                  (c.middle == MiddleMotion::kFixed ? "_fixed" : "_follow") +
                                  (c.rotation ? "_rotation" : "");
                         });

TEST(PathCapacity, ScreeningFindsTheEverySampleMinimum) {
  const Robot robot = load_robot("dual_stage");
  // B fixed (a near tie between t = 0 and the end, the same static pose) and B following C.
  for (double z : {-0.20, -0.40}) {
    PaperPathSettings p;
    p.middle = z == -0.20 ? MiddleMotion::kFixed : MiddleMotion::kFollow;
    p.middle_offset = Eigen::Vector3d(0.0, 0.0, z);
    const TrajectoryPtr path = make_paper_path(robot, p);
    PathCapacitySettings every;
    every.stride = 1;
    for (double tolerance : {0.0, 0.01}) {
      every.binding_tolerance = tolerance;
      PathCapacitySettings screening;
      screening.binding_tolerance = tolerance;
      const PathCapacity exact = path_capacity(robot, *path, every);
      const PathCapacity screened = path_capacity(robot, *path, screening);
      EXPECT_EQ(exact.samples, 20001);
      EXPECT_LT(screened.samples_evaluated, exact.samples / 5);
      EXPECT_DOUBLE_EQ(screened.payload, exact.payload) << "z_B = " << z;
      EXPECT_EQ(screened.binding.index, exact.binding.index);
      EXPECT_DOUBLE_EQ(screened.binding.time, exact.binding.time) << "tolerance " << tolerance;
    }
  }
}

TEST(PathCapacity, MarginsAtTheCapacityTouchZeroAtTheBindingSample) {
  const Robot robot = load_robot("dual_stage");
  const TrajectoryPtr path = make_paper_path(robot, PaperPathSettings{});
  PathCapacitySettings s;
  s.sample_dt = 0.01;
  s.record_margins = true;
  s.binding_tolerance = 0.0;
  const PathCapacity r = path_capacity(robot, *path, s);
  ASSERT_EQ(r.torque_margin.rows(), r.samples);
  EXPECT_NEAR(r.torque_margin.minCoeff(), 0.0, 1e-12);
  Eigen::Index row = 0, col = 0;
  r.torque_margin.minCoeff(&row, &col);
  EXPECT_EQ(col, r.binding.index);
  EXPECT_DOUBLE_EQ(r.t[row], r.binding.time);
  EXPECT_GE(r.tension_margin.minCoeff(), 0.0);
  // The recorded coefficients reproduce the inverse dynamics at another payload.
  VectorXd X(12), Xd(12), Xdd(12);
  path->evaluate(r.t[77], X, Xd, Xdd);
  const InverseDynamicsResult at = robot.inverse_dynamics(X, Xd, Xdd, 3.7);
  const VectorXd affine = r.torque0.row(77).transpose() + 3.7 * r.torque_slope.row(77).transpose();
  EXPECT_LT((at.torques - affine).lpNorm<Eigen::Infinity>(), 1e-12);
}

// Eight cables on one body (more cables than coordinates), a payload with inertia: the
// tension distribution closest to T_min + 1 N is affine in the payload too, so the capacity
// still matches the bisection.
TEST(PathCapacity, RedundantRobotTensionsAreAffineInThePayload) {
  std::string text = builtin_robot_toml("single_stage");
  const std::string zero = "inertia_per_kg = [0.0, 0.0, 0.0]";
  const auto at = text.find(zero);
  ASSERT_NE(at, std::string::npos);
  text.replace(at, zero.size(), "inertia_per_kg = [0.002, 0.002, 0.003]");
  text +=
      "\n[[cables]]\nname = \"v7\"\nroute = [\"A1\", \"C2\"]\n"
      "[[cables]]\nname = \"v8\"\nroute = [\"A2\", \"C3\"]\n";
  const Robot robot(parse_robot_toml(text, "redundant"));
  ASSERT_EQ(robot.num_cables(), 8);
  PaperPathSettings p;
  p.rotation = true;
  const TrajectoryPtr path = make_paper_path(robot, p);
  VectorXd X(6), Xd(6), Xdd(6);
  path->evaluate(7.3, X, Xd, Xdd);
  const VectorXd T0 = robot.inverse_dynamics(X, Xd, Xdd, 0.0).tensions;
  const VectorXd T1 = robot.inverse_dynamics(X, Xd, Xdd, 1.0).tensions;
  const VectorXd T5 = robot.inverse_dynamics(X, Xd, Xdd, 5.0).tensions;
  EXPECT_LT((T5 - (T0 + 5.0 * (T1 - T0))).lpNorm<Eigen::Infinity>(), 1e-11 * T5.norm());
  PathCapacitySettings s;
  s.sample_dt = 0.05;
  s.stride = 1;
  const PathCapacity fast = path_capacity(robot, *path, s);
  ASSERT_EQ(fast.status, "bounded");
  const double reference =
      bisect_capacity(robot, *path, capacity_sample_times(path->duration(), s.sample_dt));
  EXPECT_NEAR(fast.payload, reference, 1e-9 * reference);
}

TEST(PathCapacity, BrokenWithoutPayloadIsReportedWithTheFirstBrokenSample) {
  const Robot robot = load_robot("dual_stage");
  const TrajectoryPtr path = make_paper_path(robot, PaperPathSettings{});
  PathCapacitySettings s;
  s.min_tension = 1e3;  // no cable carries 1 kN without payload
  const PathCapacity r = path_capacity(robot, *path, s);
  EXPECT_EQ(r.status, "infeasible_at_zero");
  EXPECT_EQ(r.payload, 0.0);
  EXPECT_EQ(r.binding.constraint, "tension");
  EXPECT_EQ(r.binding.time, 0.0);
  s.tension = false;
  s.torque = false;
  EXPECT_EQ(path_capacity(robot, *path, s).status, "unbounded");
}

TEST(PathCapacity, BadSettingsAreRejectedWithTheirName) {
  const Robot robot = load_robot("dual_stage");
  const TrajectoryPtr path = make_paper_path(robot, PaperPathSettings{});
  PathCapacitySettings s;
  s.sample_dt = 0.0;
  EXPECT_THROW(path_capacity(robot, *path, s), std::invalid_argument);
  s = {};
  s.stride = 0;
  EXPECT_THROW(path_capacity(robot, *path, s), std::invalid_argument);
  s = {};
  s.duration = 30.0;
  try {
    path_capacity(robot, *path, s);
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("path_capacity fails: duration"), std::string::npos);
  }
  const TrajectoryPtr single = make_paper_path(load_robot("single_stage"), PaperPathSettings{});
  EXPECT_THROW(path_capacity(robot, *single, PathCapacitySettings{}), std::invalid_argument);
}

}  // namespace
}  // namespace cablerobot
