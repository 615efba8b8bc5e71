// Micro-benchmark of the CARE solvers in C++ (no Python overhead): cold Schur solve and warm
// steps along a slowly varying sequence of 24-state, 12-input problems of the dual-stage block
// shape. Run with OPENBLAS_NUM_THREADS=1: ./build/cpp/cpp/bench_care [steps [rate [tolerance]]]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <random>
#include <vector>

#include <Eigen/Dense>

#include "cablerobot/solvers/care.hpp"
#include "timing.hpp"

using cablerobot::CareSolver;
using Eigen::MatrixXd;

namespace {

using cablerobot_bench::median;
using cablerobot_bench::now_us;

struct Sequence {
  MatrixXd A21, dA21, A22, B2, dB2;
  int h = 12;
  explicit Sequence(unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> normal;
    std::uniform_real_distribution<double> uniform(1.0, 3.0);
    auto random = [&](double scale) {
      MatrixXd M(h, h);
      for (int j = 0; j < h; ++j)
        for (int i = 0; i < h; ++i) M(i, j) = scale * normal(rng);
      return M;
    };
    A21 = random(10.0);
    dA21 = random(1.0);
    A22 = random(1.0);
    B2 = random(1.0);
    for (int i = 0; i < h; ++i) B2.row(i) *= std::pow(10.0, uniform(rng));
    dB2 = random(B2.cwiseAbs().mean());
  }
  void at(int k, double rate, MatrixXd& A, MatrixXd& B) const {
    const double s = std::sin(rate * k);
    A.setZero(2 * h, 2 * h);
    A.topRightCorner(h, h).setIdentity();
    A.bottomLeftCorner(h, h) = A21 + 10.0 * s * dA21;
    A.bottomRightCorner(h, h) = A22;
    B.setZero(2 * h, h);
    B.bottomRows(h) = B2 + s * dB2;
  }
};

}  // namespace

int main(int argc, char** argv) {
  const bool quick = cablerobot_bench::quick_mode(argc, argv);
  const int steps = argc > 1 ? std::atoi(argv[1]) : (quick ? 50 : 1000);
  const double rate = argc > 2 ? std::atof(argv[2]) : 1e-3;
  const Sequence sequence(1);
  const MatrixXd Q = 100.0 * MatrixXd::Identity(24, 24), R = 0.1 * MatrixXd::Identity(12, 12);
  std::vector<MatrixXd> As(steps), Bs(steps);
  for (int k = 0; k < steps; ++k) sequence.at(k, rate, As[k], Bs[k]);

  CareSolver cold(24, 12);
  std::vector<double> cold_times;
  for (int k = 0; k < std::min(steps, 200); ++k) {
    const double t0 = now_us();
    cold.solve_cold(As[k], Bs[k], Q, R);
    cold_times.push_back(now_us() - t0);
  }
  cablerobot::CareOptions options;
  if (argc > 3) options.tolerance = std::atof(argv[3]);
  CareSolver warm(24, 12, options);
  warm.solve(As[0], Bs[0], Q, R);
  std::vector<double> warm_times;
  double iterations = 0, factorizations = 0, worst = 0;
  int fallbacks = 0;
  for (int k = 1; k < steps; ++k) {
    const double t0 = now_us();
    warm.solve(As[k], Bs[k], Q, R);
    warm_times.push_back(now_us() - t0);
    iterations += warm.info().iterations;
    factorizations += warm.info().closed_loop_factorizations;
    fallbacks += warm.info().fallback ? 1 : 0;
    worst = std::max(worst, warm.info().relative_residual);
  }
  std::printf("cold (Schur) median %.1f us, residual of last %.1e\n", median(cold_times),
              cold.info().relative_residual);
  std::printf(
      "warm step median %.1f us; per step %.2f corrections, %.2f closed-loop Schur "
      "forms; %d fallbacks; worst residual %.1e\n",
      median(warm_times), iterations / (steps - 1), factorizations / (steps - 1), fallbacks, worst);
  return 0;
}
