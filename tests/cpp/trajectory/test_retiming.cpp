// The retiming's C++ pieces (retiming.hpp): the coefficients against the robot's inverse
// dynamics at other (s'', s') pairs than the four they are made from, the samples against
// the inverse dynamics along a trajectory, and the passes on a problem with a closed form.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <stdexcept>

#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/trajectory/retimed_trajectory.hpp"
#include "cablerobot/trajectory/retiming.hpp"
#include "cablerobot/trajectory/trajectory.hpp"

namespace cablerobot {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

TrajectoryPtr circle(const Robot& robot) {
  PaperPathSettings p;
  p.uniform = true;
  p.duration = 1.0;
  return make_paper_path(robot, p);
}

TEST(Retiming, CoefficientsReproduceTheInverseDynamics) {
  const Robot robot = load_robot("dual_stage");
  const TrajectoryPtr path = circle(robot);
  VectorXd s(3);
  s << 0.1, 0.45, 0.8;
  const RetimeCoefficients c = retime_coefficients(robot, *path, s, 0.7);
  const int n = robot.num_coordinates();
  VectorXd X(n), P1(n), P2(n);
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(c.form_error(i), 1e-9);
    path->evaluate(s(i), X, P1, P2);
    for (const auto& [u, v] : {std::pair{-1.3, 0.4}, std::pair{2.1, 1.7}}) {
      const auto r = robot.inverse_dynamics(X, P1 * v, P1 * u + P2 * (v * v), 0.7);
      for (int k = 0; k < robot.num_cables(); ++k) {
        const double tau =
            c.tau_a(i, k) * u + c.tau_b(i, k) * v * v + c.tau_d(i, k) * v + c.tau_c(i, k);
        const double T = c.T_a(i, k) * u + c.T_b(i, k) * v * v + c.T_d(i, k) * v + c.T_c(i, k);
        EXPECT_NEAR(tau, r.torques(k), 1e-9 * (1.0 + std::abs(r.torques(k))));
        EXPECT_NEAR(T, r.tensions(k), 1e-9 * (1.0 + std::abs(r.tensions(k))));
      }
      // the envelope E0 - E1 v against Robot::torque_limits at the motor speeds
      const VectorXd env = robot.torque_limits(robot.motor_speeds(X, P1 * v));
      const VectorXd env0 = robot.torque_limits(VectorXd::Zero(robot.num_cables()));
      for (int k = 0; k < robot.num_cables(); ++k)
        EXPECT_NEAR(env0(k) - c.envelope_slope(i, k) * v, env(k), 1e-12);
    }
  }
  VectorXd outside(1);
  outside << 1.5;
  EXPECT_THROW(retime_coefficients(robot, *path, outside, 0.0), std::invalid_argument);
  EXPECT_THROW(retime_coefficients(robot, *path, s, -1.0), std::invalid_argument);
}

TEST(Retiming, SamplesAreTheInverseDynamicsAlongTheTrajectory) {
  const Robot robot = load_robot("dual_stage");
  VectorXd s = VectorXd::LinSpaced(5, 0.0, 1.0), speed(5);
  speed << 0.0, 0.6, 0.9, 0.5, 0.0;
  const RetimedTrajectory traj(circle(robot), s, speed);
  VectorXd t(3);
  t << 0.05, 0.5 * traj.duration(), 0.97 * traj.duration();
  const TrajectorySamples out = sample_inverse_dynamics(robot, traj, t, 1.2);
  const int n = robot.num_coordinates();
  VectorXd X(n), Xd(n), Xdd(n);
  for (int k = 0; k < 3; ++k) {
    traj.evaluate(t(k), X, Xd, Xdd);
    const auto r = robot.inverse_dynamics(X, Xd, Xdd, 1.2);
    EXPECT_LT((out.torques.row(k).transpose() - r.torques).norm(), 1e-12);
    EXPECT_LT((out.tensions.row(k).transpose() - r.tensions).norm(), 1e-9);
    EXPECT_LT(
        (out.envelopes.row(k).transpose() - robot.torque_limits(robot.motor_speeds(X, Xd))).norm(),
        1e-12);
  }
}

// One row u <= 1 and one row u >= -2 at every point, and s' <= 1 (x <= 1): from rest to
// rest on [0, 1], bang-bang: accelerate at 1 to x = 2 s, brake at -2 from x = 4 (1 - s);
// they meet at s = 2/3 (x = 4/3), above the speed limit, so the speed limit rides in between.
TEST(Retiming, PassesGiveTheBangBangProfileOfConstantLimits) {
  const int N = 300;
  const int P = N + 1;
  RetimeRows rows;
  rows.A = MatrixXd(P, 3);
  rows.B = MatrixXd::Zero(P, 3);
  rows.G = MatrixXd::Zero(P, 3);
  rows.C = MatrixXd(P, 3);
  rows.scale = MatrixXd::Ones(P, 3);
  rows.A.col(0).setConstant(1.0);
  rows.C.col(0).setConstant(-1.0);
  rows.A.col(1).setConstant(-1.0);
  rows.C.col(1).setConstant(-2.0);
  rows.A.col(2).setZero();
  rows.B.col(2).setConstant(1.0);
  rows.C.col(2).setConstant(-1.0);
  const VectorXd caps = retime_speed_caps(rows);
  EXPECT_DOUBLE_EQ(caps(0), 2.0);
  RetimePassSettings st;
  st.delta = 1.0 / N;
  const RetimePassResult r = retime_passes(rows, caps, st);
  ASSERT_EQ(r.failure, "");
  for (int i = 0; i <= N; ++i) {
    const double si = static_cast<double>(i) / N;
    const double expected = std::min({2.0 * si, 1.0, 4.0 * (1.0 - si)});
    EXPECT_NEAR(r.x(i), expected, 2e-2) << "at s = " << si;
    EXPECT_LE(r.x(i), r.hi(i) + 1e-12);
    EXPECT_LE(r.u(i), 1.0 + 1e-9);
    EXPECT_GE(r.u(i), -2.0 - 1e-9);
  }
  RetimePassSettings fast = st;
  fast.x_start = 4.0;  // above the speed limit
  EXPECT_EQ(retime_passes(rows, caps, fast).failure, "start_speed");
}

}  // namespace
}  // namespace cablerobot
