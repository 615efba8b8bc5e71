// cablerobot-run: one closed-loop run without Python (for embedded use and scripts).
//
//   cablerobot-run ROBOT SCENARIO [--out FILE] [--quiet]
//
// ROBOT is a built-in robot name (dual_stage, single_stage) or a robot file; SCENARIO a
// scenario file (docs/scenario-file.md). Writes the recorded samples as CSV (to --out, else
// the scenario's `output`, else nowhere), prints the run's summary and the controller's
// compute time per gain update and per feedback evaluation (median, p99, max).
// Exit status: 0 run completed (limit violations are reported, not failures), 1 the
// simulation failed (CVODE, no stabilising gain, unstable sampled loop, a singular model),
// 2 bad arguments or files.
#include <cstdio>
#include <cstring>
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "cablerobot/control/sdre.hpp"
#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/model/text_file.hpp"
#include "cablerobot/simulation/scenario.hpp"
#include "cablerobot/simulation/simulator.hpp"

namespace {

constexpr const char* kUsage =
    "usage: cablerobot-run ROBOT SCENARIO [--out FILE] [--quiet]\n"
    "  ROBOT     built-in robot name (dual_stage, single_stage) or robot file (.toml)\n"
    "  SCENARIO  scenario file (.toml): controller, trajectory, payloads, timing, output\n"
    "  --out     CSV file for the recorded samples (overrides the scenario's output)\n"
    "  --quiet   print only errors\n";

const char* kCoordinateNames[6] = {"x", "y", "z", "psi", "theta", "phi"};

std::string cable_name(const cablerobot::Robot& robot, int index) {
  if (index < 0 || index >= robot.num_cables()) return "-";
  return robot.description().cables[index].name;
}

void print_summary(const cablerobot::Robot& robot, const cablerobot::Scenario& scenario,
                   const cablerobot::SimulationResult& r) {
  using std::printf;
  printf("robot %s, controller %s, timing %s, payload %.6g kg (model %.6g kg)\n",
         robot.description().name.c_str(), r.controller_name.c_str(), r.timing.c_str(),
         scenario.simulation.payload, scenario.controller.model_payload);
  printf("samples %ld, t = %.6g .. %.6g s%s\n", static_cast<long>(r.t.size()),
         r.t.size() ? r.t(0) : 0.0, r.t.size() ? r.t(r.t.size() - 1) : 0.0,
         r.stopped_early ? " (stopped early at a limit violation)" : "");
  printf("summary:\n");
  printf("  max_position_error  %.6e m      at t = %.6g s\n", r.max_position_error.value,
         r.max_position_error.time);
  printf("  min_torque_margin   %.6e N m    at t = %.6g s, motor %s\n", r.min_torque_margin.value,
         r.min_torque_margin.time, cable_name(robot, r.min_torque_margin.index).c_str());
  printf("  max_abs_torque      %.6e N m    at t = %.6g s, motor %s\n", r.max_abs_torque.value,
         r.max_abs_torque.time, cable_name(robot, r.max_abs_torque.index).c_str());
  printf("  min_tension         %.6e N      at t = %.6g s, cable %s\n", r.min_tension_worst.value,
         r.min_tension_worst.time, cable_name(robot, r.min_tension_worst.index).c_str());
  printf("  min_cable_distance  %.6e m      at t = %.6g s, cables %s / %s\n",
         r.min_cable_distance_worst.value, r.min_cable_distance_worst.time,
         cable_name(robot, r.min_cable_distance_worst.index).c_str(),
         cable_name(robot, r.min_cable_distance_worst.index2).c_str());
  if (scenario.simulation.saturate_motors) {
    const cablerobot::TorqueClippingSummary& c = r.torque_clipping_summary;
    printf("  max_torque_clipping %.6e N m    at t = %.6g s, motor %s (%ld samples clipped)\n",
           c.max.value, c.max.time, cable_name(robot, c.max.index).c_str(), c.clipped_samples);
  }
  if (r.has_violation) {
    printf("first limit violation: %s at t = %.6g s (value %.6g, limit %.6g",
           r.violation.limit.c_str(), r.violation.time, r.violation.value, r.violation.limit_value);
    if (r.violation.index >= 0) printf(", %s", cable_name(robot, r.violation.index).c_str());
    if (r.violation.index2 >= 0) printf(" / %s", cable_name(robot, r.violation.index2).c_str());
    printf(")\n");
  } else {
    printf("no limit violated\n");
  }
  const cablerobot::ControllerSettings& c = scenario.controller;
  const int k =
      c.integral.enabled
          ? static_cast<int>(cablerobot::integral_coordinates(robot, c.integral.coordinates).size())
          : 0;
  if (c.integral.enabled) {
    printf("integral action on %d coordinates (", k);
    const std::vector<int> idx = cablerobot::integral_coordinates(robot, c.integral.coordinates);
    for (std::size_t i = 0; i < idx.size(); ++i)
      printf("%s%s.%s", i ? ", " : "", robot.description().bodies[idx[i] / 6].name.c_str(),
             kCoordinateNames[idx[i] % 6]);
    printf("), anti-windup %s: integral held at %ld of %ld updates\n",
           cablerobot::to_string(c.integral.anti_windup).c_str(), r.controller.integral_frozen,
           r.controller.state_advances);
  }
  if (c.estimator.enabled)
    printf(
        "payload estimator (forgetting time %.6g s): estimate %.6g kg at the end, %ld of %ld "
        "updates skipped (saturated)\n",
        c.estimator.forgetting_time, r.controller.model_payload, r.controller.estimator_skipped,
        r.controller.state_advances);
  printf("controller compute time [us]:   count      median       p99       max\n");
  if (k > 0 || c.estimator.enabled)
    printf(
        "  (a gain update here: the integral/estimator advance and, SDRE, the CARE of %d "
        "states)\n",
        2 * robot.num_coordinates() + k);
  printf("  per gain update          %10ld %11.3f %9.3f %9.3f\n", r.gain_update_time.count,
         r.gain_update_time.median_us, r.gain_update_time.p99_us, r.gain_update_time.max_us);
  printf("  per feedback evaluation  %10ld %11.3f %9.3f %9.3f\n", r.feedback_time.count,
         r.feedback_time.median_us, r.feedback_time.p99_us, r.feedback_time.max_us);
  printf("integrator: %ld steps, %ld right-hand sides (+%ld for Jacobians), %ld restarts\n",
         r.integrator.steps, r.integrator.rhs_evaluations, r.integrator.jacobian_rhs_evaluations,
         r.integrator.reinitialisations);
  printf("wall time %.3f s\n", r.wall_time_s);
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> positional;
  std::string out;
  bool quiet = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "-h" || arg == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    } else if (arg == "--out") {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "cablerobot-run: --out needs a file name\n%s", kUsage);
        return 2;
      }
      out = argv[++i];
    } else if (arg == "--quiet") {
      quiet = true;
    } else if (arg.size() > 1 && arg[0] == '-') {
      std::fprintf(stderr, "cablerobot-run: unknown option '%s'\n%s", arg.c_str(), kUsage);
      return 2;
    } else {
      positional.push_back(arg);
    }
  }
  if (positional.size() != 2) {
    std::fprintf(stderr, "cablerobot-run: expected ROBOT and SCENARIO, got %zu arguments\n%s",
                 positional.size(), kUsage);
    return 2;
  }

  try {
    const cablerobot::Robot robot = cablerobot::load_robot(positional[0]);
    const cablerobot::Scenario scenario = cablerobot::read_scenario_file(positional[1], robot);
    const cablerobot::TrajectoryPtr trajectory =
        cablerobot::make_trajectory(robot, scenario.trajectory);
    if (out.empty()) out = scenario.output;
    // Before the run: an output that cannot be written is found in milliseconds, not after it.
    if (!out.empty()) cablerobot::check_output_path(out, "cablerobot-run");
    const cablerobot::SimulationResult result =
        cablerobot::simulate(robot, *trajectory, scenario.controller, scenario.simulation);
    if (!out.empty()) {
      try {
        cablerobot::write_samples_csv(robot, result, out);
      } catch (const std::runtime_error& error) {  // an output file that cannot be written
        std::fprintf(stderr, "cablerobot-run: %s\n", error.what());
        return 2;
      }
    }
    if (!quiet) {
      print_summary(robot, scenario, result);
      if (!out.empty()) std::printf("samples written to %s\n", out.c_str());
    }
    return 0;
  } catch (const cablerobot::OutputError& error) {
    std::fprintf(stderr, "cablerobot-run: %s\n", error.what());
    return 2;
  } catch (const cablerobot::SimulationError& error) {
    std::fprintf(stderr, "cablerobot-run: %s\n", error.what());
    return 1;
  } catch (const std::invalid_argument& error) {
    std::fprintf(stderr, "cablerobot-run: %s\n", error.what());
    return 2;
  } catch (const std::runtime_error& error) {  // a numerical failure of the model
    std::fprintf(stderr, "cablerobot-run: %s\n", error.what());
    return 1;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "cablerobot-run: %s\n", error.what());
    return 2;
  }
}
