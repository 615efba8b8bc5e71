// Cost of the toolkit functions, in one run (thread CPU time, single thread):
//  - microseconds per tension distribution on CoGiRo (8 cables, 6 coordinates): the closed
//    form, the QP and the unbounded `nearest` (reference), median, p99 and max over random
//    feasible problems;
//  - poses per second of the wrench-feasibility classification and of the capacity map for
//    m = n (single_stage) and m > n (cogiro), one thread; ratios against one model evaluation
//    of the same robot measured in the same run.
//
//   cmake --build build/cpp --target bench_toolkit && ./build/cpp/cpp/bench_toolkit
#include <cstdio>
#include <random>
#include <vector>

#include "cablerobot/analysis/workspace.hpp"
#include "cablerobot/model/robot_file.hpp"
#include "timing.hpp"

using cablerobot_bench::median;
using cablerobot_bench::now_us;
using namespace cablerobot;

namespace {

double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

void distributions(bool quick) {
  const Robot robot = load_robot("cogiro");
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ModelEvaluation ev = robot.make_workspace();
  Eigen::VectorXd T(8);
  std::vector<Eigen::VectorXd> poses;
  while (poses.size() < (quick ? 20u : 200u)) {
    Eigen::VectorXd X = robot.home();
    X[0] += 5.0 * u(rng);
    X[1] += 3.5 * u(rng);
    X[2] += 1.0 * u(rng);
    robot.evaluate(X, Eigen::VectorXd::Zero(6), 50.0, ev);
    if (robot.static_tensions(ev, TensionMethod::qp, T).feasible) poses.push_back(X);
  }
  std::printf("tension distribution, cogiro (m = 8, n = 6), %zu feasible static problems:\n",
              poses.size());
  double reference = 0.0;
  for (TensionMethod method :
       {TensionMethod::nearest, TensionMethod::closed_form, TensionMethod::qp}) {
    std::vector<double> us;
    for (int rep = 0; rep < (quick ? 2 : 20); ++rep) {
      for (const Eigen::VectorXd& X : poses) {
        robot.evaluate(X, Eigen::VectorXd::Zero(6), 50.0, ev);
        const double t0 = now_us();
        const TensionStatus s = robot.static_tensions(ev, method, T);
        us.push_back(now_us() - t0);
        if (!s.feasible && method == TensionMethod::qp) std::printf("unexpected\n");
      }
    }
    const double med = median(us);
    if (method == TensionMethod::nearest) reference = med;
    std::printf("  %-12s median %6.2f us  p99 %6.2f us  max %7.2f us  (%.2f x nearest)\n",
                tension_method_name(method), med, quantile(us, 0.99), quantile(us, 1.0),
                med / reference);
  }
}

void maps(const char* name, const Eigen::Vector3d& span, bool quick) {
  const Robot robot = load_robot(name);
  const int n = robot.num_coordinates();
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int N = quick ? 100 : 2000;
  Eigen::MatrixXd poses(N, n);
  for (int i = 0; i < N; ++i) {
    poses.row(i) = robot.home().transpose();
    for (int k = 0; k < 3; ++k) poses(i, k) += span[k] * u(rng);
  }
  // Reference: one model evaluation per pose.
  ModelEvaluation ev = robot.make_workspace();
  double t0 = now_us();
  for (int i = 0; i < N; ++i)
    robot.evaluate(poses.row(i).transpose(), Eigen::VectorXd::Zero(n), 0.0, ev);
  const double evaluate_us = (now_us() - t0) / N;
  WrenchSet set;
  set.payload_max = robot.description().bodies[0].mass;  // payload up to the body's own mass
  WorkspaceOptions options;
  options.threads = 1;
  options.capacity = false;
  t0 = now_us();
  const WorkspaceResult r = analyse_workspace(robot, poses, set, options);
  const double classify_us = (now_us() - t0) / N;
  options.capacity = true;
  options.capacity_max = 100.0 * robot.description().bodies[0].mass;
  t0 = now_us();
  analyse_workspace(robot, poses, set, options);
  const double capacity_us = (now_us() - t0) / N;
  std::printf(
      "%s (m = %d, n = %d), %d poses, %d feasible, one thread:\n"
      "  classification %9.0f poses/s (%.1f x one evaluate, %.2f us)\n"
      "  capacity map   %9.0f poses/s (%.1f x one evaluate; bisection to 1e-3 kg)\n",
      name, robot.num_cables(), robot.num_free_coordinates(), N, r.wrench_feasible.sum(),
      1e6 / classify_us, classify_us / evaluate_us, evaluate_us, 1e6 / capacity_us,
      capacity_us / evaluate_us);
}

}  // namespace

int main(int argc, char** argv) {
  const bool quick = cablerobot_bench::quick_mode(argc, argv);
  distributions(quick);
  maps("single_stage", Eigen::Vector3d(0.3, 0.3, 0.1), quick);
  maps("cogiro", Eigen::Vector3d(6.0, 4.5, 1.5), quick);
  return 0;
}
