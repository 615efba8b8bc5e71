// Real Schur decomposition A = U T U^T, the core of the CARE solvers, three ways on the same
// matrices (not a test):  ./build/cpp/cpp/bench_schur [repetitions]
// cablerobot::RealSchurForm, Eigen's RealSchur and LAPACK's dgees (unordered, with
// Schur vectors), at n = 24 (closed-loop matrices of dual_stage) and 48 (its Hamiltonian).
// Prints medians of the thread CPU time [us] and the ratios to RealSchurForm. Pin BLAS to one
// thread (OPENBLAS_NUM_THREADS=1).
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <random>
#include <vector>

#include <Eigen/Dense>

#include "cablerobot/solvers/real_schur.hpp"
#include "timing.hpp"

extern "C" void dgees_(const char* jobvs, const char* sort,
                       int (*select)(const double*, const double*), const int* n, double* a,
                       const int* lda, int* sdim, double* wr, double* wi, double* vs,
                       const int* ldvs, double* work, const int* lwork, int* bwork, int* info,
                       std::size_t, std::size_t);

namespace {

using cablerobot_bench::median;
using cablerobot_bench::now_us;

using Eigen::MatrixXd;

// Hamiltonian-like test matrices: [[A, -G], [-Q, -A^T]] of the dual-stage block shape for
// size 48, and closed-loop-like A - B K (stable, complex pairs) for size 24.
MatrixXd test_matrix(int size, std::mt19937& rng) {
  std::normal_distribution<double> normal;
  const int n = size == 48 ? 24 : size, h = n / 2;
  MatrixXd A = MatrixXd::Zero(n, n), B = MatrixXd::Zero(n, h);
  A.topRightCorner(h, h).setIdentity();
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < h; ++i) {
      A(h + i, j) = 10.0 * normal(rng);
      A(h + i, h + j) = normal(rng);
      B(h + i, j) = 10.0 * normal(rng);
    }
  if (size == 48) {
    MatrixXd H(48, 48);
    H << A, -10.0 * B * B.transpose(), -100.0 * MatrixXd::Identity(24, 24), -A.transpose();
    return H;
  }
  return A - B * (B.transpose() * 0.5) - 5.0 * MatrixXd::Identity(n, n);
}

}  // namespace

int main(int argc, char** argv) {
  const bool quick = cablerobot_bench::quick_mode(argc, argv);
  const int repetitions = argc > 1 ? std::atoi(argv[1]) : (quick ? 10 : 200);
  std::mt19937 rng(3);
  std::printf("real Schur form with Schur vectors, median thread CPU time [us] over %d runs\n",
              repetitions);
  std::printf("%6s %16s %16s %16s\n", "n", "RealSchurForm", "Eigen RealSchur", "LAPACK dgees");
  for (int size : {24, 48}) {
    std::vector<MatrixXd> matrices;
    for (int k = 0; k < 8; ++k) matrices.push_back(test_matrix(size, rng));
    cablerobot::RealSchurForm ours(size);
    Eigen::RealSchur<MatrixXd> eigen(size);
    MatrixXd T(size, size), U(size, size);
    std::vector<double> wr(size), wi(size), work(64 * size);
    std::vector<int> bwork(size);
    const int lwork = static_cast<int>(work.size());
    std::vector<double> t_ours, t_eigen, t_lapack;
    for (int r = 0; r < repetitions; ++r) {  // interleaved: the same load for all three
      const MatrixXd& M = matrices[r % matrices.size()];
      double t0 = now_us();
      const bool ok = ours.compute(M);
      t_ours.push_back(now_us() - t0);
      t0 = now_us();
      eigen.compute(M);
      t_eigen.push_back(now_us() - t0);
      T = M;
      int sdim = 0, info = 0;
      t0 = now_us();
      dgees_("V", "N", nullptr, &size, T.data(), &size, &sdim, wr.data(), wi.data(), U.data(),
             &size, work.data(), &lwork, bwork.data(), &info, 1, 1);
      t_lapack.push_back(now_us() - t0);
      if (!ok || info != 0 || eigen.info() != Eigen::Success) {
        std::fprintf(stderr, "bench_schur: a decomposition failed (n = %d)\n", size);
        return 1;
      }
    }
    const double base = median(t_ours);
    std::printf("%6d %10.1f (1.0) %10.1f (%.1f) %10.1f (%.1f)\n", size, base, median(t_eigen),
                median(t_eigen) / base, median(t_lapack), median(t_lapack) / base);
  }
  return 0;
}
