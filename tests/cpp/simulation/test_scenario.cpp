// Scenario files: every section read into the settings, defaults, relative paths, and an
// error naming the file, line and field for each kind of mistake.
#include <gtest/gtest.h>

#include <string>

#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/simulation/run_settings.hpp"
#include "cablerobot/simulation/scenario.hpp"

namespace cablerobot {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

Scenario parse(const std::string& text, const Robot& robot) {
  return parse_scenario_toml(text, "test.toml", "/base", robot);
}

TEST(Scenario, ReadsEverySection) {
  const Robot robot = load_robot("dual_stage");
  const Scenario s = parse(R"(
duration = 2.5
output = "out/samples.csv"
[controller]
type = "lqr"
Q = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24]
R = 0.5
gravity_factor_min_height = 0.02
[payload]
plant = 1.5
model = 1.0
[trajectory]
type = "paper_path"
rotation = true
middle = "follow"
middle_offset = [0.01, 0.02, -0.3]
middle_scale = 0.5
duration = 10
radius = 0.04
center = [0.0, 0.0, -0.5]
[timing]
mode = "sampled"
gain_rate = 500
control_rate = 10000
output_dt = 0.005
rtol = 1e-7
atol = 1e-8
stop_on_violation = true
restart_at_gain_update = true
max_steps = 1000
)",
                           robot);
  EXPECT_EQ(s.simulation.duration, 2.5);
  EXPECT_EQ(s.output, "/base/out/samples.csv");
  EXPECT_EQ(s.controller.type, ControllerType::kLqr);
  EXPECT_EQ(s.controller.Q, MatrixXd(VectorXd::LinSpaced(24, 1.0, 24.0).asDiagonal()));
  EXPECT_EQ(s.controller.R, MatrixXd(0.5 * MatrixXd::Identity(12, 12)));
  EXPECT_EQ(s.controller.gravity_factor_min_height, 0.02);
  EXPECT_EQ(s.simulation.payload, 1.5);
  EXPECT_EQ(s.controller.model_payload, 1.0);
  EXPECT_EQ(s.trajectory.type, TrajectorySpec::Type::kPaperPath);
  EXPECT_TRUE(s.trajectory.paper.rotation);
  EXPECT_EQ(s.trajectory.paper.middle, MiddleMotion::kFollow);
  EXPECT_EQ(s.trajectory.paper.middle_offset, Eigen::Vector3d(0.01, 0.02, -0.3));
  EXPECT_EQ(s.trajectory.paper.middle_scale, 0.5);
  EXPECT_EQ(s.trajectory.paper.duration, 10.0);
  EXPECT_EQ(s.trajectory.paper.radius, 0.04);
  EXPECT_EQ(s.trajectory.paper.center, Eigen::Vector3d(0.0, 0.0, -0.5));
  EXPECT_EQ(s.simulation.timing, TimingMode::kSampled);
  EXPECT_EQ(s.simulation.gain_rate, 500.0);
  EXPECT_EQ(s.simulation.control_rate, 10000.0);
  EXPECT_EQ(s.simulation.output_dt, 0.005);
  EXPECT_EQ(s.simulation.rtol, 1e-7);
  EXPECT_EQ(s.simulation.atol, 1e-8);
  EXPECT_TRUE(s.simulation.stop_on_violation);
  EXPECT_TRUE(s.simulation.restart_at_gain_update);
  EXPECT_EQ(s.simulation.max_steps, 1000);
  const TrajectoryPtr path = make_trajectory(robot, s.trajectory);
  EXPECT_EQ(path->duration(), 10.0);
}

TEST(Scenario, EmptyFileMeansTheDefaults) {
  const Robot robot = load_robot("dual_stage");
  const Scenario s = parse("", robot);
  EXPECT_EQ(s.controller.type, ControllerType::kSdre);
  EXPECT_EQ(s.controller.Q.size(), 0);  // -> 100 I in make_controller
  EXPECT_EQ(s.simulation.payload, 0.0);
  EXPECT_EQ(s.controller.model_payload, 0.0);
  EXPECT_LT(s.simulation.duration, 0.0);  // the trajectory's
  EXPECT_EQ(s.simulation.timing, TimingMode::kContinuous);
  EXPECT_EQ(s.simulation.atol, SimulationSettings{}.atol);
  EXPECT_EQ(s.output, "");
  EXPECT_EQ(s.trajectory.paper.middle, MiddleMotion::kFixed);
  // Without payload.model the controller knows the plant's payload.
  const Scenario known = parse("[payload]\nplant = 0.7\n", robot);
  EXPECT_EQ(known.controller.model_payload, 0.7);
  // A full matrix Q and per-coordinate gains.
  std::string rows;
  for (int i = 0; i < 12; ++i) {
    rows += "[";
    for (int j = 0; j < 12; ++j) rows += (j ? ", " : "") + std::string(i == j ? "2" : "0");
    rows += "],";
  }
  const Scenario matrix = parse("[controller]\ntype = \"computed_torque\"\nR = [" + rows +
                                    "]\nkp = 900\nkd = [1,2,3,4,5,6,7,8,9,10,11,12]\n",
                                robot);
  EXPECT_EQ(matrix.controller.R, MatrixXd(2.0 * MatrixXd::Identity(12, 12)));
  EXPECT_EQ(matrix.controller.kp, VectorXd::Constant(12, 900.0));
  EXPECT_EQ(matrix.controller.kd, VectorXd::LinSpaced(12, 1.0, 12.0));
}

TEST(Scenario, ReadsTheSampledTrajectoryOfTheTestData) {
  const Robot robot = load_robot("single_stage");
  const Scenario s = read_scenario_file(CABLEROBOT_TEST_DATA_DIR "/scenario_samples.toml", robot);
  EXPECT_EQ(s.trajectory.type, TrajectorySpec::Type::kSamples);
  EXPECT_EQ(s.trajectory.boundary, SplineBoundary::kClamped);
  EXPECT_EQ(s.controller.type, ControllerType::kComputedTorque);
  const TrajectoryPtr path = make_trajectory(robot, s.trajectory);
  EXPECT_EQ(path->num_coordinates(), 6);
  EXPECT_DOUBLE_EQ(path->duration(), 0.2);
  // The same file for a robot with 12 coordinates does not fit.
  const Robot dual = load_robot("dual_stage");
  EXPECT_THROW(
      make_trajectory(
          dual,
          read_scenario_file(CABLEROBOT_TEST_DATA_DIR "/scenario_samples.toml", dual).trajectory),
      ScenarioError);
}

void expect_error(const std::string& text, const std::string& expected) {
  const Robot robot = load_robot("dual_stage");
  try {
    parse(text, robot);
    ADD_FAILURE() << "no error for:\n" << text;
  } catch (const ScenarioError& error) {
    EXPECT_NE(std::string(error.what()).find(expected), std::string::npos)
        << "message: " << error.what() << "\nexpected: " << expected;
  }
}

TEST(Scenario, ReadsIntegralActionAndTheEstimator) {
  const Robot robot = load_robot("dual_stage");
  const Scenario off = parse("", robot);
  EXPECT_FALSE(off.controller.integral.enabled);
  EXPECT_FALSE(off.controller.estimator.enabled);
  const Scenario s = read_scenario_file(CABLEROBOT_TEST_DATA_DIR "/scenario_integral.toml", robot);
  EXPECT_TRUE(s.controller.integral.enabled);
  EXPECT_EQ(s.controller.integral.coordinates, (std::vector<std::string>{"C.x", "C.y", "C.z"}));
  EXPECT_EQ(s.controller.integral.weights, (VectorXd(3) << 2e4, 2e4, 4e4).finished());
  EXPECT_EQ(s.controller.integral.anti_windup, AntiWindup::kConditional);
  EXPECT_TRUE(s.controller.estimator.enabled);
  EXPECT_EQ(s.controller.estimator.forgetting_time, 0.1);
  const Scenario defaults = parse(
      "[controller.integral]\nanti_windup = \"none\"\n[controller.estimator]\n"
      "enabled = false\n",
      robot);
  EXPECT_TRUE(defaults.controller.integral.enabled);
  EXPECT_EQ(defaults.controller.integral.coordinates.size(), 0u);  // -> C.x, C.y, C.z
  EXPECT_EQ(defaults.controller.integral.anti_windup, AntiWindup::kNone);
  EXPECT_FALSE(defaults.controller.estimator.enabled);
  const Scenario scalar = parse("[controller.integral]\nweights = 5.0\n", robot);
  EXPECT_EQ(scalar.controller.integral.weights, VectorXd::Constant(3, 5.0));
}

TEST(Scenario, ErrorsNameTheFileLineAndField) {
  expect_error("[controller.integral]\ncoordinates = [\"C.w\"]\n",
               "test.toml:2: controller.integral.coordinates: SDRE fails: "
               "integral.coordinates has 'C.w'");
  expect_error("[controller.integral]\nweights = [1, 2]\n",
               "controller.integral.weights: expected a number or 3 numbers, got 2 numbers");
  expect_error("[controller.integral]\nweights = -1\n",
               "controller.integral.weights: expected weights > 0");
  expect_error("[controller.integral]\nweights = [2e4, 0, 2e4]\n",
               "test.toml:2: controller.integral.weights: expected weights > 0 (a zero weight "
               "leaves the integral out of the cost: no stabilising gain), got 0 at entry 1");
  expect_error("[controller.integral]\nanti_windup = \"clamp\"\n",
               "controller.integral.anti_windup: expected \"conditional\" or \"none\"");
  expect_error("[controller.integral]\ngain = 1\n", "controller.integral.gain: unknown key");
  expect_error("[controller.estimator]\nforgetting_time = 0\n",
               "controller.estimator.forgetting_time: expected a positive number");
  expect_error("[controller.estimator]\nprior_weight = -2\n",
               "controller.estimator.prior_weight: expected a number >= 0");
  expect_error("[controller]\ntype = \"pid\"\n",
               "test.toml:2: controller.type: expected \"sdre\", \"lqr\", \"open_loop\" or "
               "\"computed_torque\", got \"pid\"");
  expect_error("durration = 3\n", "test.toml:1: durration: unknown key");
  expect_error("[timing]\ngain_rate = \"fast\"\n",
               "test.toml:2: timing.gain_rate: expected a number, got a string");
  expect_error("[timing]\ngain_rate = -5\n", "timing.gain_rate: expected a positive number");
  expect_error("[timing]\nmode = \"discrete\"\n",
               "timing.mode: expected \"continuous\", \"exact\" or \"sampled\"");
  expect_error("[controller]\nQ = [1, 2, 3]\n",
               "test.toml:2: controller.Q: expected a number, 24 numbers (the diagonal) or a 24 x "
               "24 matrix, got 3 numbers");
  expect_error("[controller]\nR = [[1, 2], [3, 4]]\n",
               "test.toml:2: controller.R: expected a number, 12 numbers (the diagonal) or a 12 x "
               "12 matrix, got a 2 x 2 matrix");
  expect_error("[controller]\nR = [[1, 2], [3]]\n",
               "test.toml:2: controller.R[1]: expected 2 numbers, got 1");
  expect_error("[controller]\nkp = [1, 2]\n",
               "test.toml:2: controller.kp: expected a number or 12 numbers, got 2 numbers");
  expect_error("[payload]\nplant = -1\n", "payload.plant: expected a mass >= 0 kg");
  expect_error("[trajectory]\nmiddle = \"wobble\"\n",
               "trajectory.middle: expected \"fixed\", \"follow\" or \"samples\"");
  expect_error("[trajectory]\nmiddle = \"samples\"\n", "trajectory.middle_file");
  expect_error("[trajectory]\ntype = \"samples\"\n", "trajectory.file");
  expect_error("[trajectory]\ntype = \"spiral\"\n",
               "trajectory.type: expected \"paper_path\" or \"samples\"");
  expect_error("[trajectory]\nmiddle_offset = [0, 0]\n",
               "trajectory.middle_offset: expected 3 numbers, got 2");
  expect_error("[timing]\nstop_on_violation = 1\n",
               "timing.stop_on_violation: expected true or false");
  expect_error("controller = 3\n", "controller: expected a table, got an integer");
  expect_error("[timing\nmode = 1\n", "test.toml:1:");
  expect_error("[timing]\nmax_steps = 1.5\n",
               "timing.max_steps: expected an integer from 1 to 1000000000");
  // Beyond long's range: refused before any cast (the cast would be undefined).
  expect_error("[timing]\nmax_steps = 1e300\n",
               "timing.max_steps: expected an integer from 1 to 1000000000");
  const Robot robot = load_robot("dual_stage");
  EXPECT_THROW(read_scenario_file("/nonexistent/scenario.toml", robot), ScenarioError);
}

// Every field of the run settings' field list that has a table is read from that table under
// its key: the gain settings (once only in Python) included. Each field is set to a value
// other than its default, so a field the reader dropped would keep the default.
TEST(Scenario, ReadsEveryRunSettingOfTheFieldList) {
  const Robot robot = load_robot("dual_stage");
  const Scenario s = parse(R"(
[timing]
mode = "sampled"
gain_hold = "zero_order"
max_gain_interval = 0.005
gain_tolerance = 1e-4
atol_velocity = 1e-6
[plant]
saturate_motors = true
measurement_noise_position = 1e-5
measurement_noise_velocity = 2e-5
noise_seed = 42
measurement_delay = 0.002
computation_delay = true
)",
                           robot);
  const SimulationSettings defaults;
  EXPECT_EQ(s.simulation.timing, TimingMode::kSampled);
  EXPECT_EQ(s.simulation.gain_hold, GainHold::kZeroOrder);
  EXPECT_NE(defaults.gain_hold, GainHold::kZeroOrder);
  EXPECT_EQ(s.simulation.max_gain_interval, 0.005);
  EXPECT_EQ(s.simulation.gain_tolerance, 1e-4);
  EXPECT_EQ(s.simulation.atol_velocity, 1e-6);
  EXPECT_TRUE(s.simulation.saturate_motors);
  EXPECT_EQ(s.simulation.measurement_noise_position, 1e-5);
  EXPECT_EQ(s.simulation.measurement_noise_velocity, 2e-5);
  EXPECT_EQ(s.simulation.noise_seed, 42u);
  EXPECT_EQ(s.simulation.measurement_delay, 0.002);
  EXPECT_TRUE(s.simulation.computation_delay);
  // The keys the reader accepts are exactly the list's: each listed key is known to its table
  // (a key the reader did not know would be an "unknown key" error).
  int listed = 0;
  for_each_run_setting([&](const auto& f) {
    if (f.table == nullptr) return;
    ++listed;
    const std::string text = "[" + std::string(f.table) + "]\n" + f.key + " = \"?\"\n";
    try {
      parse(text, robot);
      ADD_FAILURE() << f.key << ": a string accepted";
    } catch (const ScenarioError& error) {
      EXPECT_EQ(std::string(error.what()).find("unknown key"), std::string::npos)
          << f.key << ": " << error.what();
    }
  });
  EXPECT_GE(listed, 18);
  // An empty file leaves every field at SimulationSettings' default.
  const Scenario empty = parse("", robot);
  EXPECT_EQ(empty.simulation.gain_hold, defaults.gain_hold);
  EXPECT_EQ(empty.simulation.max_gain_interval, defaults.max_gain_interval);
  EXPECT_EQ(empty.simulation.gain_tolerance, defaults.gain_tolerance);
}

TEST(Scenario, GainSettingErrorsNameTheFieldExpectedAndGot) {
  expect_error("[timing]\ngain_hold = \"second_order\"\n",
               "test.toml:2: timing.gain_hold: expected \"zero_order\" or \"first_order\", got "
               "\"second_order\"");
  expect_error("[timing]\nmax_gain_interval = 0\n",
               "test.toml:2: timing.max_gain_interval: expected a positive number, got 0");
  expect_error("[timing]\ngain_tolerance = -1\n",
               "test.toml:2: timing.gain_tolerance: expected a number >= 0, got -1");
  expect_error("[timing]\ngain_tolerance = true\n",
               "timing.gain_tolerance: expected a number, got a boolean");
}

}  // namespace
}  // namespace cablerobot
