// Micro-benchmark of solve_schur_lyapunov (the Bartels-Stewart kernel of the Newton-Kleinman
// CARE step) on the real Schur form of random stable n x n matrices, n = 8, 24, 48. Prints the
// median thread CPU time per call in microseconds (each sample averages a batch of calls; the
// copy of the right-hand side into the workspace is included). Run:
//   ./build/cpp/cpp/bench_lyapunov [samples]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <random>
#include <vector>

#include <Eigen/Dense>

#include "cablerobot/solvers/lyapunov.hpp"
#include "random_matrices.hpp"
#include "timing.hpp"

using cablerobot::solve_schur_lyapunov;
using Eigen::MatrixXd;

namespace {

using cablerobot_bench::median;
using cablerobot_bench::now_us;
using cablerobot_bench::random_schur_form;

}  // namespace

int main(int argc, char** argv) {
  const bool quick = cablerobot_bench::quick_mode(argc, argv);
  const int samples = argc > 1 ? std::max(1, std::atoi(argv[1])) : (quick ? 5 : 201);
  for (int n : {8, 24, 48}) {
    const MatrixXd T = random_schur_form(n, 7u + static_cast<unsigned>(n));
    int blocks2 = 0;
    for (int j = 0; j + 1 < n; ++j) blocks2 += T(j + 1, j) != 0.0;
    MatrixXd C0 = MatrixXd::Random(n, n);
    C0 = (C0 + C0.transpose()).eval();
    MatrixXd C(n, n);
    const int batch = std::max(1, 20000 / (n * n));
    std::vector<double> times;
    bool ok = true;
    for (int s = 0; s < samples; ++s) {
      const double t0 = now_us();
      for (int b = 0; b < batch; ++b) {
        C = C0;
        ok = solve_schur_lyapunov(T, C) && ok;
      }
      times.push_back((now_us() - t0) / batch);
    }
    const double residual = (T.transpose() * C + C * T - C0).norm() / C0.norm();
    std::printf("n = %2d (%2d 2x2 blocks): median %6.2f us per call, residual %.1e%s\n", n, blocks2,
                median(times), residual, ok ? "" : " (FAILED)");
  }
  return 0;
}
