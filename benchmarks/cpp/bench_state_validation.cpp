// Times the controller process's state check and torque guard against the rest of a cycle's
// computation (not a test):
//   build/cpp/cpp/bench_state_validation [--quick] [states] [repeat]
// Along the paper's path (dual_stage, SDRE with a fixed gain: the cycle of the deadline
// policy), per state: the cycle without the checks (desired motion + torques), the checks
// (StateValidator::check + the guard), and the cycle with them; medians of thread CPU time
// over the states, `repeat` rounds alternating the order, and the ratio with / without of the
// same round. The network's two system calls (about 10 us of the measured cycle, docs/
// embedded.md) are not in either.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "cablerobot/control/controller.hpp"
#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/realtime/state_validator.hpp"
#include "cablerobot/trajectory/trajectory.hpp"
#include "timing.hpp"

int main(int argc, char** argv) {
  using namespace cablerobot;
  using cablerobot_bench::median;
  using cablerobot_bench::now_us;
  const bool quick = cablerobot_bench::quick_mode(argc, argv);
  const int states = argc > 1 ? std::atoi(argv[1]) : (quick ? 200 : 2000);
  const int repeat = argc > 2 ? std::atoi(argv[2]) : (quick ? 1 : 3);
  const Robot robot = load_robot("dual_stage");
  const TrajectoryPtr path = make_paper_path(robot, PaperPathSettings{});
  const int n = robot.num_coordinates(), m = robot.num_cables();
  ControllerSettings c;
  c.model_payload = 0.5;
  auto controller = make_controller(robot, c);
  DesiredMotion d(n);
  path->evaluate(0.0, d.X, d.Xd, d.Xdd);
  Eigen::VectorXd x0(2 * n);
  x0 << d.X, d.Xd;
  controller->update_gain(0.0, x0);
  std::vector<Eigen::VectorXd> xs;
  std::vector<double> ts;
  for (int k = 0; k < states; ++k) {
    const double t = 0.001 * k;
    Eigen::VectorXd X(n), V(n), A(n), x(2 * n);
    path->evaluate(t, X, V, A);
    x << X, V;
    for (int i = 0; i < 2 * n; ++i) x(i) += 1e-4 * std::sin(3.0 * i + 7.0 * t);
    xs.push_back(x);
    ts.push_back(t);
  }
  Eigen::VectorXd tau(m);
  double sink = 0.0;
  std::printf("per state, median of %d states, thread CPU time [us]\n", states);
  std::printf("%6s %10s %10s %10s %10s\n", "round", "cycle", "checks", "cycle+chk", "ratio");
  for (int r = 0; r < repeat; ++r) {
    std::vector<double> plain(states), checks(states), both(states);
    const auto cycle = [&](int k) {
      path->evaluate(ts[k], d.X, d.Xd, d.Xdd);
      d.t = ts[k];
      controller->torques(d, xs[k], tau);
      sink += tau(0);
    };
    const auto check = [&](realtime::StateValidator& validator, int k) {
      realtime::RefusalRecord record;
      if (validator.check(static_cast<std::uint32_t>(k + 1), ts[k], xs[k], record))
        validator.accept(ts[k]);
      double excess = 0.0;
      sink += validator.limit(validator.speeds(), tau, excess);
    };
    for (int pass = 0; pass < 3; ++pass) {
      const int which = (pass + r) % 3;
      realtime::StateValidator validator(robot, path->duration(), realtime::kDefaultMaxTimeStep,
                                         realtime::kDefaultSpeedFactor);
      for (int k = 0; k < states; ++k) {
        const double start = now_us();
        if (which == 0) {
          cycle(k);
        } else if (which == 1) {
          check(validator, k);
        } else {
          check(validator, k);
          cycle(k);
        }
        (which == 0 ? plain : which == 1 ? checks : both)[k] = now_us() - start;
      }
    }
    const double p = median(plain), ch = median(checks), b = median(both);
    std::printf("%6d %10.3f %10.3f %10.3f %10.3f\n", r + 1, p, ch, b, b / p);
  }
  std::printf("(sink %g)\n", sink);
  return 0;
}
