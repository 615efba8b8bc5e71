// The gain update of the SDRE with integral action (augmented CARE, 2n + k = 27 states) and
// with the payload estimator as well, beside the plain SDRE (24 states), in one run (not a
// test):
//
//   OPENBLAS_NUM_THREADS=1 build/cpp/bench_integral_gain_update [updates] [rate_hz]
//
// The three controllers step interleaved through the same states of the paper's path on
// dual_stage, 1 / rate_hz apart (default 1 kHz: the warm start of a real run), each update
// being what the simulator times as one gain update: advance() (integral, estimate) and
// update_gain() (model, A(x), B(x), warm CARE). Prints median, p99 and max of the thread CPU
// time [us] and the medians' ratio to the plain SDRE's.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <vector>

#include "cablerobot/control/sdre.hpp"
#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/trajectory/trajectory.hpp"
#include "timing.hpp"

namespace {

double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5));
  return v[i];
}

}  // namespace

int main(int argc, char** argv) {
  using namespace cablerobot;
  using cablerobot_bench::now_us;
  const bool quick = cablerobot_bench::quick_mode(argc, argv);
  const int updates = argc > 1 ? std::atoi(argv[1]) : (quick ? 50 : 5000);
  const double rate = argc > 2 ? std::atof(argv[2]) : 1000.0;
  if (updates < 10 || !(rate > 0.0)) {
    std::fprintf(stderr, "usage: bench_integral_gain_update [updates >= 10] [rate_hz > 0]\n");
    return 2;
  }
  const Robot robot = load_robot("dual_stage");
  const int n = robot.num_coordinates(), m = robot.num_cables();
  const TrajectoryPtr path = make_paper_path(robot, PaperPathSettings{});
  const Eigen::MatrixXd Q = 100.0 * Eigen::MatrixXd::Identity(2 * n, 2 * n);
  const Eigen::MatrixXd R = 0.1 * Eigen::MatrixXd::Identity(m, m);
  IntegralActionSettings integral;
  integral.enabled = true;
  PayloadEstimatorSettings estimator;
  estimator.enabled = true;
  const char* names[3] = {"SDRE (plain, 24 states)", "SDRE + integral (27 states)",
                          "SDRE + integral + estimator"};
  std::vector<std::unique_ptr<RiccatiFeedbackController>> controllers;
  controllers.push_back(std::make_unique<SdreController>(robot, 0.5, Q, R));
  controllers.push_back(
      std::make_unique<SdreController>(robot, 0.5, Q, R, kDefaultGravityFactorMinHeight, integral));
  controllers.push_back(std::make_unique<SdreController>(
      robot, 0.5, Q, R, kDefaultGravityFactorMinHeight, integral, estimator));
  std::vector<std::vector<double>> times(3);
  DesiredMotion d(n);
  Eigen::VectorXd x(2 * n);
  const double duration = path->duration();
  for (int k = 0; k < updates; ++k) {
    const double t = std::fmod(k / rate, duration);
    path->evaluate(t, d.X, d.Xd, d.Xdd);
    d.t = t;
    x << d.X, d.Xd;
    x(2) += 1e-4;  // a small error, so that the integral moves
    for (std::size_t c = 0; c < controllers.size(); ++c) {
      RiccatiFeedbackController& ctrl = *controllers[c];
      const double start = now_us();
      if (ctrl.has_internal_state()) ctrl.advance(t, d, x, k == 0 ? 0.0 : 1.0 / rate);
      ctrl.update_gain(t, x);
      times[c].push_back(now_us() - start);
    }
  }
  std::printf(
      "dual_stage, %d gain updates at %.6g Hz along the paper's path, thread CPU time "
      "[us]:\n",
      updates, rate);
  std::printf("  %-30s %9s %9s %9s %8s\n", "controller", "median", "p99", "max", "ratio");
  const double reference = quantile(times[0], 0.5);
  for (std::size_t c = 0; c < controllers.size(); ++c)
    std::printf("  %-30s %9.2f %9.2f %9.2f %8.2f\n", names[c], quantile(times[c], 0.5),
                quantile(times[c], 0.99), quantile(times[c], 1.0),
                quantile(times[c], 0.5) / reference);
  std::printf("CARE fallbacks (plain, integral, +estimator): %ld, %ld, %ld\n",
              controllers[0]->diagnostics().care_fallbacks,
              controllers[1]->diagnostics().care_fallbacks,
              controllers[2]->diagnostics().care_fallbacks);
  return 0;
}
