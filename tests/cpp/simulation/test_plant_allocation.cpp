// The plant options allocate nothing per step (allocations counted by allocation_counter.hpp):
// what a run allocates with saturation, noise and both delays on exceeds what the same run
// allocates with them off by about a constant (their buffers, made before the loop), the
// same for a run twice as long.
#include <gtest/gtest.h>

#include <cstdlib>

#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/simulation/simulator.hpp"
#include "cablerobot/trajectory/trajectory.hpp"

// Last: it replaces the allocation functions that the headers above declare.
#include "allocation_counter.hpp"

namespace cablerobot {
namespace {

long allocations(const Robot& robot, const Trajectory& path, const ControllerSettings& c,
                 const SimulationSettings& s) {
  CountAllocations counter;
  simulate(robot, path, c, s);
  return counter.count();
}

TEST(PlantAllocation, OptionsAllocateNothingPerStep) {
  const Robot robot = load_robot("dual_stage");
  const TrajectoryPtr path = make_paper_path(robot, PaperPathSettings{});
  ControllerSettings c;
  c.type = ControllerType::kLqr;
  c.R = 10.0 * Eigen::MatrixXd::Identity(robot.num_cables(), robot.num_cables());
  for (TimingMode mode : {TimingMode::kSampled, TimingMode::kContinuous}) {
    SimulationSettings off;
    off.timing = mode;
    off.control_rate = 10000.0;
    off.gain_rate = 1.0;  // one gain update (and stability check) in every run
    off.payload = 0.3;
    SimulationSettings on = off;
    on.saturate_motors = true;
    on.measurement_noise_position = 1e-6;
    on.measurement_noise_velocity = 1e-5;
    if (mode == TimingMode::kSampled) {
      on.measurement_delay = 2e-4;
      on.computation_delay = true;
    }
    long extra[2] = {0, 0};
    for (int i = 0; i < 2; ++i) {
      off.duration = on.duration = 0.01 * (i + 1);
      // The run's own records grow with its length alike in both runs.
      extra[i] = allocations(robot, *path, c, on) - allocations(robot, *path, c, off);
    }
    // 0.01 s more is 100 more control samples (sampled) or some hundred more right-hand
    // sides: one allocation in either would add at least 100. (The runs themselves allocate
    // a few times per 0.01 s, outside the options' code, e.g. 12 for the plain sampled run;
    // measured: the options add 3 +- 3.)
    EXPECT_LT(std::abs(extra[1] - extra[0]), 10) << to_string(mode);
    EXPECT_LT(std::abs(extra[0]), 40) << to_string(mode);
  }
}

}  // namespace
}  // namespace cablerobot
