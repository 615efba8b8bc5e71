// solve_schur_lyapunov against the Kronecker form (I (x) T^T + T^T (x) I) vec(Y) = vec(C), and
// against a manufactured solution where the Kronecker system is too large.
#include "cablerobot/solvers/lyapunov.hpp"
#include "cablerobot/solvers/real_schur.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>
#include <vector>

#include "random_matrices.hpp"

namespace cablerobot {
namespace {

using cablerobot_bench::random_schur_form;
using Eigen::MatrixXd;

// Stable quasi-triangular T with the given diagonal block sizes (1: a real eigenvalue in
// [-2, -0.5]; 2: a complex pair with real part in [-2, -0.4]) and a random upper part of
// standard deviation `upper` (the smaller, the better conditioned the Lyapunov operator).
MatrixXd quasi_triangular(const std::vector<int>& blocks, unsigned seed, double upper = 1.0) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> uniform(0.5, 2.0), skew(-0.2, 0.2);
  int n = 0;
  for (int b : blocks) n += b;
  MatrixXd T = MatrixXd::Zero(n, n);
  int k = 0;
  for (int b : blocks) {
    if (b == 1) {
      T(k, k) = -uniform(rng);
    } else {  // ((t00 - t11) / 2)^2 <= 0.01 < 0.25 <= -t01 t10: complex eigenvalues
      T(k, k) = -uniform(rng);
      T(k + 1, k + 1) = T(k, k) + skew(rng);
      T(k, k + 1) = uniform(rng);
      T(k + 1, k) = -uniform(rng);
    }
    for (int j = k + b; j < n; ++j)
      for (int i = k; i < k + b; ++i) T(i, j) = upper * normal(rng);
    k += b;
  }
  return T;
}

int count_pairs(const MatrixXd& T) {
  int pairs = 0;
  for (int j = 0; j + 1 < T.rows(); ++j) pairs += T(j + 1, j) != 0.0;
  return pairs;
}

// Solves through the Kronecker form and checks solve_schur_lyapunov against it; only the lower
// triangle of C may be read, Y must come back exactly symmetric with a small residual.
void expect_matches_kronecker(const MatrixXd& T, unsigned seed) {
  const int n = static_cast<int>(T.rows());
  std::srand(seed);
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
  ASSERT_TRUE(solve_schur_lyapunov(T, Y)) << "n = " << n;
  EXPECT_LT((Eigen::Map<const Eigen::VectorXd>(Y.data(), n * n) - expected).norm(),
            1e-12 * expected.norm())
      << "n = " << n << ", 2x2 blocks: " << count_pairs(T);
  EXPECT_EQ((Y - Y.transpose()).norm(), 0.0);
  EXPECT_LT((T.transpose() * Y + Y * T - C).norm(), 1e-12 * C.norm() * T.norm());
}

TEST(SchurLyapunov, MatchesKroneckerSolve) {
  for (int n : {1, 2, 3, 5, 8, 13, 24}) expect_matches_kronecker(random_schur_form(n, 10 + n), n);
}

TEST(SchurLyapunov, AllRealEigenvaluesMatchKroneckerSolve) {
  const MatrixXd T = quasi_triangular(std::vector<int>(11, 1), 3);
  ASSERT_EQ(count_pairs(T), 0);
  expect_matches_kronecker(T, 3);
}

TEST(SchurLyapunov, AllComplexPairsMatchKroneckerSolve) {
  const MatrixXd T = quasi_triangular(std::vector<int>(7, 2), 4);
  ASSERT_EQ(count_pairs(T), 7);
  expect_matches_kronecker(T, 4);
  // Mixed orders of 1x1 and 2x2 blocks (1x2, 2x1 block equations, a pair last).
  expect_matches_kronecker(quasi_triangular({2, 1, 1, 2, 1, 2, 2, 1, 2}, 5), 5);
}

// Beyond the stack buffer of the transposed T (n > 64): the rows of T are read in place.
TEST(SchurLyapunov, LargeOrderMatchesManufacturedSolution) {
  std::vector<int> blocks;
  for (int k = 0, n = 0; n < 70; ++k) {  // mostly pairs, a real eigenvalue every third block
    blocks.push_back(k % 3 == 1 ? 1 : 2);
    n += blocks.back();
  }
  const MatrixXd T = quasi_triangular(blocks, 6, 0.2);
  const int n = static_cast<int>(T.rows());
  ASSERT_GT(n, 64);
  std::srand(6);
  MatrixXd Y0 = MatrixXd::Random(n, n);
  Y0 = (Y0 + Y0.transpose()).eval();
  const MatrixXd C = T.transpose() * Y0 + Y0 * T;
  MatrixXd Y = C;
  Y.triangularView<Eigen::StrictlyUpper>().setConstant(1e300);
  ASSERT_TRUE(solve_schur_lyapunov(T, Y));
  EXPECT_LT((Y - Y0).norm(), 1e-11 * Y0.norm());
  EXPECT_EQ((Y - Y.transpose()).norm(), 0.0);
  EXPECT_LT((T.transpose() * Y + Y * T - C).norm(), 1e-13 * C.norm() * T.norm());
}

TEST(SchurLyapunov, SingularOperatorIsReported) {
  MatrixXd T(3, 3);
  T << -1.0, 2.0, 0.5, 0.0, 1.0, 0.3, 0.0, 0.0, -2.0;  // -1 + 1 = 0 (1x1 with 1x1)
  MatrixXd C = MatrixXd::Identity(3, 3);
  EXPECT_FALSE(solve_schur_lyapunov(T, C));
  T(1, 1) = -1.0;  // now regular
  C.setIdentity();
  EXPECT_TRUE(solve_schur_lyapunov(T, C));
  T(2, 2) = 0.0;  // 0 + 0 = 0 on a 1x1 diagonal block
  C.setIdentity();
  EXPECT_FALSE(solve_schur_lyapunov(T, C));
  MatrixXd wrong(2, 3);
  EXPECT_THROW(solve_schur_lyapunov(T, wrong), std::invalid_argument);
}

TEST(SchurLyapunov, SingularPairBlocksAreReported) {
  // 2x2 diagonal block with eigenvalues +-2i: lambda + conj(lambda) = 0.
  MatrixXd T = quasi_triangular({1, 2, 1}, 7);
  T.block(1, 1, 2, 2) << 0.0, 2.0, -2.0, 0.0;
  MatrixXd C = MatrixXd::Identity(4, 4);
  EXPECT_FALSE(solve_schur_lyapunov(T, C));
  // Two pairs 1 +- i and -1 -+ i: the 4x4 off-diagonal block equation is singular.
  T = quasi_triangular({2, 1, 2}, 8);
  T.block(0, 0, 2, 2) << 1.0, 1.0, -1.0, 1.0;
  T.block(3, 3, 2, 2) << -1.0, 1.0, -1.0, -1.0;
  C = MatrixXd::Identity(5, 5);
  EXPECT_FALSE(solve_schur_lyapunov(T, C));
  T(0, 0) = T(1, 1) = 0.9;  // 1 - 0.9: regular again
  C.setIdentity();
  EXPECT_TRUE(solve_schur_lyapunov(T, C));
  // Beyond the stack buffer: lambda_0 + lambda_69 = 0.
  std::vector<int> blocks(70, 1);
  T = quasi_triangular(blocks, 9);
  T(69, 69) = -T(0, 0);
  C = MatrixXd::Identity(70, 70);
  EXPECT_FALSE(solve_schur_lyapunov(T, C));
}

}  // namespace
}  // namespace cablerobot
