// The parts of one SDRE gain update and one feedback evaluation on dual_stage, timed along
// the paper's path (not a test):   build/cpp/bench_controller_gain_update [updates]
// Prints medians [us] of: model evaluation, state-dependent matrices, warm CARE, the whole
// gain update, the feedforward (inverse dynamics) and the feedback law. Pin BLAS to one
// thread (OPENBLAS_NUM_THREADS=1).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "cablerobot/control/sdre.hpp"
#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/trajectory/trajectory.hpp"
#include "timing.hpp"

namespace {
using Clock = std::chrono::steady_clock;
double us(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::micro>(b - a).count();
}
double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}
}  // namespace

int main(int argc, char** argv) {
  using namespace cablerobot;
  const bool quick = cablerobot_bench::quick_mode(argc, argv);
  const int updates = argc > 1 ? std::atoi(argv[1]) : (quick ? 50 : 2000);
  const Robot robot = load_robot("dual_stage");
  const int n = robot.num_coordinates(), m = robot.num_cables();
  const TrajectoryPtr path = make_paper_path(robot, PaperPathSettings{});
  ModelEvaluation ws = robot.make_workspace();
  Eigen::MatrixXd A(2 * n, 2 * n), B(2 * n, m);
  const Eigen::MatrixXd Q = 100.0 * Eigen::MatrixXd::Identity(2 * n, 2 * n);
  const Eigen::MatrixXd R = 0.1 * Eigen::MatrixXd::Identity(m, m);
  CareSolver care(2 * n, m);
  SdreController sdre(robot, 0.5, Q, R);
  DesiredMotion d(n);
  Eigen::VectorXd x(2 * n), tau(m);
  std::vector<double> t_eval, t_matrices, t_care, t_update, t_feedback;
  for (int k = 0; k < updates; ++k) {
    const double t = 20.0 * k / updates;  // states along the whole path
    path->evaluate(t, d.X, d.Xd, d.Xdd);
    d.t = t;
    x << d.X, d.Xd;
    const auto a = Clock::now();
    robot.evaluate(d.X, d.Xd, 0.5, ws);
    const auto b = Clock::now();
    sdre_matrices(robot, ws, 0.01, A, B);
    const auto c = Clock::now();
    care.solve(A, B, Q, R);
    const auto e = Clock::now();
    sdre.update_gain(t, x);
    const auto f = Clock::now();
    sdre.torques(d, x, tau);  // a new time: feedforward (inverse dynamics) + feedback
    const auto g = Clock::now();
    t_eval.push_back(us(a, b));
    t_matrices.push_back(us(b, c));
    t_care.push_back(us(c, e));
    t_update.push_back(us(e, f));
    t_feedback.push_back(us(f, g));
  }
  // The feedback law alone (feedforward cached: the same time again).
  std::vector<double> t_law;
  for (int k = 0; k < updates; ++k) {
    const auto a = Clock::now();
    sdre.torques(d, x, tau);
    t_law.push_back(us(a, Clock::now()));
  }
  std::printf("dual_stage, %d states along the paper's path; medians [us]:\n", updates);
  std::printf("  model evaluation (Robot::evaluate)      %8.2f\n", median(t_eval));
  std::printf("  state-dependent matrices A(x), B(x)     %8.2f\n", median(t_matrices));
  std::printf("  warm CARE (CareSolver::solve)           %8.2f\n", median(t_care));
  std::printf("  whole gain update (SdreController)      %8.2f\n", median(t_update));
  std::printf("  torques at a new time (ff + feedback)   %8.2f\n", median(t_feedback));
  std::printf("  feedback law, feedforward cached        %8.3f\n", median(t_law));
  return 0;
}
