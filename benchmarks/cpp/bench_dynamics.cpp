// Cost of one dynamics evaluation of the built-in dual_stage robot (12 coordinates, 12
// cables): Robot::evaluate + forward dynamics from torques on a reused workspace, plus the
// parts and the allocating convenience call for comparison. Prints medians and p10/p90 of
// the per-call time over many batches; no timing assertions.
//
//   cmake --build build/cpp --target bench_dynamics && ./build/cpp/bench_dynamics [robot]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "cablerobot/model/robot.hpp"
#include "cablerobot/model/robot_file.hpp"
#include "timing.hpp"

namespace {

struct Stats {
  double median, p10, p90;
};

// Per-call time (microseconds) of `f` over `batches` batches of `calls` calls.
Stats measure(const std::function<void()>& f, int batches = 300, int calls = 200) {
  for (int i = 0; i < calls; ++i) f();  // warm up
  std::vector<double> per_call;
  per_call.reserve(batches);
  for (int b = 0; b < batches; ++b) {
    const auto start = std::chrono::steady_clock::now();
    for (int i = 0; i < calls; ++i) f();
    const auto stop = std::chrono::steady_clock::now();
    per_call.push_back(std::chrono::duration<double, std::micro>(stop - start).count() / calls);
  }
  std::sort(per_call.begin(), per_call.end());
  auto at = [&](double q) { return per_call[static_cast<std::size_t>(q * (per_call.size() - 1))]; };
  return {at(0.5), at(0.1), at(0.9)};
}

void report(const char* label, const Stats& s, double reference) {
  std::printf("%-46s median %8.3f us   p10 %8.3f   p90 %8.3f   ratio %5.2f\n", label, s.median,
              s.p10, s.p90, s.median / reference);
}

}  // namespace

int main(int argc, char** argv) {
  setenv("OPENBLAS_NUM_THREADS", "1", 1);
  const bool quick = cablerobot_bench::quick_mode(argc, argv);
  const std::string name = argc > 1 ? argv[1] : "dual_stage";
  const int batches = quick ? 10 : 300, calls = quick ? 20 : 200;
  const auto measure = [&](const std::function<void()>& f) { return ::measure(f, batches, calls); };
  const cablerobot::Robot robot = cablerobot::load_robot(name);
  const int n = robot.num_coordinates(), m = robot.num_cables();
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::VectorXd X = robot.home(), Xd(n), Xdd(n), tau(m), tensions(m), torques(m), out(n);
  for (int i = 0; i < n; ++i) {
    X[i] += 0.01 * u(rng);
    Xd[i] = 0.1 * u(rng);
    Xdd[i] = 0.5 * u(rng);
  }
  cablerobot::ModelEvaluation ws = robot.make_workspace();
  robot.evaluate(X, Xd, 0.5, ws);
  robot.inverse_dynamics(ws, Xdd, tensions, torques);
  tau = torques;
  volatile double sink = 0.0;

  std::printf("robot %s: %d coordinates, %d cables (single thread)\n", name.c_str(), n, m);
  const Stats both = measure([&] {
    robot.evaluate(X, Xd, 0.5, ws);
    robot.forward_dynamics(ws, tau, out);
    sink = sink + out[0];
  });
  report("evaluate + forward_dynamics (workspace)", both, both.median);
  report("evaluate", measure([&] {
           robot.evaluate(X, Xd, 0.5, ws);
           sink = sink + ws.h[0];
         }),
         both.median);
  report("forward_dynamics (workspace, after evaluate)", measure([&] {
           robot.forward_dynamics(ws, tau, out);
           sink = sink + out[0];
         }),
         both.median);
  report("inverse_dynamics (workspace, after evaluate)", measure([&] {
           robot.inverse_dynamics(ws, Xdd, tensions, torques);
           sink = sink + torques[0];
         }),
         both.median);
  report("forward_dynamics (convenience, allocating)",
         measure([&] { sink = sink + robot.forward_dynamics(X, Xd, tau, 0.5)[0]; }), both.median);
  return 0;
}
