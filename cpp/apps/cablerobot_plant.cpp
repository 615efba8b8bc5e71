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

#include "app_main.hpp"
#include "cablerobot/realtime/plant.hpp"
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
  apps::CommandLine args(argc, argv);
  std::vector<std::string> positional;
  realtime::PlantSettings settings;
  std::string controller, listen = "127.0.0.1:0", out;
  double duration = 0.0;
  bool quiet = false;
  try {
    while (args.next()) {
      if (args.is("-h") || args.is("--help")) {
        std::fputs(kUsage, stdout);
        return 0;
      } else if (args.is("--controller")) {
        controller = args.value();
      } else if (args.is("--listen")) {
        listen = args.value();
      } else if (args.is("--rate")) {
        settings.rate = apps::positive_number(args.arg(), args.value());
      } else if (args.is("--duration")) {
        duration = apps::positive_number(args.arg(), args.value());
      } else if (args.is("--reply-timeout")) {
        settings.reply_timeout = apps::positive_number(args.arg(), args.value());
      } else if (args.is("--reply-wait")) {
        settings.reply_wait = apps::positive_number(args.arg(), args.value());
      } else if (args.is("--out")) {
        out = args.value();
      } else if (args.is("--no-real-time")) {
        settings.real_time = false;
      } else if (args.is("--quiet")) {
        quiet = true;
      } else {
        args.positional_or_unknown();
      }
    }
    positional = args.robot_and_scenario();
    if (controller.empty()) throw std::invalid_argument("--controller HOST:PORT is required");
  } catch (const std::invalid_argument& error) {
    std::fprintf(stderr, "cablerobot-plant: %s\n%s", error.what(), kUsage);
    return 2;
  }

  return apps::exit_status_of("cablerobot-plant", [&] {
    const apps::ScenarioSetup setup(positional[0], positional[1]);
    const Robot& robot = setup.robot;
    const Scenario& scenario = setup.scenario;
    settings.duration = duration > 0.0                       ? duration
                        : scenario.simulation.duration > 0.0 ? scenario.simulation.duration
                                                             : setup.trajectory->duration();
    settings.payload = scenario.simulation.payload;
    settings.rtol = scenario.simulation.rtol;
    settings.atol = scenario.simulation.atol;
    settings.atol_velocity = scenario.simulation.atol_velocity;
    const realtime::Endpoint peer = realtime::parse_endpoint(controller, "--controller");
    realtime::UdpSocket socket(realtime::parse_endpoint(listen, "--listen"));
    std::signal(SIGINT, on_stop);
    std::signal(SIGTERM, on_stop);
    const realtime::PlantResult r =
        realtime::run_plant(robot, *setup.trajectory, settings, socket, peer, g_stop);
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
  });
}
