// A CareSolver sized for its problem allocates nothing: warm steps (lagged and refreshed
// closed-loop Schur forms), the fallback to the Schur method and cold solves (allocations
// counted by allocation_counter.hpp).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "cablerobot/solvers/care.hpp"

// Last: it replaces the allocation functions that the headers above declare.
#include "allocation_counter.hpp"

namespace cablerobot {
namespace {

using Eigen::MatrixXd;

// (A, B) of the dual-stage block shape A = [[0, I], [A21, A22]], B = [0; B2], drifting with t.
struct DriftingPair {
  MatrixXd A21, dA21, A22, B2, dB2, A, B;
  explicit DriftingPair(int half, unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> normal;
    auto random = [&](double scale) {
      MatrixXd M(half, half);
      for (int j = 0; j < half; ++j)
        for (int i = 0; i < half; ++i) M(i, j) = scale * normal(rng);
      return M;
    };
    A21 = random(10.0);
    dA21 = random(1.0);
    A22 = random(1.0);
    B2 = random(100.0);
    dB2 = random(10.0);
    A = MatrixXd::Zero(2 * half, 2 * half);
    A.topRightCorner(half, half).setIdentity();
    B = MatrixXd::Zero(2 * half, half);
  }
  void at(double t) {  // no allocation: blocks assigned in place
    const Eigen::Index h = A21.rows();
    A.bottomLeftCorner(h, h) = A21 + t * dA21;
    A.bottomRightCorner(h, h) = A22;
    B.bottomRows(h) = B2 + t * dB2;
  }
};

void expect_warm_steps_allocation_free(const CareOptions& options) {
  DriftingPair pair(6, 3);
  const MatrixXd Q = 100.0 * MatrixXd::Identity(12, 12);
  const MatrixXd R = 0.1 * MatrixXd::Identity(6, 6);
  CareSolver solver(12, 6, options);
  pair.at(0.0);
  solver.solve(pair.A, pair.B, Q, R);
  int corrections = 0, factorizations = 0;
  for (int step = 1; step <= 30; ++step) {
    pair.at(1e-2 * step);
    CountAllocations counter;
    solver.solve(pair.A, pair.B, Q, R);
    const long count = counter.count();
    EXPECT_EQ(count, 0) << "step " << step;
    EXPECT_FALSE(solver.info().fallback) << "step " << step;
    corrections += solver.info().iterations;
    factorizations += solver.info().closed_loop_factorizations;
  }
  EXPECT_GT(corrections, 0);     // the steps did run Newton corrections ...
  EXPECT_GT(factorizations, 0);  // ... and closed-loop Schur forms
}

TEST(CareAllocation, CounterSeesAlignedAllocations) {
  long seen = 0;
  {
    CountAllocations counter;
    Eigen::Matrix4d* aligned = new Eigen::Matrix4d(Eigen::Matrix4d::Identity());
    MatrixXd dynamic(8, 8);
    dynamic.setZero();
    seen = counter.count();
    delete aligned;
  }
  EXPECT_GE(seen, 2);
}

TEST(CareAllocation, WarmStepsWithLaggedSchurForms) { expect_warm_steps_allocation_free({}); }

TEST(CareAllocation, WarmStepsWithASchurFormPerCorrection) {
  CareOptions options;
  options.reuse_schur = false;
  options.extrapolate = false;
  expect_warm_steps_allocation_free(options);
}

TEST(CareAllocation, ColdSolvesAndFallbackAllocateNothing) {
  DriftingPair pair(6, 5);
  const MatrixXd Q = 100.0 * MatrixXd::Identity(12, 12);
  const MatrixXd R = 0.1 * MatrixXd::Identity(6, 6);
  CareSolver solver(12, 6);
  pair.at(0.0);
  solver.solve_cold(pair.A, pair.B, Q, R);  // first solve: workspaces sized
  const MatrixXd zero = MatrixXd::Zero(12, 12);
  for (int step = 1; step <= 5; ++step) {
    pair.at(0.1 * step);
    {
      CountAllocations counter;
      solver.solve_cold(pair.A, pair.B, Q, R);
      const long count = counter.count();
      EXPECT_EQ(count, 0) << "cold, step " << step;
    }
    {
      // X0 = 0 does not stabilise the open loop (A21 random: unstable), so Newton cannot
      // start and the Schur method runs as the fallback.
      CountAllocations counter;
      solver.solve(pair.A, pair.B, Q, R, zero);
      const long count = counter.count();
      EXPECT_EQ(count, 0) << "fallback, step " << step;
      EXPECT_TRUE(solver.info().fallback);
    }
  }
}

}  // namespace
}  // namespace cablerobot
