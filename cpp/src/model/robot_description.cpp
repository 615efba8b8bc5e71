// The motor's torque-speed envelope (declared in cablerobot/model/robot_description.hpp).
#include "cablerobot/model/robot_description.hpp"

#include <cmath>

namespace cablerobot {

double Motor::torque_limit(double speed) const {
  return stall_torque * (1.0 - std::abs(speed) / free_speed);
}

}  // namespace cablerobot
