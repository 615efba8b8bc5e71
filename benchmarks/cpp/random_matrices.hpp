// Random matrices shared by the C++ micro-benchmarks and the solver tests (not part of the
// library).
#pragma once

#include <Eigen/Dense>
#include <random>

#include "cablerobot/solvers/real_schur.hpp"

namespace cablerobot_bench {

/// A rows x cols matrix of draws of `normal`, column by column.
inline Eigen::MatrixXd random_normal(int rows, int cols, std::normal_distribution<double>& normal,
                                     std::mt19937& rng) {
  Eigen::MatrixXd M(rows, cols);
  for (int j = 0; j < cols; ++j)
    for (int i = 0; i < rows; ++i) M(i, j) = normal(rng);
  return M;
}

/// Real Schur form of a random stable matrix (RealSchurForm: exact zeros below the blocks, as
/// the CARE's).
inline Eigen::MatrixXd random_schur_form(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  const Eigen::MatrixXd M = random_normal(n, n, normal, rng);
  cablerobot::RealSchurForm schur(n);
  schur.compute(M, false);
  // M - s I has the Schur form T - s I: shift the spectrum to max Re = -0.5.
  Eigen::MatrixXd T = schur.matrix_t();
  T.diagonal().array() -= schur.eigenvalues_real().maxCoeff() + 0.5;
  return T;
}

}  // namespace cablerobot_bench
