// Tests of the CARE solvers against closed forms and the defining properties of the
// stabilising solution (no SciPy here; the Python tests compare with SciPy).
#include "cablerobot/solvers/care.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <string>

#include "random_matrices.hpp"

namespace cablerobot {
namespace {

using cablerobot_bench::random_normal;
using Eigen::MatrixXd;
using Eigen::VectorXd;

// Residual A^T X + X A - X B R^-1 B^T X + Q computed independently of the solver.
MatrixXd residual(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q, const MatrixXd& R,
                  const MatrixXd& X) {
  return A.transpose() * X + X * A - X * B * R.llt().solve(B.transpose()) * X + Q;
}

double abscissa(const MatrixXd& M) {
  return Eigen::EigenSolver<MatrixXd>(M, false).eigenvalues().real().maxCoeff();
}

struct Problem {
  MatrixXd A, B, Q, R;
};

// Random stabilisable/detectable problem (generic random data is controllable and Q > 0).
Problem random_problem(int n, int m, std::mt19937& rng) {
  std::normal_distribution<double> normal;
  auto random = [&](int rows, int cols) { return random_normal(rows, cols, normal, rng); };
  Problem p;
  p.A = random(n, n);
  p.B = random(n, m);
  const MatrixXd C = random(n, n);
  p.Q = C.transpose() * C + 0.1 * MatrixXd::Identity(n, n);
  const MatrixXd D = random(m, m);
  p.R = D.transpose() * D + MatrixXd::Identity(m, m);
  return p;
}

// The scalar problem a x + x a - x b r^-1 b x + q = 0 with q = 2.5, r = 0.4, and its
// stabilising (positive) root.
constexpr double kScalarQ = 2.5, kScalarR = 0.4;
Problem scalar_problem(double a, double b) {
  auto scalar = [](double v) { return MatrixXd::Constant(1, 1, v); };
  return Problem{scalar(a), scalar(b), scalar(kScalarQ), scalar(kScalarR)};
}
double scalar_solution(double a, double b) {
  return (a + std::sqrt(a * a + b * b * kScalarQ / kScalarR)) * kScalarR / (b * b);
}

TEST(SolveCare, ScalarClosedForm) {
  for (double a : {-3.0, -0.5, 0.0, 0.7, 4.0}) {
    for (double b : {0.3, 1.0, -2.0}) {
      const Problem p = scalar_problem(a, b);
      const double expected = scalar_solution(a, b);
      CareInfo info;
      const MatrixXd X = solve_care(p.A, p.B, p.Q, p.R, &info);
      EXPECT_NEAR(X(0, 0), expected, 1e-13 * std::abs(expected)) << "a = " << a << " b = " << b;
      EXPECT_TRUE(info.schur_method);
      EXPECT_FALSE(info.warm_start);
      EXPECT_LT(info.relative_residual, 1e-14);
      // closed loop a - b^2 x / r = -sqrt(a^2 + b^2 q / r)
      EXPECT_NEAR(info.closed_loop_abscissa, -std::sqrt(a * a + b * b * kScalarQ / kScalarR),
                  1e-12);
    }
  }
}

TEST(SolveCare, DoubleIntegratorClosedForm) {
  // A = [[0, 1], [0, 0]], B = [0; 1], Q = diag(q1, q2), R = r:
  // x2 = sqrt(q1 r), x3 = sqrt(r (2 x2 + q2)), x1 = x2 x3 / r.
  const double q1 = 3.0, q2 = 0.5, r = 0.2;
  MatrixXd A(2, 2), B(2, 1), Q(2, 2), R(1, 1);
  A << 0, 1, 0, 0;
  B << 0, 1;
  Q << q1, 0, 0, q2;
  R << r;
  const double x2 = std::sqrt(q1 * r), x3 = std::sqrt(r * (2 * x2 + q2)), x1 = x2 * x3 / r;
  MatrixXd expected(2, 2);
  expected << x1, x2, x2, x3;
  const MatrixXd X = solve_care(A, B, Q, R);
  EXPECT_LT((X - expected).norm(), 1e-13 * expected.norm()) << X;
  CareSolver solver;
  solver.solve(A, B, Q, R);
  MatrixXd K(1, 2);
  K << x2 / r, x3 / r;
  EXPECT_LT((solver.gain() - K).norm(), 1e-13 * K.norm());
}

TEST(SolveCare, DiagonalSystemClosedForm) {
  const int n = 5;
  VectorXd a(n), b(n), q(n), r(n);
  a << -2.0, 0.0, 1.0, 3.0, -0.1;
  b << 1.0, 0.5, -2.0, 1e-2, 4.0;
  q << 1.0, 2.0, 0.5, 10.0, 1e-3;
  r << 0.1, 1.0, 3.0, 1e-3, 2.0;
  const MatrixXd A = a.asDiagonal(), B = b.asDiagonal(), Q = q.asDiagonal(), R = r.asDiagonal();
  const MatrixXd X = solve_care(A, B, Q, R);
  for (int i = 0; i < n; ++i) {
    const double expected =
        (a(i) + std::sqrt(a(i) * a(i) + b(i) * b(i) * q(i) / r(i))) * r(i) / (b(i) * b(i));
    EXPECT_NEAR(X(i, i), expected, 1e-12 * expected) << i;
    for (int j = 0; j < n; ++j)
      if (j != i) EXPECT_NEAR(X(i, j), 0.0, 1e-12 * expected);
  }
}

TEST(SolveCare, RandomSystemsProperties) {
  std::mt19937 rng(7);
  // Single-input systems beyond a few states are ill-conditioned (controllability decays
  // exponentially); they are covered by the residual-only checks below.
  for (int n = 1; n <= 60; n += (n < 10 ? 1 : 7)) {
    for (int m : {n <= 6 ? 1 : (n + 3) / 4, (n + 1) / 2, n}) {
      const Problem p = random_problem(n, m, rng);
      CareInfo info;
      const MatrixXd X = solve_care(p.A, p.B, p.Q, p.R, &info);
      const MatrixXd res = residual(p.A, p.B, p.Q, p.R, X);
      const double scale = p.Q.norm() + 2 * (p.A.transpose() * X).norm() +
                           (X * p.B * p.R.llt().solve(p.B.transpose()) * X).norm();
      EXPECT_LT(res.norm() / scale, 1e-12) << "n = " << n << " m = " << m;
      EXPECT_NEAR(info.relative_residual, res.norm() / scale, 1e-12);
      EXPECT_EQ((X - X.transpose()).norm(), 0.0);
      // Q > 0 and (A, B) controllable: X > 0.
      const double lambda_min = Eigen::SelfAdjointEigenSolver<MatrixXd>(X).eigenvalues()(0);
      EXPECT_GT(lambda_min, 0.0) << "n = " << n;
      const MatrixXd K = p.R.llt().solve(p.B.transpose() * X);
      EXPECT_LT(abscissa(p.A - p.B * K), 0.0);
      EXPECT_NEAR(info.closed_loop_abscissa, abscissa(p.A - p.B * K),
                  1e-8 * (p.A - p.B * K).norm());
    }
  }
}

TEST(CareSolver, WarmStartFromPerturbedSolution) {
  std::mt19937 rng(11);
  for (int n : {2, 6, 24, 40}) {
    const Problem p = random_problem(n, std::max(1, n / 2), rng);
    const MatrixXd X = solve_care(p.A, p.B, p.Q, p.R);
    MatrixXd E = MatrixXd::Random(n, n);
    E = 1e-3 * X.norm() * (E + E.transpose()) / E.norm();
    CareSolver solver;
    const MatrixXd& Xw = solver.solve(p.A, p.B, p.Q, p.R, X + E);
    EXPECT_LT((Xw - X).norm(), 1e-10 * X.norm()) << "n = " << n;
    EXPECT_TRUE(solver.info().warm_start);
    EXPECT_FALSE(solver.info().fallback);
    EXPECT_GE(solver.info().iterations, 1);
    EXPECT_LE(solver.info().relative_residual, 1e-12);
    EXPECT_LT(solver.closed_loop_abscissa(), 0.0);
  }
}

TEST(CareSolver, NotStabilisingWarmStartFallsBack) {
  MatrixXd A(2, 2), B(2, 1), Q = MatrixXd::Identity(2, 2), R = MatrixXd::Identity(1, 1);
  A << 1.0, 2.0, 0.0, 0.5;  // unstable: X0 = 0 leaves A - G X0 = A
  B << 0.0, 1.0;
  CareSolver solver;
  const MatrixXd X = solver.solve(A, B, Q, R, MatrixXd::Zero(2, 2));
  EXPECT_TRUE(solver.info().fallback);
  EXPECT_EQ(solver.info().fallback_reason, CareFallback::kNotStabilising);
  EXPECT_LT((X - solve_care(A, B, Q, R)).norm(), 1e-12 * X.norm());
}

TEST(SolveCare, IllConditionedSingleInputResidual) {
  // Random single-input systems of 10-24 states: 1 / cond(U11) down to 1e-11; the Schur
  // solution with Newton refinement still has a small residual.
  std::mt19937 rng(3);
  for (int n : {10, 17, 24}) {
    const Problem p = random_problem(n, 1, rng);
    CareInfo info;
    const MatrixXd X = solve_care(p.A, p.B, p.Q, p.R, &info);
    EXPECT_LT(info.relative_residual, 1e-9) << "n = " << n;
    const MatrixXd K = p.R.llt().solve(p.B.transpose() * X);
    EXPECT_LT(abscissa(p.A - p.B * K), 0.0);
  }
}

TEST(SolveCare, ZeroWeightStableSystem) {
  // Q = 0 and A Hurwitz: X = 0.
  MatrixXd A(2, 2), B(2, 1);
  A << -1.0, 3.0, 0.0, -2.0;
  B << 1.0, 1.0;
  const MatrixXd X = solve_care(A, B, MatrixXd::Zero(2, 2), MatrixXd::Identity(1, 1));
  EXPECT_LT(X.norm(), 1e-14);
}

TEST(SolveCare, UndetectableUnstableModeIsStabilised) {
  // A = 1 unobservable (Q = 0) but controllable: X = 2 a r / b^2 (not an error: the
  // stabilising solution exists, it is only not positive definite in general).
  MatrixXd A(1, 1), B(1, 1), Q(1, 1), R(1, 1);
  A << 1.5;
  B << 2.0;
  Q << 0.0;
  R << 0.3;
  const MatrixXd X = solve_care(A, B, Q, R);
  EXPECT_NEAR(X(0, 0), 2 * 1.5 * 0.3 / 4.0, 1e-14);
}

TEST(SolveCare, BadlyScaledStateIsRecovered) {
  // x = T z with T = diag(10^k), k in [-3, 3]: X_scaled = T^-1 X T^-1 exactly in exact
  // arithmetic. Balancing makes the scaled problem as accurate as the original one.
  std::mt19937 rng(5);
  const int n = 7, m = 3;
  const Problem p = random_problem(n, m, rng);
  VectorXd t(n);
  for (int i = 0; i < n; ++i) t(i) = std::pow(10.0, -3.0 + i);
  const MatrixXd Ti = t.cwiseInverse().asDiagonal(), Tm = t.asDiagonal();
  const MatrixXd As = Ti * p.A * Tm, Bs = Ti * p.B, Qs = Tm * p.Q * Tm;
  const MatrixXd X = solve_care(p.A, p.B, p.Q, p.R);
  CareInfo info;
  const MatrixXd Xs = solve_care(As, Bs, Qs, p.R, &info);
  const MatrixXd expected = Tm * X * Tm;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i)
      EXPECT_NEAR(Xs(i, j), expected(i, j),
                  1e-10 * std::sqrt(std::abs(expected(i, i) * expected(j, j))))
          << i << ", " << j;
  EXPECT_LT(info.relative_residual, 1e-13);
}

// ---- Warm starts -----------------------------------------------------------------------------

// Dual-stage block shape: A = [[0, I], [A21, A22]], B = [0; B2], slowly varying with s.
Problem dual_stage_like(double s) {
  const int h = 6;
  std::mt19937 rng(21);
  std::normal_distribution<double> normal;
  MatrixXd A21(h, h), A22(h, h), B2(h, h), dA(h, h), dB(h, h);
  for (MatrixXd* M : {&A21, &A22, &B2, &dA, &dB})
    for (int j = 0; j < h; ++j)
      for (int i = 0; i < h; ++i) (*M)(i, j) = normal(rng);
  Problem p;
  p.A = MatrixXd::Zero(2 * h, 2 * h);
  p.A.topRightCorner(h, h).setIdentity();
  p.A.bottomLeftCorner(h, h) = 10.0 * A21 + s * dA;
  p.A.bottomRightCorner(h, h) = A22;
  p.B = MatrixXd::Zero(2 * h, h);
  p.B.bottomRows(h) = 100.0 * (B2 + s * dB);
  p.Q = 100.0 * MatrixXd::Identity(2 * h, 2 * h);
  p.R = 0.1 * MatrixXd::Identity(h, h);
  return p;
}

TEST(CareSolver, SlowlyVaryingSequenceMatchesColdSolves) {
  CareSolver solver;
  for (int k = 0; k < 40; ++k) {
    const Problem p = dual_stage_like(1e-3 * k);
    const MatrixXd& X = solver.solve(p.A, p.B, p.Q, p.R);
    const CareInfo& info = solver.info();
    EXPECT_EQ(info.warm_start, k > 0);
    // Each step moves A and B by 1e-3 of a unit perturbation: the previous solution is well
    // inside Newton-Kleinman's region of convergence, so no warm solve may fall back to the
    // Schur method (whatever the length of the sequence).
    if (k > 0) EXPECT_FALSE(info.fallback) << "k = " << k;

    EXPECT_LE(info.relative_residual, 1e-12);
    const MatrixXd Xc = solve_care(p.A, p.B, p.Q, p.R);
    EXPECT_LT((X - Xc).norm(), 1e-9 * Xc.norm()) << "k = " << k;
    const MatrixXd K = p.R.llt().solve(p.B.transpose() * X);
    EXPECT_LT((solver.gain() - K).norm(), 1e-10 * K.norm());
  }
}

TEST(CareSolver, ReuseSchurOffGivesSameSolution) {
  CareOptions options;
  options.reuse_schur = false;
  CareSolver plain(options), lagged;
  for (int k = 0; k < 5; ++k) {
    const Problem p = dual_stage_like(1e-2 * k);
    const MatrixXd X1 = plain.solve(p.A, p.B, p.Q, p.R);
    const MatrixXd X2 = lagged.solve(p.A, p.B, p.Q, p.R);
    EXPECT_LT((X1 - X2).norm(), 1e-10 * X1.norm());
    if (k > 0) EXPECT_EQ(plain.info().closed_loop_factorizations, plain.info().iterations);
  }
}

TEST(CareSolver, ConvergedWarmStartTakesNoIteration) {
  const Problem p = dual_stage_like(0.0);
  CareSolver solver;
  const MatrixXd X = solver.solve(p.A, p.B, p.Q, p.R);
  solver.solve(p.A, p.B, p.Q, p.R);  // same problem again: refine to the tolerance
  solver.solve(p.A, p.B, p.Q, p.R);
  EXPECT_EQ(solver.info().iterations, 0);
  EXPECT_TRUE(solver.info().lyapunov_certified);
  EXPECT_LT((solver.solution() - X).norm(), 1e-10 * X.norm());
}

TEST(CareSolver, NonStabilisingSolutionOfTheCareIsRejected) {
  // For A = 1, B = 1, Q = 1, R = 1 the CARE 2x - x^2 + 1 = 0 has the roots 1 +- sqrt(2); the
  // negative one zeroes the residual but leaves a - x = sqrt(2) > 0.
  MatrixXd A(1, 1), B(1, 1), Q(1, 1), R(1, 1), X0(1, 1);
  A << 1;
  B << 1;
  Q << 1;
  R << 1;
  X0 << 1.0 - std::sqrt(2.0);
  CareSolver solver;
  const MatrixXd& X = solver.solve(A, B, Q, R, X0);
  EXPECT_NEAR(X(0, 0), 1.0 + std::sqrt(2.0), 1e-14);
  EXPECT_TRUE(solver.info().fallback);
  EXPECT_EQ(solver.info().fallback_reason, CareFallback::kNotStabilising);
}

TEST(CareSolver, TooFewIterationsFallsBack) {
  CareOptions options;
  options.max_iterations = 1;
  options.tolerance = 1e-15;
  const Problem p = dual_stage_like(0.0);
  const MatrixXd X = solve_care(p.A, p.B, p.Q, p.R);
  CareSolver solver(options);
  solver.solve(p.A, p.B, p.Q, p.R, 1.2 * X);
  EXPECT_TRUE(solver.info().fallback);
  EXPECT_EQ(solver.info().fallback_reason, CareFallback::kNotConverged);
  EXPECT_LT((solver.solution() - X).norm(), 1e-9 * X.norm());
}

TEST(CareSolver, CopyKeepsState) {
  const Problem p = dual_stage_like(0.0);
  CareSolver a;
  a.solve(p.A, p.B, p.Q, p.R);
  CareSolver b(a);
  const Problem p2 = dual_stage_like(1e-3);
  b.solve(p2.A, p2.B, p2.Q, p2.R);
  EXPECT_TRUE(b.info().warm_start);
  EXPECT_TRUE(a.info().schur_method);
  EXPECT_EQ(a.solution().rows(), 12);
  a.reset();
  EXPECT_FALSE(a.has_solution());
  EXPECT_EQ(a.solution().size(), 0);
  EXPECT_THROW(a.closed_loop_abscissa(), std::logic_error);
}

// ---- Errors ----------------------------------------------------------------------------------

template <typename Exception>
void expect_error(const std::function<void()>& call, const std::string& fragment) {
  try {
    call();
    ADD_FAILURE() << "no exception; expected one containing '" << fragment << "'";
  } catch (const Exception& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(SolveCare, ShapeErrors) {
  const MatrixXd I2 = MatrixXd::Identity(2, 2), I1 = MatrixXd::Identity(1, 1);
  const MatrixXd B = MatrixXd::Ones(2, 1);
  using E = std::invalid_argument;
  expect_error<E>([&] { solve_care(MatrixXd::Ones(2, 3), B, I2, I1); }, "A must be square");
  expect_error<E>([&] { solve_care(MatrixXd(0, 0), MatrixXd(0, 1), MatrixXd(0, 0), I1); },
                  "A must be square and non-empty, got 0x0");
  expect_error<E>([&] { solve_care(I2, MatrixXd::Ones(3, 1), I2, I1); },
                  "B must have 2 rows (as A is 2x2) and at least one column, got 3x1");
  expect_error<E>([&] { solve_care(I2, MatrixXd(2, 0), I2, MatrixXd(0, 0)); }, "got 2x0");
  expect_error<E>([&] { solve_care(I2, B, I1, I1); }, "Q must be 2x2 (as A), got 1x1");
  expect_error<E>([&] { solve_care(I2, B, I2, I2); }, "R must be 1x1 (B has 1 columns), got 2x2");
  CareSolver solver;
  expect_error<E>([&] { solver.solve(-I2, B, I2, I1, I1); }, "X0 must be 2x2 (as A), got 1x1");
}

TEST(SolveCare, NonFiniteErrors) {
  const MatrixXd I2 = MatrixXd::Identity(2, 2), I1 = MatrixXd::Identity(1, 1);
  const MatrixXd B = MatrixXd::Ones(2, 1);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  MatrixXd bad = I2;
  bad(1, 0) = nan;
  using E = std::invalid_argument;
  expect_error<E>([&] { solve_care(bad, B, I2, I1); }, "A must be finite, got nan at entry (1, 0)");
  MatrixXd badB = B;
  badB(0, 0) = inf;
  expect_error<E>([&] { solve_care(I2, badB, I2, I1); }, "B must be finite, got inf");
  expect_error<E>([&] { solve_care(I2, B, bad, I1); }, "Q must be finite");
  MatrixXd badR(1, 1);
  badR << -inf;
  expect_error<E>([&] { solve_care(I2, B, I2, badR); }, "R must be finite, got -inf");
  CareSolver solver;
  expect_error<E>([&] { solver.solve(-I2, B, I2, I1, bad); }, "X0 must be finite");
}

TEST(SolveCare, WeightErrors) {
  const MatrixXd A = -MatrixXd::Identity(2, 2), B = MatrixXd::Ones(2, 1);
  const MatrixXd I2 = MatrixXd::Identity(2, 2), I1 = MatrixXd::Identity(1, 1);
  using E = std::invalid_argument;
  MatrixXd Q = I2;
  Q(0, 1) = 0.5;
  expect_error<E>([&] { solve_care(A, B, Q, I1); }, "Q must be symmetric");
  Q << 1.0, 0.0, 0.0, -1e-3;  // indefinite Q is accepted (the stabilising solution exists)
  EXPECT_NO_THROW(solve_care(A, B, Q, I1));
  MatrixXd R(2, 2);
  R << 1.0, 0.2, 0.3, 1.0;
  expect_error<E>([&] { solve_care(A, MatrixXd::Ones(2, 2), I2, R); }, "R must be symmetric");
  R << 1.0, 0.0, 0.0, 0.0;
  expect_error<E>([&] { solve_care(A, MatrixXd::Ones(2, 2), I2, R); },
                  "R must be positive definite, got smallest eigenvalue 0");
  R << 1.0, 2.0, 2.0, 1.0;
  expect_error<E>([&] { solve_care(A, MatrixXd::Ones(2, 2), I2, R); },
                  "R must be positive definite, got smallest eigenvalue -1");
  // Q PSD up to rounding is accepted.
  Q << 1.0, 1.0, 1.0, 1.0;
  EXPECT_NO_THROW(solve_care(A, B, Q, I1));
}

// Random orthogonal matrix (so that the structure of a test case is not visible to LAPACK).
MatrixXd random_orthogonal(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  return Eigen::HouseholderQR<MatrixXd>(random_normal(n, n, normal, rng)).householderQ();
}

TEST(SolveCare, NoStabilisingSolutionErrors) {
  const MatrixXd I1 = MatrixXd::Identity(1, 1);
  // Uncontrollable oscillator: Hamiltonian eigenvalues +-i (on the axis).
  MatrixXd A(3, 3), B(3, 1);
  A << 0, 1, 0, -1, 0, 0, 0, 0, -1;
  B << 0, 0, 1;
  const MatrixXd I3 = MatrixXd::Identity(3, 3);
  const MatrixXd V = random_orthogonal(3, 1);
  for (const MatrixXd& S : {MatrixXd(I3), V}) {
    expect_error<CareError>([&] { solve_care(S.transpose() * A * S, S.transpose() * B, I3, I1); },
                            "no stabilising solution: the Hamiltonian has the eigenvalue");
  }
  // Unobservable (Q = 0) integrator: eigenvalue 0 of the Hamiltonian.
  MatrixXd a(1, 1), b(1, 1), q(1, 1);
  a << 0;
  b << 1;
  q << 0;
  expect_error<CareError>([&] { solve_care(a, b, q, I1); }, "imaginary axis");
  // Uncontrollable unstable mode: not stabilisable, U11 singular.
  A << 1, 0, 0, 0, -1, 0, 0, 0, -2;
  B << 0, 1, 1;
  for (const MatrixXd& S : {MatrixXd(I3), V}) {
    expect_error<CareError>([&] { solve_care(S.transpose() * A * S, S.transpose() * B, I3, I1); },
                            "not stabilisable");
    CareSolver solver;
    expect_error<CareError>(
        [&] { solver.solve(S.transpose() * A * S, S.transpose() * B, I3, I1, I3); },
        "CareSolver::solve fails: no stabilising solution");
    EXPECT_FALSE(solver.has_solution());
  }
  // CareError is a std::runtime_error.
  EXPECT_THROW(solve_care(A, B, I3, I1), std::runtime_error);
}

TEST(CareOptions, InvalidOptions) {
  CareOptions o;
  o.tolerance = 0.0;
  EXPECT_THROW(CareSolver{o}, std::invalid_argument);
  o = CareOptions{};
  o.max_iterations = -1;
  EXPECT_THROW(CareSolver{o}, std::invalid_argument);
  o = CareOptions{};
  o.max_refinements = -1;
  EXPECT_THROW(CareSolver{o}, std::invalid_argument);
  EXPECT_THROW(CareSolver(0, 1), std::invalid_argument);
  EXPECT_STREQ(to_string(CareFallback::kNotConverged), "not_converged");
}

// X chosen (symmetric, indefinite) and a Hurwitz F: A = F + G X, Q = -(A^T X + X A - X G X)
// make X the stabilising solution of a CARE with an indefinite Q.
TEST(SolveCare, IndefiniteQWithKnownStabilisingSolution) {
  std::mt19937 rng(42);
  std::normal_distribution<double> normal;
  for (int n : {2, 5, 12, 24}) {
    const int m = std::max(1, n / 3);
    auto random = [&](int rows, int cols) { return random_normal(rows, cols, normal, rng); };
    const MatrixXd B = random(n, m);
    const MatrixXd R = MatrixXd::Identity(m, m);
    const MatrixXd G = B * B.transpose();
    const MatrixXd V = random(n, n);
    const MatrixXd X_true = 0.5 * (V + V.transpose());
    MatrixXd F = random(n, n);
    F.diagonal().array() -= abscissa(F) + 0.5;
    const MatrixXd A = F + G * X_true;
    MatrixXd Q = -(A.transpose() * X_true + X_true * A - X_true * G * X_true);
    Q = 0.5 * (Q + Q.transpose()).eval();
    ASSERT_LT(Eigen::SelfAdjointEigenSolver<MatrixXd>(Q).eigenvalues()(0), 0.0);
    CareOptions options;
    options.estimate_accuracy = true;
    CareInfo info;
    const MatrixXd X = solve_care(A, B, Q, R, &info, options);
    const double error = (X - X_true).cwiseAbs().maxCoeff() / X_true.cwiseAbs().maxCoeff();
    EXPECT_LT(error, 1e-9) << "n = " << n;
    EXPECT_LE(error, info.forward_error_bound + 4e-16) << "n = " << n;
    EXPECT_LT(abscissa(A - G * X), 0.0);
    // Newton from a perturbed start (the Lyapunov certificate cannot hold: X is indefinite).
    CareSolver solver;
    solver.solve(A, B, Q, R, X_true + 1e-6 * MatrixXd::Identity(n, n));
    EXPECT_FALSE(solver.info().fallback);
    EXPECT_FALSE(solver.info().lyapunov_certified);
    EXPECT_LT((solver.solution() - X_true).cwiseAbs().maxCoeff(),
              1e-9 * X_true.cwiseAbs().maxCoeff());
  }
}

// The generalised CARE against its defining equation, computed here.
TEST(SolveGeneralizedCare, ResidualOfTheGeneralisedEquation) {
  std::mt19937 rng(7);
  for (int n : {1, 3, 10}) {
    const int m = std::max(1, n / 2);
    Problem p = random_problem(n, m, rng);
    std::normal_distribution<double> normal;
    MatrixXd E = MatrixXd::Identity(n, n), S(n, m);
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) E(i, j) += 0.3 * normal(rng);
    for (int j = 0; j < m; ++j)
      for (int i = 0; i < n; ++i) S(i, j) = 0.3 * normal(rng);
    CareInfo info;
    const MatrixXd X = solve_generalized_care(p.A, p.B, p.Q, p.R, E, S, &info);
    const MatrixXd N = E.transpose() * X * p.B + S;
    const MatrixXd res = p.A.transpose() * X * E + E.transpose() * X * p.A -
                         N * p.R.llt().solve(N.transpose()) + p.Q;
    EXPECT_LT(res.norm() / (p.Q.norm() + 2 * (p.A.transpose() * X * E).norm()), 1e-12);
    EXPECT_LT(info.relative_residual, 1e-12);
    const MatrixXd K = p.R.llt().solve(p.B.transpose() * X * E + S.transpose());
    EXPECT_LT(abscissa(E.lu().solve(p.A - p.B * K)), 0.0);
    // Without E and S it is the standard CARE.
    const MatrixXd none(0, 0);
    EXPECT_LT(
        (solve_generalized_care(p.A, p.B, p.Q, p.R, none, none) - solve_care(p.A, p.B, p.Q, p.R))
            .norm(),
        1e-12 * X.norm());
  }
  const MatrixXd I2 = MatrixXd::Identity(2, 2), B = MatrixXd::Ones(2, 1);
  const MatrixXd I1 = MatrixXd::Identity(1, 1), singular = MatrixXd::Ones(2, 2);
  expect_error<std::invalid_argument>(
      [&] { solve_generalized_care(-I2, B, I2, I1, singular, MatrixXd(0, 0)); },
      "E must be non-singular");
  expect_error<std::invalid_argument>(
      [&] { solve_generalized_care(-I2, B, I2, I1, MatrixXd(0, 0), I2); }, "S must be 2x1");
}

// The forward error bound contains the true error on closed forms (scalar, double integrator)
// and is small but not below rounding.
TEST(SolveCare, ForwardErrorBoundContainsTheError) {
  CareOptions options;
  options.estimate_accuracy = true;
  for (double a : {-3.0, 0.0, 4.0}) {
    for (double b : {0.3, -2.0}) {
      const Problem p = scalar_problem(a, b);
      const double expected = scalar_solution(a, b);
      CareInfo info;
      const MatrixXd X = solve_care(p.A, p.B, p.Q, p.R, &info, options);
      EXPECT_LE(std::abs(X(0, 0) - expected) / expected, info.forward_error_bound + 2e-16);
      EXPECT_LT(info.forward_error_bound, 1e-13);
      EXPECT_GT(info.condition_estimate, 0.0);
      EXPECT_FALSE(info.accuracy_limited);
    }
  }
  // Without the option: NaN.
  MatrixXd one = MatrixXd::Identity(1, 1);
  CareInfo info;
  solve_care(one, one, one, one, &info);
  EXPECT_TRUE(std::isnan(info.forward_error_bound));
  EXPECT_TRUE(std::isnan(info.condition_estimate));
}

}  // namespace
}  // namespace cablerobot
