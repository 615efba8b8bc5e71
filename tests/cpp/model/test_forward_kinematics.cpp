// Forward kinematics: random poses recovered from their cable lengths (computed by the
// independent reference of the model tests) to 1e-10 m, for one and two bodies, m = n and
// m > n; several starts; residual and conditioning reported; bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "cablerobot/model/forward_kinematics.hpp"
#include "model/model_test_helpers.hpp"

namespace cablerobot {
namespace {

Robot robot_named(const std::string& name) {
  if (name == "eight") return Robot(parse_robot_toml(testing::eight_cable_robot_toml(), "eight"));
  return load_robot(name);
}

class ForwardKinematicsOf : public ::testing::TestWithParam<std::string> {};

TEST_P(ForwardKinematicsOf, RecoversRandomPosesFromTheirLengths) {
  const Robot robot = robot_named(GetParam());
  std::mt19937 rng(21);
  int worst_iterations = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const Eigen::VectorXd X = testing::random_pose(robot, rng, 0.03, 0.15);
    const Eigen::VectorXd lengths = testing::reference_lengths(robot, X);
    // A guess as an estimator would have it: the previous pose, a few mm and degrees off.
    const Eigen::VectorXd guess = X + testing::random_vector(X.size(), rng, 0.005);
    const ForwardKinematicsResult fk = forward_kinematics(robot, lengths, guess);
    ASSERT_TRUE(fk.converged) << "trial " << trial << " residual " << fk.residual;
    EXPECT_LE(fk.residual, 1e-12);
    for (int b = 0; b < robot.num_bodies(); ++b) {
      EXPECT_LT((fk.X.segment<3>(6 * b) - X.segment<3>(6 * b)).cwiseAbs().maxCoeff(), 1e-10)
          << "trial " << trial << " body " << b;
      EXPECT_LT((fk.X.segment<3>(6 * b + 3) - X.segment<3>(6 * b + 3)).cwiseAbs().maxCoeff(), 1e-9);
    }
    EXPECT_TRUE(std::isfinite(fk.condition));
    EXPECT_GE(fk.condition, 1.0);
    worst_iterations = std::max(worst_iterations, fk.iterations);
  }
  std::printf("%s: at most %d iterations\n", GetParam().c_str(), worst_iterations);
}

INSTANTIATE_TEST_SUITE_P(Robots, ForwardKinematicsOf,
                         ::testing::Values("single_stage", "dual_stage", "eight"));

TEST(ForwardKinematics, SeveralStartsFindThePoseFromAFarGuess) {
  const Robot robot = robot_named("eight");
  std::mt19937 rng(22);
  const Eigen::VectorXd X = testing::random_pose(robot, rng, 0.05, 0.3);
  const Eigen::VectorXd lengths = testing::reference_lengths(robot, X);
  ForwardKinematicsOptions options;
  options.starts = 30;
  options.start_spread_position = 0.1;
  options.start_spread_angle = 0.6;
  Eigen::VectorXd guess = robot.home();
  guess[2] += 0.08;
  const ForwardKinematicsResult fk = forward_kinematics(robot, lengths, guess, options);
  ASSERT_TRUE(fk.converged) << fk.residual;
  EXPECT_LT((fk.X - X).head<3>().cwiseAbs().maxCoeff(), 1e-10);
}

TEST(ForwardKinematics, InconsistentLengthsAreReportedNotHidden) {
  // Lengths that no pose gives (one cable 5 cm too long for the others): no convergence,
  // with the residual that remains.
  const Robot robot = robot_named("single_stage");
  Eigen::VectorXd lengths = robot.cable_lengths(robot.home());
  lengths[0] += 0.05;
  lengths[1] -= 0.05;
  lengths[2] += 0.05;
  const ForwardKinematicsResult fk = forward_kinematics(robot, lengths, robot.home());
  if (!fk.converged) {
    EXPECT_GT(fk.residual, 1e-6);
  } else {
    // six cables, six coordinates: the lengths may still be reachable; then exactly.
    EXPECT_LT((robot.cable_lengths(fk.X) - lengths).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(ForwardKinematics, BadInputIsAnError) {
  const Robot robot = robot_named("single_stage");
  const Eigen::VectorXd l = robot.cable_lengths(robot.home());
  EXPECT_THROW(forward_kinematics(robot, l.head(5), robot.home()), std::invalid_argument);
  EXPECT_THROW(forward_kinematics(robot, l, robot.home().head(5)), std::invalid_argument);
  Eigen::VectorXd bad = l;
  bad[2] = -1.0;
  EXPECT_THROW(forward_kinematics(robot, bad, robot.home()), std::invalid_argument);
  bad[2] = std::nan("");
  EXPECT_THROW(forward_kinematics(robot, bad, robot.home()), std::invalid_argument);
  ForwardKinematicsOptions options;
  options.starts = 0;
  EXPECT_THROW(forward_kinematics(robot, l, robot.home(), options), std::invalid_argument);
}

}  // namespace
}  // namespace cablerobot
