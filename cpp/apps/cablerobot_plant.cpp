// cablerobot-plant: the plant process for software in the loop. Simulates the robot of a
// scenario in real time and exchanges datagrams with cablerobot-controller
// (docs/embedded.md).
//
//   cablerobot-plant ROBOT SCENARIO --controller HOST:PORT [--listen HOST:PORT] [--rate HZ]
//                    [--duration S] [--reply-timeout S] [--reply-wait S] [--out CSV]
//                    [--no-real-time] [--quiet]
//
// Prints the tracking (largest end-effector position error against the robot file's
// max_tracking_error) and the counters of missed, held and stale replies.
// Exit status: 0 the run completed (a tracking error beyond the bound is reported, not a
// failure), 1 a numerical failure (CVODE), 2 bad arguments or files, 3 the controller sent
// its safe stop before the end.
#include <atomic>
#include <csignal>
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/realtime/plant.hpp"
#include "cablerobot/simulation/scenario.hpp"
#include "cli_numbers.hpp"

namespace {

constexpr const char* kUsage =
    "usage: cablerobot-plant ROBOT SCENARIO --controller HOST:PORT [--listen HOST:PORT]\n"
    "           [--rate HZ] [--duration S] [--reply-timeout S] [--reply-wait S] [--out CSV]\n"
    "           [--no-real-time] [--quiet]\n"
    "  ROBOT        built-in robot name or robot file (.toml)\n"
    "  SCENARIO     scenario file: trajectory, plant payload, duration, tolerances\n"
    "  --controller address of cablerobot-controller\n"
    "  --listen     own address (default 127.0.0.1:0, any free port)\n"
    "  --rate       state rate (default 1000 Hz)\n"
    "  --duration   plant time (default the scenario's duration)\n"
    "  --reply-timeout  a reply later than this is late (default 0.9 periods)\n"
    "  --reply-wait  wait this long for a reply before holding the previous torques\n"
    "               (default: the reply timeout; longer: late replies are still applied)\n"
    "  --out        CSV of the samples (t, X, X_desired, torques, position_error)\n"
    "  --no-real-time  do not pace the periods by the wall clock\n";

std::atomic<bool> g_stop{false};
extern "C" void on_stop(int) { g_stop.store(true); }

}  // namespace

int main(int argc, char** argv) {
  using namespace cablerobot;
  std::vector<std::string> positional;
  realtime::PlantSettings settings;
  std::string controller, listen = "127.0.0.1:0", out;
  double duration = 0.0;
  bool quiet = false;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string arg = argv[i];
      const auto value = [&]() -> std::string {
        if (i + 1 >= argc) throw std::invalid_argument(arg + " needs a value");
        return argv[++i];
      };
      if (arg == "-h" || arg == "--help") {
        std::fputs(kUsage, stdout);
        return 0;
      } else if (arg == "--controller") {
        controller = value();
      } else if (arg == "--listen") {
        listen = value();
      } else if (arg == "--rate") {
        settings.rate = apps::positive_number(arg, value());
      } else if (arg == "--duration") {
        duration = apps::positive_number(arg, value());
      } else if (arg == "--reply-timeout") {
        settings.reply_timeout = apps::positive_number(arg, value());
      } else if (arg == "--reply-wait") {
        settings.reply_wait = apps::positive_number(arg, value());
      } else if (arg == "--out") {
        out = value();
      } else if (arg == "--no-real-time") {
        settings.real_time = false;
      } else if (arg == "--quiet") {
        quiet = true;
      } else if (arg.size() > 1 && arg[0] == '-') {
        throw std::invalid_argument("unknown option '" + arg + "'");
      } else {
        positional.push_back(arg);
      }
    }
    if (positional.size() != 2)
      throw std::invalid_argument("expected ROBOT and SCENARIO, got " +
                                  std::to_string(positional.size()) + " arguments");
    if (controller.empty()) throw std::invalid_argument("--controller HOST:PORT is required");
  } catch (const std::invalid_argument& error) {
    std::fprintf(stderr, "cablerobot-plant: %s\n%s", error.what(), kUsage);
    return 2;
  }

  try {
    const Robot robot = load_robot(positional[0]);
    const Scenario scenario = read_scenario_file(positional[1], robot);
    const TrajectoryPtr trajectory = make_trajectory(robot, scenario.trajectory);
    settings.duration = duration > 0.0                       ? duration
                        : scenario.simulation.duration > 0.0 ? scenario.simulation.duration
                                                             : trajectory->duration();
    settings.payload = scenario.simulation.payload;
    settings.rtol = scenario.simulation.rtol;
    settings.atol = scenario.simulation.atol;
    settings.atol_velocity = scenario.simulation.atol_velocity;
    const realtime::Endpoint peer = realtime::parse_endpoint(controller, "--controller");
    realtime::UdpSocket socket(realtime::parse_endpoint(listen, "--listen"));
    std::signal(SIGINT, on_stop);
    std::signal(SIGTERM, on_stop);
    const realtime::PlantResult r =
        realtime::run_plant(robot, *trajectory, settings, socket, peer, g_stop);
    if (!out.empty()) realtime::write_plant_csv(robot, r, out);
    const double bound = robot.description().limits.max_tracking_error;
    if (!quiet) {
      std::printf("plant: %ld periods of %.6g s (t = 0 .. %.6g s)%s\n", r.steps,
                  1.0 / settings.rate, r.t.size() ? r.t(r.t.size() - 1) : 0.0,
                  settings.real_time ? " in real time" : "");
      std::printf(
          "replies: late %ld, missed %ld (previous torques held), gain held %ld, stale %ld, "
          "malformed %ld; periods overrun %ld\n",
          r.late_replies, r.missed_replies, r.gain_held_replies, r.stale_replies, r.malformed,
          r.overruns);
      std::printf("max_position_error %.6e m at t = %.6g s (bound %.6g m: %s)\n",
                  r.max_position_error, r.max_position_error_time, bound,
                  r.max_position_error <= bound ? "within" : "EXCEEDED");
      if (!out.empty()) std::printf("samples written to %s\n", out.c_str());
    }
    if (r.controller_stopped) {
      std::fprintf(stderr, "cablerobot-plant: the controller sent its safe stop at t = %.6g s\n",
                   r.t.size() ? r.t(r.t.size() - 1) : 0.0);
      return 3;
    }
    return 0;
  } catch (const std::invalid_argument& error) {
    std::fprintf(stderr, "cablerobot-plant: %s\n", error.what());
    return 2;
  } catch (const realtime::SocketError& error) {
    std::fprintf(stderr, "cablerobot-plant: %s\n", error.what());
    return 2;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "cablerobot-plant: %s\n", error.what());
    return 1;
  }
}
