// libFuzzer target: the robot-file parser and the model built from what it accepts
// (scripts/sanitize.sh builds it with AddressSanitizer and UndefinedBehaviorSanitizer).
// A bad file must end in RobotFileError (std::invalid_argument) or, for a robot the
// statics cannot handle, std::runtime_error; anything else escaping, a crash, a leak or
// undefined behaviour is a bug, and its input goes into fuzz/corpus/robot.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "cablerobot/model/robot.hpp"
#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/model/text_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size > cablerobot::kMaxConfigFileBytes) return 0;  // read_text_file refuses these
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const cablerobot::Robot robot(cablerobot::parse_robot_toml(text, "fuzz.toml"));
    // What `cablerobot check` does with a robot the loader accepts.
    try {
      (void)robot.static_tensions(robot.home(), 0.5);
      (void)robot.wrench_condition_number(robot.home());
    } catch (const std::runtime_error&) {
    }
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
