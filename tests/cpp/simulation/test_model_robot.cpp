// The controller built from another robot than the plant (simulate(plant, model, ...)): a
// model robot whose end-effector is 0.25 kg heavier gives the same run as the plant's own
// robot with a 0.25 kg model payload (the payload is a point mass at the body's origin), and
// robots of other sizes are refused.
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/simulation/simulator.hpp"
#include "cablerobot/trajectory/trajectory.hpp"

namespace cablerobot {
namespace {

Robot heavier_end_effector() {
  std::string text = builtin_robot_toml("dual_stage");
  const std::string key = "mass = 1.09";
  const auto at = text.find(key);
  EXPECT_NE(at, std::string::npos);
  text.replace(at, key.size(), "mass = 1.34");
  return Robot(parse_robot_toml(text, "dual_stage, C 0.25 kg heavier"));
}

TEST(ModelRobot, HeavierBodyEqualsModelPayload) {
  const Robot plant = load_robot("dual_stage");
  const Robot model = heavier_end_effector();
  PaperPathSettings path_settings;
  path_settings.duration = 2.0;
  const TrajectoryPtr path = make_paper_path(plant, path_settings);
  SimulationSettings settings;
  settings.payload = 0.5;
  settings.duration = 0.05;
  settings.output_dt = 5e-3;
  ControllerSettings knows;
  knows.model_payload = 0.25;
  ControllerSettings heavier;
  heavier.model_payload = 0.0;
  const SimulationResult reference = simulate(plant, *path, knows, settings);
  const SimulationResult split = simulate(plant, model, *path, heavier, settings);
  const SimulationResult unaware = simulate(plant, *path, heavier, settings);
  ASSERT_EQ(split.torques.rows(), reference.torques.rows());
  EXPECT_LT((split.torques - reference.torques).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((split.X - reference.X).cwiseAbs().maxCoeff(), 1e-12);
  // the model robot is really used: the nominal model without the payload differs
  EXPECT_GT((unaware.torques - reference.torques).cwiseAbs().maxCoeff(), 1e-3);
}

TEST(ModelRobot, OtherSizesAreRefused) {
  const Robot plant = load_robot("dual_stage");
  const Robot single = load_robot("single_stage");
  const TrajectoryPtr path = make_paper_path(plant, PaperPathSettings{});
  SimulationSettings settings;
  settings.duration = 0.01;
  try {
    simulate(plant, single, *path, ControllerSettings{}, settings);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("simulate fails: the controller's model robot "
                                         "'single_stage' has 1 bodies and 6 cables"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace cablerobot
