// Cost of one swivelling-pulley evaluation (SwivelPulley::evaluate: swivel, wrap, leave point,
// lengths, direction and the three derivatives) against one point-model segment (the length
// |p - A| and the unit direction, what a Jacobian row of the point model needs), in the same
// run: nanoseconds per call, median over batches of 1000 random cable points, and the ratio;
// one elastic_catenary solve (a 4 mm steel rope over 6-14 m, 0-2 % slack); and a model
// evaluation with its dynamics (Robot::evaluate + forward_dynamics at a state) of dual_stage
// with a 25 mm pulley at every cable's winch point against the point model, interleaved in
// the same run (target: at most 1.5 x), and the same with pulleys on the moving body C where
// cables 7-12 turn (route_pulley.hpp) and winch pulleys on cables 1-6.
//
//   cmake --build build/cpp --target bench_pulley && ./build/cpp/cpp/bench_pulley [--quick]
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "cablerobot/model/catenary.hpp"
#include "cablerobot/model/pulley.hpp"
#include "cablerobot/model/robot.hpp"
#include "cablerobot/model/robot_file.hpp"
#include "timing.hpp"

using cablerobot_bench::median;
using cablerobot_bench::now_us;
using namespace cablerobot;

int main(int argc, char** argv) {
  const bool quick = cablerobot_bench::quick_mode(argc, argv);
  const SwivelPulley pulley(Eigen::Vector3d(2.0, 1.5, 2.0), Eigen::Vector3d::UnitZ(),
                            -Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX(), 0.025);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  constexpr int kBatch = 1000;
  std::vector<Eigen::Vector3d> points(kBatch);
  for (Eigen::Vector3d& p : points) p = Eigen::Vector3d(1.5 * u(rng), 1.0 * u(rng), 1.0 + u(rng));
  std::vector<double> point_ns, pulley_ns;
  double sink = 0.0;
  for (int rep = 0; rep < (quick ? 20 : 400); ++rep) {
    double t0 = now_us();
    for (const Eigen::Vector3d& p : points) {
      const Eigen::Vector3d v = p - pulley.entry_point();
      const double l = v.norm();
      const Eigen::Vector3d e = v / l;
      sink += l + e.x();
    }
    point_ns.push_back(1e3 * (now_us() - t0) / kBatch);
    t0 = now_us();
    for (const Eigen::Vector3d& p : points) {
      const PulleyKinematics k = pulley.evaluate(p);
      sink += k.length + k.direction.x() + k.dwrap_dp.x() + k.dswivel_dp.x();
    }
    pulley_ns.push_back(1e3 * (now_us() - t0) / kBatch);
  }
  const double point = median(point_ns), pul = median(pulley_ns);
  std::printf("one cable segment, median over %zu batches of %d points (sink %.3g):\n",
              point_ns.size(), kBatch, sink);
  std::printf("  point model (length, direction)      %7.1f ns\n", point);
  std::printf("  swivelling pulley (all, derivatives) %7.1f ns  (%.1f x point)\n", pul,
              pul / point);
  std::vector<double> cat_ns;
  std::vector<Eigen::Vector3d> spans(100);
  for (Eigen::Vector3d& s : spans) {
    s = Eigen::Vector3d(10.0 + 4.0 * u(rng), 3.0 * u(rng), 0.0);
    s.z() = std::hypot(s.x(), s.y()) * (1.0 + 0.01 * (1.0 + u(rng)));
  }
  for (int rep = 0; rep < (quick ? 3 : 50); ++rep) {
    const double t0 = now_us();
    for (const Eigen::Vector3d& s : spans)
      sink += elastic_catenary(s.x(), s.y(), s.z(), 1.5e6, 0.6).H;
    cat_ns.push_back(1e3 * (now_us() - t0) / static_cast<double>(spans.size()));
  }
  const double cat = median(cat_ns);
  std::printf("  elastic catenary solve               %7.1f ns  (%.1f x point)\n", cat,
              cat / point);

  // The model at a state: dual_stage with and without pulleys, the same states, interleaved.
  const Robot point_robot = load_robot("dual_stage");
  RobotDescription with = point_robot.description();
  for (std::size_t k = 0; k < with.cables.size(); ++k) {
    CablePulley p;
    p.radius = 0.025;
    p.axis = (k % 2 == 0 ? 1.0 : -1.0) * Eigen::Vector3d::UnitZ();
    with.cables[k].pulley = p;
  }
  const Robot pulley_robot(with);
  RobotDescription on_c = point_robot.description();
  for (std::size_t k = 0; k < on_c.cables.size(); ++k) {
    if (on_c.cables[k].route.size() > 2) {
      on_c.cables[k].route_pulleys.push_back(RoutePulley{1, 0.025});
    } else {
      on_c.cables[k].pulley = with.cables[k].pulley;
    }
  }
  const Robot on_c_robot(on_c);
  const int n = point_robot.num_coordinates(), m = point_robot.num_cables();
  std::vector<Eigen::VectorXd> states(50), rates(50);
  for (std::size_t i = 0; i < states.size(); ++i) {
    states[i] = point_robot.home();
    rates[i] = Eigen::VectorXd(n);
    for (int j = 0; j < n; ++j) {
      states[i][j] += (j % 6 < 3 ? 0.02 : 0.2) * u(rng);
      rates[i][j] = 0.3 * u(rng);
    }
  }
  const Eigen::VectorXd tau = Eigen::VectorXd::Constant(m, 0.1);
  Eigen::VectorXd Xdd(n);
  ModelEvaluation ws_point = point_robot.make_workspace(),
                  ws_pulley = pulley_robot.make_workspace(), ws_on_c = on_c_robot.make_workspace();
  std::vector<double> model_point_us, model_pulley_us, model_on_c_us;
  for (int rep = 0; rep < (quick ? 5 : 200); ++rep) {
    for (int which = 0; which < 3; ++which) {
      const Robot& robot = which == 0 ? point_robot : which == 1 ? pulley_robot : on_c_robot;
      ModelEvaluation& ws = which == 0 ? ws_point : which == 1 ? ws_pulley : ws_on_c;
      const double t0 = now_us();
      for (std::size_t i = 0; i < states.size(); ++i) {
        robot.evaluate(states[i], rates[i], 0.0, ws);
        robot.forward_dynamics(ws, tau, Xdd);
        sink += Xdd[0];
      }
      (which == 0   ? model_point_us
       : which == 1 ? model_pulley_us
                    : model_on_c_us)
          .push_back((now_us() - t0) / static_cast<double>(states.size()));
    }
  }
  const double mp = median(model_point_us), mq = median(model_pulley_us);
  std::printf("dual_stage evaluate + forward_dynamics, median over %zu batches of %zu states:\n",
              model_point_us.size(), states.size());
  std::printf("  point model                          %7.2f us\n", mp);
  std::printf("  25 mm pulleys on all %d cables       %7.2f us  (%.2f x point, target <= 1.5)\n", m,
              mq, mq / mp);
  const double mc = median(model_on_c_us);
  std::printf("  25 mm pulleys on C (7-12), winches   %7.2f us  (%.2f x point, target <= 1.5)\n",
              mc, mc / mp);
  std::printf("(sink %.3g)\n", sink);
  return 0;
}
