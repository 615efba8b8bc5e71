// The controller process's state checks and torque guard (StateValidator): every state of
// the paper's path passes; each reported hostile state (issue 22: time 1e300, time 1e20,
// positions 1e300, velocities 1e6, a backward step) is refused for its reason; the bounds sit
// where the robot's geometry and motors put them (checked just inside and just outside, from
// independently computed motor speeds); the guard's output is the envelope's.
#include <gtest/gtest.h>

#include <cmath>

#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/realtime/state_validator.hpp"
#include "cablerobot/trajectory/trajectory.hpp"

namespace cablerobot::realtime {
namespace {

using Eigen::VectorXd;

struct PathCase {
  Robot robot = load_robot("dual_stage");
  TrajectoryPtr path = make_paper_path(robot, PaperPathSettings{});
  int n = robot.num_coordinates(), m = robot.num_cables();
  StateValidator validator{robot, path->duration(), kDefaultMaxTimeStep, kDefaultSpeedFactor};
  VectorXd state(double t) const {
    VectorXd X(n), V(n), A(n), x(2 * n);
    path->evaluate(t, X, V, A);
    x << X, V;
    return x;
  }
  // Checks and, if it passes, accepts; returns the reason of a refusal (or -1).
  int take(double t, const VectorXd& x, std::uint32_t sequence = 1) {
    RefusalRecord r;
    if (!validator.check(sequence, t, x, r)) {
      EXPECT_EQ(r.sequence, sequence);
      EXPECT_EQ(r.time, t);
      return static_cast<int>(r.reason);
    }
    validator.accept(t);
    return -1;
  }
};

constexpr int kOk = -1;
int code(Refusal r) { return static_cast<int>(r); }

TEST(StateValidator, EveryStateOfThePaperPathPassesWithTheModelsMotorSpeeds) {
  PathCase s;
  for (int k = 0; k <= 2000; ++k) {
    const double t = 0.01 * k;
    const VectorXd x = s.state(t);
    ASSERT_EQ(s.take(t, x), kOk) << "t = " << t;
    const VectorXd speeds = s.robot.motor_speeds(x.head(s.n), x.tail(s.n));
    EXPECT_LE((s.validator.speeds() - speeds).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(StateValidator, RefusesTheReportedStatesForTheirReason) {
  PathCase s;
  const VectorXd x = s.state(0.0);
  // The first state's time must be in the desired motion [0, T].
  EXPECT_EQ(s.take(1e300, x), code(Refusal::kTimeRange));
  EXPECT_EQ(s.take(-1e-3, x), code(Refusal::kTimeRange));
  EXPECT_EQ(s.take(s.path->duration() + 1e-3, x), code(Refusal::kTimeRange));
  ASSERT_EQ(s.take(0.0, x), kOk);
  EXPECT_EQ(s.take(1e300, x), code(Refusal::kTimeJump));  // H1
  EXPECT_EQ(s.take(1e20, x), code(Refusal::kTimeJump));   // H2, time
  VectorXd far = x;
  far.head(s.n).setConstant(1e300);  // H2, positions
  EXPECT_EQ(s.take(0.001, far), code(Refusal::kPose));
  VectorXd fast = x;
  fast.tail(s.n).setConstant(1e6);  // H2, velocities
  EXPECT_EQ(s.take(0.001, fast), code(Refusal::kSpeed));
  ASSERT_EQ(s.take(0.002, s.state(0.002)), kOk);
  EXPECT_EQ(s.take(0.001, s.state(0.001)), code(Refusal::kTimeBackward));  // item 3
  // The refused states changed nothing: the next one is judged against t = 0.002.
  EXPECT_EQ(s.validator.last_accepted_time(), 0.002);
  EXPECT_EQ(s.take(0.002, s.state(0.002)), kOk);  // the same time again: dt = 0 is a step
  EXPECT_EQ(s.take(0.002 + 0.1 + 1e-9, s.state(0.1)), code(Refusal::kTimeJump));
  EXPECT_EQ(s.take(0.002 + 0.1 - 1e-9, s.state(0.1)), kOk);
}

TEST(StateValidator, PoseBoundsAreTheReachBoxAndHalfATurn) {
  PathCase s;
  const VectorXd x0 = s.state(0.0);
  Eigen::Vector3d lower, upper;
  s.robot.reach_box(lower, upper);
  for (int body = 0; body < 2; ++body) {
    for (int i = 0; i < 3; ++i) {
      for (const double edge : {lower(i), upper(i)}) {
        const double inward = edge == lower(i) ? 1.0 : -1.0;
        VectorXd x = x0;
        x(6 * body + i) = edge + inward * 1e-6;
        RefusalRecord r;
        EXPECT_TRUE(s.validator.check(1, 0.0, x, r)) << body << " " << i << " " << edge;
        x(6 * body + i) = edge - inward * 1e-6;
        ASSERT_FALSE(s.validator.check(1, 0.0, x, r));
        EXPECT_EQ(r.reason, Refusal::kPose);
        EXPECT_EQ(r.index, 6 * body + i);
      }
    }
    VectorXd x = x0;
    x(6 * body + 3) = 3.1;  // psi within half a turn
    RefusalRecord r;
    EXPECT_TRUE(s.validator.check(1, 0.0, x, r));
    x(6 * body + 3) = -3.2;
    EXPECT_FALSE(s.validator.check(1, 0.0, x, r));
    EXPECT_EQ(r.index, 6 * body + 3);
    EXPECT_NE(describe(r, s.validator)
                  .find("X[" + s.robot.description().bodies[body].name +
                        ".psi] = -3.2 rad is beyond +-pi"),
              std::string::npos)
        << describe(r, s.validator);
  }
}

TEST(StateValidator, SpeedBoundIsTheFactorTimesTheNoLoadSpeed) {
  // Along a velocity direction, the largest motor speed (computed here by the allocating
  // model function) scaled to 0.99 and 1.01 of its bound: accepted, then refused.
  PathCase s;
  const VectorXd x0 = s.state(1.0);
  VectorXd direction(s.n);
  for (int i = 0; i < s.n; ++i) direction(i) = std::cos(1.0 + 2.0 * i);
  const VectorXd speeds = s.robot.motor_speeds(x0.head(s.n), direction);
  double ratio = 0.0;
  int worst = 0;
  for (int k = 0; k < s.m; ++k) {
    const double bound = 2.0 * s.robot.description().cables[k].motor.free_speed;
    if (std::abs(speeds(k)) / bound > ratio) {
      ratio = std::abs(speeds(k)) / bound;
      worst = k;
    }
  }
  VectorXd x = x0;
  RefusalRecord r;
  x.tail(s.n) = (0.99 / ratio) * direction;
  EXPECT_TRUE(s.validator.check(1, 1.0, x, r));
  x.tail(s.n) = (1.01 / ratio) * direction;
  ASSERT_FALSE(s.validator.check(1, 1.0, x, r));
  EXPECT_EQ(r.reason, Refusal::kSpeed);
  EXPECT_EQ(r.index, worst);
  EXPECT_NEAR(r.bound, 60.0, 1e-12);  // 2 x 30 rad/s
  EXPECT_NEAR(std::abs(r.value), 1.01 * 60.0, 1e-9);
}

TEST(StateValidator, GuardReplacesOnlyTorquesBeyondTheEnvelopeByItsBound) {
  PathCase s;
  VectorXd speeds(s.m), tau(s.m);
  for (int k = 0; k < s.m; ++k) {
    speeds(k) = 4.0 * k - 20.0;                     // -20 .. 24 rad/s (free speed 30)
    tau(k) = (k % 2 == 0 ? 1.0 : -1.0) * 0.03 * k;  // 0 .. 0.33 N m, alternating sign
  }
  speeds(0) = 40.0;  // beyond the free speed: the envelope is empty, no torque may be sent
  tau(0) = 0.01;
  const VectorXd command = tau;
  double excess = 0.0;
  const int replaced = s.validator.limit(speeds, tau, excess);
  int expected = 0;
  double expected_excess = 0.0;
  for (int k = 0; k < s.m; ++k) {
    const double bound = std::max(0.0, 0.3 * (1.0 - std::abs(speeds(k)) / 30.0));  // closed form
    if (std::abs(command(k)) > bound) {
      ++expected;
      expected_excess = std::max(expected_excess, std::abs(command(k)) - bound);
      EXPECT_NEAR(tau(k), std::copysign(bound, command(k)), 1e-15) << k;
    } else {
      EXPECT_EQ(tau(k), command(k)) << k;
    }
  }
  EXPECT_GT(expected, 2);
  EXPECT_LT(expected, s.m);
  EXPECT_EQ(replaced, expected);
  EXPECT_NEAR(excess, expected_excess, 1e-15);
  EXPECT_EQ(tau(0), 0.0);
}

TEST(StateValidator, RejectsBadSettings) {
  const Robot robot = load_robot("dual_stage");
  EXPECT_THROW(StateValidator(robot, 20.0, 0.0, 2.0), std::invalid_argument);
  EXPECT_THROW(StateValidator(robot, 20.0, std::nan(""), 2.0), std::invalid_argument);
  EXPECT_THROW(StateValidator(robot, 20.0, 0.1, -1.0), std::invalid_argument);
}

}  // namespace
}  // namespace cablerobot::realtime
