// libFuzzer target: the scenario-file parser for the built-in dual_stage robot, and the
// trajectory it describes (no file is read: relative paths resolve under a missing
// directory). A bad file must end in ScenarioError / std::invalid_argument (or a
// std::runtime_error for a numerical failure of the path); anything else
// escaping, a crash or undefined behaviour is a bug (its input goes into
// fuzz/corpus/scenario).
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/model/text_file.hpp"
#include "cablerobot/simulation/scenario.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const cablerobot::Robot robot = cablerobot::load_robot("dual_stage");
  if (size > cablerobot::kMaxConfigFileBytes) return 0;
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const cablerobot::Scenario scenario =
        cablerobot::parse_scenario_toml(text, "fuzz.toml", "/nonexistent-fuzz-dir", robot);
    (void)cablerobot::make_trajectory(robot, scenario.trajectory);
  } catch (const std::invalid_argument&) {
  } catch (const std::runtime_error&) {  // a numerical failure, reported as one
  }
  return 0;
}
