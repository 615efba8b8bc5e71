// What the real-time executables (cablerobot-controller, cablerobot-plant) share: reading the
// command line, loading ROBOT and SCENARIO, and the exit statuses of failures.
#pragma once

#include <cstdio>
#include <exception>
#include <stdexcept>
#include <string>
#include <vector>

#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/realtime/udp.hpp"
#include "cablerobot/simulation/scenario.hpp"

namespace cablerobot::apps {

/// The command line, read option by option; what is not an option is positional.
class CommandLine {
 public:
  CommandLine(int argc, char** argv) : argc_(argc), argv_(argv) {}

  /// Moves to the next argument; false after the last.
  bool next() {
    if (++index_ >= argc_) return false;
    arg_ = argv_[index_];
    return true;
  }
  const std::string& arg() const { return arg_; }
  bool is(const char* option) const { return arg_ == option; }
  /// The value of the current option (the next argument). @throws std::invalid_argument.
  std::string value() {
    if (index_ + 1 >= argc_) throw std::invalid_argument(arg_ + " needs a value");
    return argv_[++index_];
  }
  /// The current argument is no known option: kept if positional, else refused.
  /// @throws std::invalid_argument "unknown option '<arg>'".
  void positional_or_unknown() {
    if (arg_.size() > 1 && arg_[0] == '-')
      throw std::invalid_argument("unknown option '" + arg_ + "'");
    positional_.push_back(arg_);
  }
  /// The positional arguments ROBOT and SCENARIO. @throws std::invalid_argument otherwise.
  const std::vector<std::string>& robot_and_scenario() const {
    if (positional_.size() != 2)
      throw std::invalid_argument("expected ROBOT and SCENARIO, got " +
                                  std::to_string(positional_.size()) + " arguments");
    return positional_;
  }

 private:
  int argc_;
  char** argv_;
  int index_ = 0;
  std::string arg_;
  std::vector<std::string> positional_;
};

/// The robot, its scenario and the scenario's trajectory, built in place (the scenario and
/// the trajectory refer to the robot, so this is neither copied nor moved).
struct ScenarioSetup {
  ScenarioSetup(const std::string& robot_name, const std::string& scenario_file)
      : robot(load_robot(robot_name)),
        scenario(read_scenario_file(scenario_file, robot)),
        trajectory(make_trajectory(robot, scenario.trajectory)) {}
  ScenarioSetup(const ScenarioSetup&) = delete;
  ScenarioSetup& operator=(const ScenarioSetup&) = delete;

  const Robot robot;
  const Scenario scenario;
  const TrajectoryPtr trajectory;
};

/// `body()`'s exit status, or for a failure "<program>: <message>" on stderr and 2 (bad
/// arguments, files or sockets: std::invalid_argument, SocketError) or 1 (anything else, a
/// numerical failure).
template <class Body>
int exit_status_of(const char* program, Body&& body) {
  try {
    return body();
  } catch (const std::invalid_argument& error) {
    std::fprintf(stderr, "%s: %s\n", program, error.what());
    return 2;
  } catch (const realtime::SocketError& error) {
    std::fprintf(stderr, "%s: %s\n", program, error.what());
    return 2;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "%s: %s\n", program, error.what());
    return 1;
  }
}

}  // namespace cablerobot::apps
