// Robot files (TOML): the single parser used by the Python package and the executables.
// The format is documented in docs/robot-file.md.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "cablerobot/model/robot.hpp"
#include "cablerobot/model/robot_description.hpp"

namespace cablerobot {

/// What a robot file may ask for. Far above any real robot (the paper's has 2 bodies, 12
/// cables, 24 points); they exist so that no file can exhaust memory or time (a ring of
/// 1e8 points took 2.2 GB). Messages name the bound.
constexpr int kMaxBodies = 32;          ///< [[bodies]] entries
constexpr int kMaxCables = 256;         ///< [[cables]] entries
constexpr int kMaxRingCount = 1024;     ///< points of one ring
constexpr int kMaxPoints = 4096;        ///< named points, rings and [[points]] together
constexpr int kMaxRouteWaypoints = 64;  ///< waypoints of one cable's route
/// Magnitude bounds of every number in SI units: |x| <= kMaxMagnitude, and a positive
/// quantity (mass, inertia, drum radius, torque, speed, limit) >= kMinPositive. Outside them
/// products in the dynamics overflow or the matrices are singular (gravity = -1e308).
constexpr double kMaxMagnitude = 1e6;
constexpr double kMinPositive = 1e-12;

/// A robot file that cannot be used. what() reads
/// "<file>: <field>: expected <what>, got <what came>".
class RobotFileError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// Parses TOML text; `source` names it in messages (a path or "built-in robot 'x'").
/// @throws RobotFileError on any syntax or content error.
RobotDescription parse_robot_toml(const std::string& text, const std::string& source);

/// Reads and parses a robot file. @throws RobotFileError (also if the file cannot be read).
RobotDescription read_robot_file(const std::string& path);

/// Names of the robots built into the library ("dual_stage", "single_stage").
std::vector<std::string> builtin_robot_names();

/// TOML text of a built-in robot. @throws std::invalid_argument for an unknown name.
std::string builtin_robot_toml(const std::string& name);

/// A built-in robot by name, or else a robot file by path. @throws RobotFileError.
Robot load_robot(const std::string& name_or_path);

}  // namespace cablerobot
