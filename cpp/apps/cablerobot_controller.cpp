// cablerobot-controller: the controller process. Runs only the controller of a scenario at a
// fixed rate against a plant over UDP (docs/embedded.md, "Protocol").
//
//   cablerobot-controller ROBOT SCENARIO [--listen HOST:PORT] [--rate HZ] [--deadline US]
//                         [--no-deadline-policy] [--plant-timeout S] [--first-state-timeout S]
//                         [--safe hold|zero] [--max-time-step S] [--speed-factor F]
//                         [--max-refusals N] [--gain-tolerance TOL] [--quiet]
//
// The scenario gives the controller (type, weights, gains, model payload) and the desired
// trajectory; the plant's states arrive on --listen, each answered with torques. On exit (and
// on SIGUSR1) it prints the counters and the cycle timing (median, p99, max).
// Exit status: 0 the plant finished (or Ctrl-C/SIGTERM), 1 a numerical failure (no initial
// gain), 2 bad arguments or files, 3 the plant stopped sending, never came, or sent
// --max-refusals refused states in a row (safe torques were sent to it).
#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "app_main.hpp"
#include "cablerobot/realtime/controller_server.hpp"
#include "cli_numbers.hpp"

namespace {

constexpr const char* kUsage =
    "usage: cablerobot-controller ROBOT SCENARIO [--listen HOST:PORT] [--rate HZ]\n"
    "           [--deadline US] [--no-deadline-policy] [--plant-timeout S]\n"
    "           [--first-state-timeout S] [--safe hold|zero] [--max-time-step S]\n"
    "           [--speed-factor F] [--max-refusals N] [--gain-tolerance TOL] [--quiet]\n"
    "  ROBOT      built-in robot name (dual_stage, single_stage) or robot file (.toml)\n"
    "  SCENARIO   scenario file (.toml): its controller and trajectory are used\n"
    "  --listen   address for the plant's states (default 127.0.0.1:47800; port 0: any)\n"
    "  --rate     the plant's state rate, for the default deadline (default 1000 Hz)\n"
    "  --deadline per-cycle deadline in microseconds (default half a period)\n"
    "  --no-deadline-policy  solve the SDRE gain inside the cycle (default: in a worker\n"
    "             thread, keeping the previous gain when the update is late)\n"
    "  --plant-timeout  no state for this long = plant lost (default 0.1 s)\n"
    "  --first-state-timeout  wait this long for the first state (default 10 s)\n"
    "  --safe     torques sent when stopping without a plant: hold (static torques of the\n"
    "             last accepted pose, default) or zero; also the answer to a refused state\n"
    "  --max-time-step  largest plant-time step between accepted states (default 0.1 s)\n"
    "  --speed-factor   motor speeds accepted up to this times the no-load speed (default 2)\n"
    "  --max-refusals   this many refused states in a row stop the controller (default 10)\n"
    "  --gain-tolerance keep the previous CARE solution when its gain is estimated within\n"
    "             this relative error (default 0: every gain update solves)\n";

std::atomic<bool> g_stop{false};
std::atomic<bool> g_report{false};

extern "C" void on_stop(int) { g_stop.store(true); }
extern "C" void on_report(int) { g_report.store(true); }

}  // namespace

int main(int argc, char** argv) {
  using namespace cablerobot;
  std::vector<std::string> positional;
  realtime::ServerSettings settings;
  std::string listen = "127.0.0.1:47800";
  bool quiet = false;
  apps::CommandLine args(argc, argv);
  try {
    while (args.next()) {
      const std::string arg = args.arg();
      const auto value = [&args] { return args.value(); };
      if (arg == "-h" || arg == "--help") {
        std::fputs(kUsage, stdout);
        return 0;
      } else if (arg == "--listen") {
        listen = value();
      } else if (arg == "--rate") {
        settings.rate = apps::positive_number(arg, value());
      } else if (arg == "--deadline") {
        settings.deadline = 1e-6 * apps::positive_number(arg, value());
      } else if (arg == "--no-deadline-policy") {
        settings.deadline_policy = false;
      } else if (arg == "--plant-timeout") {
        settings.plant_timeout = apps::positive_number(arg, value());
      } else if (arg == "--first-state-timeout") {
        settings.first_state_timeout = apps::positive_number(arg, value());
      } else if (arg == "--safe") {
        const std::string s = value();
        if (s == "hold")
          settings.safe_torques = realtime::SafeTorques::kHold;
        else if (s == "zero")
          settings.safe_torques = realtime::SafeTorques::kZero;
        else
          throw std::invalid_argument("--safe must be 'hold' or 'zero', got '" + s + "'");
      } else if (arg == "--gain-tolerance") {
        settings.gain_tolerance = apps::positive_number(arg, value(), true);
      } else if (arg == "--max-time-step") {
        settings.max_time_step = apps::positive_number(arg, value());
      } else if (arg == "--speed-factor") {
        settings.speed_factor = apps::positive_number(arg, value());
      } else if (arg == "--max-refusals") {
        const std::string text = value();
        const double count = apps::positive_number(arg, text);
        if (count != std::floor(count) || count > 1e9)
          throw std::invalid_argument(
              "--max-refusals must be an integer from 1 to 1000000000, got '" + text + "'");
        settings.max_refusals = static_cast<int>(count);
      } else if (arg == "--quiet") {
        quiet = true;
      } else {
        args.positional_or_unknown();
      }
    }
    positional = args.robot_and_scenario();
  } catch (const std::invalid_argument& error) {
    std::fprintf(stderr, "cablerobot-controller: %s\n%s", error.what(), kUsage);
    return 2;
  }

  return apps::exit_status_of("cablerobot-controller", [&] {
    const apps::ScenarioSetup setup(positional[0], positional[1]);
    const Robot& robot = setup.robot;
    const Scenario& scenario = setup.scenario;
    const TrajectoryPtr& trajectory = setup.trajectory;
    realtime::UdpSocket socket(realtime::parse_endpoint(listen, "--listen"));
    realtime::ControllerServer server(robot, *trajectory, scenario.controller, settings, socket);
    std::signal(SIGINT, on_stop);
    std::signal(SIGTERM, on_stop);
    std::signal(SIGUSR1, on_report);
    if (!quiet) {
      std::printf(
          "cablerobot-controller: %s on %s, listening on 127.0.0.1:%u (deadline %.1f us, "
          "deadline policy %s)\n",
          to_string(scenario.controller.type).c_str(), robot.description().name.c_str(),
          socket.local_port(), server.statistics().deadline_s * 1e6,
          settings.deadline_policy ? "on" : "off");
      std::fflush(stdout);
    }
    const realtime::StopReason reason = server.run(g_stop, &g_report);
    const realtime::ServerStatistics& s = server.statistics();
    if (reason == realtime::StopReason::kPlantLost) {
      std::fprintf(
          stderr,
          "cablerobot-controller: the plant stopped sending (no state for %.3g s after "
          "state #%u at t = %.6g s): sent the safe torques (%s) and stopped\n",
          settings.plant_timeout, s.last_sequence, s.last_time,
          settings.safe_torques == realtime::SafeTorques::kHold ? "hold the last pose" : "zero");
    } else if (reason == realtime::StopReason::kStatesRefused) {
      std::fprintf(stderr,
                   "cablerobot-controller: %d state%s in a row refused (the last, %s): sent the "
                   "safe torques (%s) and stopped\n",
                   s.refused_in_a_row, s.refused_in_a_row == 1 ? "" : "s",
                   server.describe_last_refusal().c_str(),
                   settings.safe_torques == realtime::SafeTorques::kHold
                       ? "hold the last accepted pose"
                       : "zero");
    } else if (reason == realtime::StopReason::kNoPlant) {
      std::fprintf(stderr, "cablerobot-controller: no plant sent a state within %.3g s\n",
                   settings.first_state_timeout);
    }
    if (!quiet) {
      std::printf("stopped: %s\n", realtime::to_string(reason));
      server.print_statistics(stdout);
      if (!s.last_failure.empty()) std::printf("last gain failure: %s\n", s.last_failure.c_str());
    }
    return reason == realtime::StopReason::kPlantLost || reason == realtime::StopReason::kNoPlant ||
                   reason == realtime::StopReason::kStatesRefused
               ? 3
               : 0;
  });
}
