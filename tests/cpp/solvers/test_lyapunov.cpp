// solve_schur_lyapunov against the Kronecker form (I (x) T^T + T^T (x) I) vec(Y) = vec(C).
#include "cablerobot/solvers/lyapunov.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

namespace cablerobot::solvers {
namespace {

using Eigen::MatrixXd;

// Real Schur form of a random stable matrix, with 2x2 blocks standardised as LAPACK's are not
// needed: any quasi-triangular T with exact zeros below its blocks works.
MatrixXd random_schur_form(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  MatrixXd M(n, n);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) M(i, j) = normal(rng);
  M -= (Eigen::EigenSolver<MatrixXd>(M, false).eigenvalues().real().maxCoeff() + 0.5) *
       MatrixXd::Identity(n, n);
  MatrixXd T = Eigen::RealSchur<MatrixXd>(M).matrixT();
  for (int j = 0; j < n; ++j)
    for (int i = j + 2; i < n; ++i) T(i, j) = 0.0;
  for (int j = 0; j + 1 < n; ++j)  // Eigen leaves tiny subdiagonals where LAPACK has zeros
    if (std::abs(T(j + 1, j)) < 1e-14 * T.norm()) T(j + 1, j) = 0.0;
  return T;
}

TEST(SchurLyapunov, MatchesKroneckerSolve) {
  for (int n : {1, 2, 3, 5, 8, 13, 24}) {
    const MatrixXd T = random_schur_form(n, 10 + n);
    int blocks2 = 0;
    for (int j = 0; j + 1 < n; ++j) blocks2 += T(j + 1, j) != 0.0;
    MatrixXd C = MatrixXd::Random(n, n);
    C = (C + C.transpose()).eval();
    const MatrixXd I = MatrixXd::Identity(n, n);
    MatrixXd K(n * n, n * n);
    for (int a = 0; a < n; ++a)
      for (int b = 0; b < n; ++b) K.block(a * n, b * n, n, n) = I(a, b) * T.transpose() + T(b, a) * I;
    const Eigen::VectorXd expected =
        K.partialPivLu().solve(Eigen::Map<const Eigen::VectorXd>(C.data(), n * n));
    MatrixXd Y = C;
    Y.triangularView<Eigen::StrictlyUpper>().setConstant(1e300);  // only the lower part is read
    ASSERT_TRUE(solve_schur_lyapunov(T, Y)) << n;
    EXPECT_LT((Eigen::Map<const Eigen::VectorXd>(Y.data(), n * n) - expected).norm(),
              1e-12 * expected.norm())
        << "n = " << n << ", 2x2 blocks: " << blocks2;
    EXPECT_EQ((Y - Y.transpose()).norm(), 0.0);
    EXPECT_LT((T.transpose() * Y + Y * T - C).norm(), 1e-12 * C.norm() * T.norm());
  }
}

TEST(SchurLyapunov, SingularOperatorIsReported) {
  MatrixXd T(3, 3);
  T << -1.0, 2.0, 0.5, 0.0, 1.0, 0.3, 0.0, 0.0, -2.0;  // -1 + 1 = 0
  MatrixXd C = MatrixXd::Identity(3, 3);
  EXPECT_FALSE(solve_schur_lyapunov(T, C));
  MatrixXd wrong(2, 3);
  EXPECT_THROW(solve_schur_lyapunov(T, wrong), std::invalid_argument);
}

}  // namespace
}  // namespace cablerobot::solvers
