// RealSchurForm: A U = U T with U orthogonal, T in LAPACK's standard quasi-triangular form, and
// the eigenvalues of an independent solver (Eigen's EigenSolver), on random and hard matrices.
#include "cablerobot/solvers/real_schur.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <complex>
#include <random>
#include <stdexcept>
#include <vector>

namespace cablerobot {
namespace {

using Eigen::MatrixXd;
using Complex = std::complex<double>;

std::vector<Complex> sorted(std::vector<Complex> v) {
  std::sort(v.begin(), v.end(), [](const Complex& a, const Complex& b) {
    return a.real() != b.real() ? a.real() < b.real() : a.imag() < b.imag();
  });
  return v;
}

// Checks the decomposition of A and returns the largest eigenvalue mismatch relative to ||A||.
void expect_real_schur_form(const MatrixXd& A, double eig_tolerance = 1e-10) {
  const Eigen::Index n = A.rows();
  RealSchurForm schur(static_cast<int>(n));
  ASSERT_TRUE(schur.compute(A));
  const MatrixXd& T = schur.matrix_t();
  const MatrixXd& U = schur.matrix_u();
  const double scale = std::max(A.norm(), 1e-300);
  const double eps = std::numeric_limits<double>::epsilon();
  EXPECT_LE((A * U - U * T).norm() / scale, 50 * n * eps) << "n = " << n;
  EXPECT_LE((U.transpose() * U - MatrixXd::Identity(n, n)).norm(), 50 * n * eps);
  // Quasi-triangular: exact zeros below the subdiagonal, no two adjacent nonzero subdiagonal
  // entries, 2x2 blocks in standard form [[a, b], [c, a]] with b c < 0.
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = j + 2; i < n; ++i) ASSERT_EQ(T(i, j), 0.0) << i << ", " << j;
  std::vector<Complex> ours;
  for (Eigen::Index k = 0; k < n;) {
    if (k + 1 < n && T(k + 1, k) != 0.0) {
      if (k + 2 < n) EXPECT_EQ(T(k + 2, k + 1), 0.0) << "adjacent 2x2 blocks at " << k;
      EXPECT_EQ(T(k, k), T(k + 1, k + 1)) << "block " << k;
      EXPECT_LT(T(k, k + 1) * T(k + 1, k), 0.0) << "block " << k;
      EXPECT_EQ(schur.eigenvalues_real()(k), T(k, k));
      EXPECT_GT(schur.eigenvalues_imag()(k), 0.0);
      EXPECT_EQ(schur.eigenvalues_imag()(k + 1), -schur.eigenvalues_imag()(k));
      k += 2;
    } else {
      EXPECT_EQ(schur.eigenvalues_real()(k), T(k, k));
      EXPECT_EQ(schur.eigenvalues_imag()(k), 0.0);
      k += 1;
    }
  }
  for (Eigen::Index k = 0; k < n; ++k)
    ours.emplace_back(schur.eigenvalues_real()(k), schur.eigenvalues_imag()(k));
  const Eigen::VectorXcd reference = Eigen::EigenSolver<MatrixXd>(A, false).eigenvalues();
  std::vector<Complex> theirs(reference.data(), reference.data() + n);
  ours = sorted(ours);
  theirs = sorted(theirs);
  for (Eigen::Index k = 0; k < n; ++k)
    EXPECT_LE(std::abs(ours[k] - theirs[k]) / scale, eig_tolerance)
        << "n = " << n << ", eigenvalue " << k << ": " << ours[k] << " vs " << theirs[k];
  // T alone (no U) is the same computation.
  RealSchurForm t_only(static_cast<int>(n));
  ASSERT_TRUE(t_only.compute(A, false));
  EXPECT_EQ((t_only.matrix_t() - T).norm(), 0.0);
}

TEST(RealSchurForm, RandomMatricesOfSizes1To60) {
  std::mt19937 rng(7);
  std::normal_distribution<double> normal;
  for (int n = 1; n <= 60; ++n) {
    MatrixXd A(n, n);
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) A(i, j) = normal(rng);
    expect_real_schur_form(A);
  }
}

TEST(RealSchurForm, HamiltonianOfTheCare) {
  // H = [[A, -G], [-Q, -A^T]]: eigenvalues in +-pairs, the matrix of the Schur method.
  std::mt19937 rng(11);
  std::normal_distribution<double> normal;
  for (int n : {2, 6, 24}) {
    MatrixXd A(n, n), B(n, n / 2);
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) A(i, j) = normal(rng);
    for (int j = 0; j < n / 2; ++j)
      for (int i = 0; i < n; ++i) B(i, j) = 10.0 * normal(rng);
    MatrixXd H(2 * n, 2 * n);
    H << A, -B * B.transpose(), -100.0 * MatrixXd::Identity(n, n), -A.transpose();
    expect_real_schur_form(H);
  }
}

TEST(RealSchurForm, StructuredMatrices) {
  expect_real_schur_form(MatrixXd::Zero(5, 5));
  expect_real_schur_form(MatrixXd::Identity(6, 6));
  expect_real_schur_form(Eigen::VectorXd::LinSpaced(7, -3.0, 3.0).asDiagonal().toDenseMatrix());
  MatrixXd upper = MatrixXd::Random(8, 8).triangularView<Eigen::Upper>();
  expect_real_schur_form(upper);
  // Cyclic permutation: eigenvalues are the roots of unity and the plain double-shift
  // iteration stalls on it (the exceptional shifts must break the cycle).
  for (int n : {3, 4, 9}) {
    MatrixXd P = MatrixXd::Zero(n, n);
    for (int i = 0; i < n; ++i) P((i + 1) % n, i) = 1.0;
    expect_real_schur_form(P);
  }
  // A Jordan block (defective: eigenvalues accurate only to eps^(1/n)).
  MatrixXd J = 2.0 * MatrixXd::Identity(4, 4);
  for (int i = 0; i + 1 < 4; ++i) J(i, i + 1) = 1.0;
  expect_real_schur_form(J, 1e-3);
  // 2x2 cases: real distinct, complex pair, equal diagonal with real eigenvalues.
  MatrixXd a(2, 2);
  a << 1.0, 2.0, 3.0, 4.0;
  expect_real_schur_form(a);
  a << 1.0, -5.0, 2.0, 1.0;
  expect_real_schur_form(a);
  a << 3.0, 1.0, 4.0, 3.0;
  expect_real_schur_form(a);
  // Entries spanning twelve orders of magnitude (graded).
  MatrixXd graded(10, 10);
  for (int j = 0; j < 10; ++j)
    for (int i = 0; i < 10; ++i)
      graded(i, j) = std::pow(10.0, -(i + j) * 0.6) * (1.0 + 0.1 * i - 0.05 * j);
  expect_real_schur_form(graded);
}

TEST(RealSchurForm, ReusesItsWorkspaceAcrossSizes) {
  RealSchurForm schur(4);
  ASSERT_TRUE(schur.compute(MatrixXd::Random(4, 4)));
  ASSERT_TRUE(schur.compute(MatrixXd::Random(9, 9)));
  EXPECT_EQ(schur.matrix_t().rows(), 9);
  ASSERT_TRUE(schur.compute(MatrixXd::Random(1, 1)));
  EXPECT_EQ(schur.matrix_u()(0, 0), 1.0);
}

TEST(RealSchurForm, RejectsNonSquareInput) {
  RealSchurForm schur;
  try {
    schur.compute(MatrixXd::Zero(3, 4));
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("RealSchurForm::compute fails: A must be square, got 3x4"),
              std::string::npos);
  }
  EXPECT_THROW(RealSchurForm(-1), std::invalid_argument);
}

}  // namespace
}  // namespace cablerobot
