// A warm CareSolver::solve of unchanged sizes allocates nothing: malloc, calloc, realloc and
// memalign are interposed (glibc's __libc_* entry points) and counted while solving.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cstddef>
#include <random>

#include "cablerobot/solvers/care.hpp"

extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* pointer, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);
}

namespace {
bool counting = false;
long allocations = 0;
}  // namespace

extern "C" {
void* malloc(std::size_t size) {
  if (counting) ++allocations;
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) {
  if (counting) ++allocations;
  return __libc_calloc(count, size);
}
void* realloc(void* pointer, std::size_t size) {
  if (counting) ++allocations;
  return __libc_realloc(pointer, size);
}
void* memalign(std::size_t alignment, std::size_t size) {
  if (counting) ++allocations;
  return __libc_memalign(alignment, size);
}
}

namespace cablerobot::solvers {
namespace {

using Eigen::MatrixXd;

struct Problem {
  MatrixXd A, B, Q, R;
};

// 24 states, 12 inputs, dual-stage block shape, varying slowly with s.
Problem problem(double s) {
  const int h = 12;
  std::mt19937 rng(4);
  std::normal_distribution<double> normal;
  MatrixXd A21(h, h), A22(h, h), B2(h, h), dB(h, h);
  for (MatrixXd* M : {&A21, &A22, &B2, &dB})
    for (int j = 0; j < h; ++j)
      for (int i = 0; i < h; ++i) (*M)(i, j) = normal(rng);
  Problem p;
  p.A = MatrixXd::Zero(2 * h, 2 * h);
  p.A.topRightCorner(h, h).setIdentity();
  p.A.bottomLeftCorner(h, h) = 10.0 * A21 * (1.0 + s);
  p.A.bottomRightCorner(h, h) = A22;
  p.B = MatrixXd::Zero(2 * h, h);
  p.B.bottomRows(h) = 100.0 * (B2 + s * dB);
  p.Q = 100.0 * MatrixXd::Identity(2 * h, 2 * h);
  p.R = 0.1 * MatrixXd::Identity(h, h);
  return p;
}

TEST(CareSolverAllocation, WarmSolvesAllocateNothing) {
  std::vector<Problem> problems;
  for (int k = 0; k < 60; ++k) problems.push_back(problem(1e-4 * k));
  CareSolver solver(24, 12);
  for (int k = 0; k < 10; ++k) solver.solve(problems[k].A, problems[k].B, problems[k].Q,
                                            problems[k].R);
  // Fallback path too: a warm start that is not stabilising (X0 = 0, A unstable).
  const MatrixXd zero = MatrixXd::Zero(24, 24);
  counting = true;
  allocations = 0;
  int fallbacks = 0, iterations = 0;
  for (int k = 10; k < 60; ++k) {
    const Problem& p = problems[k];
    if (k % 10 == 0) {
      solver.solve(p.A, p.B, p.Q, p.R, zero);
    } else {
      solver.solve(p.A, p.B, p.Q, p.R);
    }
    fallbacks += solver.info().fallback ? 1 : 0;
    iterations += solver.info().iterations;
  }
  counting = false;
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(fallbacks, 5);  // the X0 = 0 starts
  EXPECT_GT(iterations, 0);
  // The counter works.
  counting = true;
  MatrixXd* heap = new MatrixXd(3, 3);
  counting = false;
  delete heap;
  EXPECT_GE(allocations, 1);
}

}  // namespace
}  // namespace cablerobot::solvers
