// Times the closed loop of dual_stage on the paper's path (not a test):
//   build/cpp/bench_controller_paper_path [duration_s] [controller] [timing] [restart|continue]
//                                         [rtol] [atol] [gain_rate]
// prints wall time, per-gain-update and per-feedback compute time, integrator counters and
// the worst tracking error. OPENBLAS_NUM_THREADS=1 is advised.
#include <cstdio>
#include <cstdlib>
#include <string>

#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/simulation/simulator.hpp"
#include "cablerobot/trajectory/trajectory.hpp"
#include "timing.hpp"

int main(int argc, char** argv) {
  using namespace cablerobot;
  const bool quick = cablerobot_bench::quick_mode(argc, argv);
  const double duration = argc > 1 ? std::atof(argv[1]) : (quick ? 0.5 : 20.0);
  const std::string controller = argc > 2 ? argv[2] : "sdre";
  const std::string timing = argc > 3 ? argv[3] : "continuous";
  const bool restart = argc > 4 && std::string(argv[4]) == "restart";
  const double rtol = argc > 5 ? std::atof(argv[5]) : 1e-8;
  const double atol = argc > 6 ? std::atof(argv[6]) : 1e-10;
  const double gain_rate = argc > 7 ? std::atof(argv[7]) : 1000.0;
  const Robot robot = load_robot("dual_stage");
  const TrajectoryPtr path = make_paper_path(robot, PaperPathSettings{});
  ControllerSettings c;
  c.type = parse_controller_type(controller);
  c.model_payload = 0.25;
  SimulationSettings s;
  s.payload = 0.5;
  s.duration = duration;
  s.timing = parse_timing_mode(timing);
  s.restart_at_gain_update = restart;
  s.rtol = rtol;
  s.atol = atol;
  s.gain_rate = gain_rate;
  const SimulationResult r = simulate(robot, *path, c, s);
  std::printf(
      "%s %s %g s (payload 0.5 kg, model 0.25 kg)%s rtol %g atol %g gain %g Hz: wall %.3f s\n",
      controller.c_str(), timing.c_str(), duration, restart ? " restart" : "", rtol, atol,
      gain_rate, r.wall_time_s);
  std::printf("  gain update: n %ld median %.2f us p99 %.2f us max %.2f us\n",
              r.gain_update_time.count, r.gain_update_time.median_us, r.gain_update_time.p99_us,
              r.gain_update_time.max_us);
  std::printf("  feedback:    n %ld median %.3f us p99 %.3f us max %.3f us\n",
              r.feedback_time.count, r.feedback_time.median_us, r.feedback_time.p99_us,
              r.feedback_time.max_us);
  const CvodeStatistics& i = r.integrator;
  std::printf(
      "  cvode: steps %ld rhs %ld (+%ld jac) jacs %ld setups %ld newton %ld ncf %ld etf %ld "
      "restarts %ld\n",
      i.steps, i.rhs_evaluations, i.jacobian_rhs_evaluations, i.jacobian_evaluations,
      i.linear_solver_setups, i.nonlinear_iterations, i.nonlinear_convergence_failures,
      i.error_test_failures, i.reinitialisations);
  std::printf(
      "  max position error %.3e m at %.3f s; min tension %.3f N; min margin %.4f N m; care "
      "fallbacks %ld\n",
      r.max_position_error.value, r.max_position_error.time, r.min_tension_worst.value,
      r.min_torque_margin.value, r.controller.care_fallbacks);
  return 0;
}
