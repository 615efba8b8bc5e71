// The hot-loop path allocates nothing: Robot::evaluate and the workspace overloads of the
// dynamics functions, counted by interposing malloc/calloc/realloc in this executable
// (glibc: the originals are __libc_malloc etc.; operator new goes through malloc).
#include <gtest/gtest.h>

#include <cstddef>
#include <vector>

#include "model/model_test_helpers.hpp"

extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* pointer, std::size_t size);
}

namespace {
bool counting = false;
long allocations = 0;
}  // namespace

extern "C" void* malloc(std::size_t size) {
  if (counting) ++allocations;
  return __libc_malloc(size);
}
extern "C" void* calloc(std::size_t count, std::size_t size) {
  if (counting) ++allocations;
  return __libc_calloc(count, size);
}
extern "C" void* realloc(void* pointer, std::size_t size) {
  if (counting) ++allocations;
  return __libc_realloc(pointer, size);
}

namespace cablerobot {
namespace {

class CountAllocations {
 public:
  CountAllocations() {
    allocations = 0;
    counting = true;
  }
  ~CountAllocations() { counting = false; }
  long count() const { return allocations; }
};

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
  Eigen::VectorXd out_n(n), tensions(m), torques(m), speeds(m);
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
    }
    count = counter.count();
  }
  EXPECT_EQ(count, 0) << robot.description().name;
  // and the results are the real ones
  EXPECT_LT((robot.forward_dynamics(X, Xd, torques, 0.5) - Xdd).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Allocation, HotLoopOfDualStage) { expect_hot_loop_allocation_free(load_robot("dual_stage")); }
TEST(Allocation, HotLoopOfSingleStage) { expect_hot_loop_allocation_free(load_robot("single_stage")); }
TEST(Allocation, HotLoopOfRedundantRobot) {
  expect_hot_loop_allocation_free(Robot(parse_robot_toml(testing::eight_cable_robot_toml(), "eight")));
}

}  // namespace
}  // namespace cablerobot
