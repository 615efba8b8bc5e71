// The hot-loop path allocates nothing: Robot::evaluate and the workspace overloads of the
// dynamics functions (allocations counted by allocation_counter.hpp).
#include <gtest/gtest.h>

#include <cstddef>
#include <vector>

#include "model/model_test_helpers.hpp"

// Last: it replaces the allocation functions that the headers above declare.
#include "allocation_counter.hpp"

namespace cablerobot {
namespace {

TEST(Allocation, CounterSeesAllocations) {
  long seen = 0;
  {
    CountAllocations counter;
    std::vector<double> v(100);
    Eigen::VectorXd e(50);
    seen = counter.count();
    v[0] = e.size();
  }
  EXPECT_GE(seen, 2);
}

void expect_hot_loop_allocation_free(const Robot& robot) {
  std::mt19937 rng(21);
  const int n = robot.num_coordinates(), m = robot.num_cables();
  ModelEvaluation ws = robot.make_workspace();
  const Eigen::VectorXd X = testing::random_pose(robot, rng, 0.02, 0.1);
  const Eigen::VectorXd Xd = testing::random_vector(n, rng, 0.3);
  const Eigen::VectorXd Xdd = testing::random_vector(n, rng, 1.0);
  const Eigen::VectorXd tau = 0.01 * testing::random_vector(m, rng);
  Eigen::VectorXd out_n(n), tensions(m), torques(m), speeds(m), limits(m);
  robot.evaluate(X, Xd, 0.5, ws);  // warm up (nothing lazily sized should remain)
  robot.inverse_dynamics(ws, Xdd, tensions, torques);
  long count = 0;
  {
    CountAllocations counter;
    for (int repeat = 0; repeat < 3; ++repeat) {
      robot.evaluate(X, Xd, 0.5, ws);
      robot.forward_dynamics(ws, tau, out_n);
      robot.forward_dynamics_tensions(ws, tensions, out_n);
      robot.inverse_dynamics(ws, Xdd, tensions, torques);
      robot.static_tensions(ws, tensions);
      robot.tensions_from_torques(ws, Xdd, torques, tensions);
      robot.motor_speeds(ws, speeds);
      robot.motor_speeds(X, Xd, ws, speeds);  // the kinematics-only variant
      robot.torque_limits(speeds, limits);
    }
    count = counter.count();
  }
  EXPECT_EQ(count, 0) << robot.description().name;
  // and the results are the real ones
  EXPECT_LT((robot.forward_dynamics(X, Xd, torques, 0.5) - Xdd).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Allocation, HotLoopOfDualStage) { expect_hot_loop_allocation_free(load_robot("dual_stage")); }
TEST(Allocation, HotLoopOfSingleStage) {
  expect_hot_loop_allocation_free(load_robot("single_stage"));
}
TEST(Allocation, HotLoopOfDualStageWithPulleys) {
  RobotDescription d = load_robot("dual_stage").description();
  for (Cable& cable : d.cables) cable.pulley = CablePulley{0.025, Eigen::Vector3d::UnitZ()};
  expect_hot_loop_allocation_free(Robot(d));
}
TEST(Allocation, HotLoopOfDualStageWithPulleysOnC) {
  // winch pulleys on cables 1-6, pulleys on the moving body C at the inner waypoint of 7-12
  RobotDescription d = load_robot("dual_stage").description();
  for (std::size_t k = 0; k < d.cables.size(); ++k) {
    if (k < 6) {
      d.cables[k].pulley = CablePulley{0.025, Eigen::Vector3d::UnitZ()};
    } else {
      d.cables[k].route_pulleys.push_back(RoutePulley{1, 0.01});
    }
  }
  expect_hot_loop_allocation_free(Robot(d));
}

TEST(Allocation, HotLoopOfCogiroWithSaggingCables) {
  // static_tensions runs the catenaries' fixed point (docs/sag.md), also allocation-free.
  RobotDescription d = load_robot("cogiro").description();
  for (Cable& cable : d.cables) {
    cable.axial_stiffness = 1.5e6;
    cable.mass_per_length = 0.061;
  }
  expect_hot_loop_allocation_free(Robot(d));
}
TEST(Allocation, HotLoopOfRedundantRobot) {
  expect_hot_loop_allocation_free(
      Robot(parse_robot_toml(testing::eight_cable_robot_toml(), "eight")));
}

}  // namespace
}  // namespace cablerobot
