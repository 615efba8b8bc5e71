// Scenario files (TOML) of the standalone executable cablerobot-run: controller, trajectory,
// payloads, timing, duration and output path of one closed-loop run. The format is
// documented in docs/scenario-file.md.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "cablerobot/control/controller.hpp"
#include "cablerobot/simulation/simulator.hpp"
#include "cablerobot/trajectory/trajectory.hpp"

namespace cablerobot {

/// A scenario that cannot be used. what() reads "<file>: <field>: expected <what>, got <what
/// came>" (or the TOML syntax error with its line and column).
class ScenarioError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// The trajectory part of a scenario.
struct TrajectorySpec {
  enum class Type { kPaperPath, kSamples };
  Type type = Type::kPaperPath;
  PaperPathSettings paper;  ///< for kPaperPath (middle_trajectory filled by make_trajectory)
  std::string middle_file;  ///< kPaperPath with middle = "samples": CSV of B's 6 coordinates
  std::string file;         ///< kSamples: CSV "t, X_1..X_n" (absolute path)
  SplineBoundary boundary = SplineBoundary::kNatural;
};

/// Everything a scenario file says. Relative file names are resolved against the scenario
/// file's directory.
struct Scenario {
  std::string source;
  /// Q, R (a number times I, a diagonal or a full matrix in the file) and kp, kd (a number
  /// for every coordinate or one per coordinate) expanded to the robot's sizes.
  ControllerSettings controller;
  TrajectorySpec trajectory;
  SimulationSettings simulation;
  bool model_payload_given = false;
  std::string output;  ///< CSV output path ("" = none)
};

/// Parses scenario TOML; `source` names it in messages, `base_directory` resolves relative
/// file names. Weights given as a number or a diagonal are expanded for `robot`.
/// `other_keys`: top-level keys a file that embeds a scenario reads itself (a study file's
/// [parameters], [design], ...), left alone here; any other unknown key is an error.
/// @throws ScenarioError for syntax errors, unknown keys, wrong types or values.
Scenario parse_scenario_toml(const std::string& text, const std::string& source,
                             const std::string& base_directory, const Robot& robot,
                             const std::vector<std::string>& other_keys = {});

/// Reads and parses a scenario file. @throws ScenarioError (also if it cannot be read).
Scenario read_scenario_file(const std::string& path, const Robot& robot);

/// The scenario's desired trajectory for `robot` (reads the CSV files it names).
/// @throws ScenarioError / std::invalid_argument for unreadable or inconsistent files.
TrajectoryPtr make_trajectory(const Robot& robot, const TrajectorySpec& spec);

}  // namespace cablerobot
