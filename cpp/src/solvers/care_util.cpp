// Small helpers of the CARE steps: norms, the small Cholesky test, input checks.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "care_steps.hpp"

namespace cablerobot::care_steps {

std::string shape(const ConstRef& M) {
  return std::to_string(M.rows()) + "x" + std::to_string(M.cols());
}

// Column-oriented (left-looking) Cholesky for the small positive-definiteness tests of the warm
// path: the inner loops run down contiguous columns (faster than LAPACK's dpotrf at n = 24).
bool cholesky_lower_in_place(MatrixXd& M) {
  const Eigen::Index n = M.rows();
  for (Eigen::Index j = 0; j < n; ++j) {
    double* column = &M(0, j);
    for (Eigen::Index k = 0; k < j; ++k) {
      const double l_jk = M(j, k);
      const double* source = &M(0, k);
      for (Eigen::Index i = j; i < n; ++i) column[i] -= l_jk * source[i];
    }
    const double pivot = column[j];
    if (!(pivot > 0.0)) return false;
    const double root = std::sqrt(pivot);
    column[j] = root;
    const double inverse = 1.0 / root;
    for (Eigen::Index i = j + 1; i < n; ++i) column[i] *= inverse;
  }
  return true;
}

void mirror_lower(MatrixXd& M) {
  const Eigen::Index n = M.rows();
  for (Eigen::Index j = 1; j < n; ++j)
    for (Eigen::Index i = 0; i < j; ++i) M(i, j) = M(j, i);
}

double norm1(const ConstRef& M) {
  double largest = 0.0;
  for (Eigen::Index j = 0; j < M.cols(); ++j) largest = std::max(largest, M.col(j).lpNorm<1>());
  return largest;
}

double asymmetry_norm1(const ConstRef& M) {
  double largest = 0.0;
  for (Eigen::Index j = 0; j < M.cols(); ++j) {
    double column = 0.0;
    for (Eigen::Index i = 0; i < M.rows(); ++i) column += std::abs(M(i, j) - M(j, i));
    largest = std::max(largest, column);
  }
  return largest;
}

void check_finite(const char* fn, const char* name, const ConstRef& M) {
  if (M.allFinite()) return;
  for (Eigen::Index j = 0; j < M.cols(); ++j)
    for (Eigen::Index i = 0; i < M.rows(); ++i)
      if (!std::isfinite(M(i, j)))
        throw std::invalid_argument(std::string(fn) + " fails: " + name + " must be finite, got " +
                                    format_number(M(i, j)) + " at entry (" + std::to_string(i) +
                                    ", " + std::to_string(j) + ")");
}

void check_symmetric(const char* fn, const char* name, const ConstRef& M) {
  const double asym = asymmetry_norm1(M);
  const double tolerance = 100.0 * kEps * norm1(M);
  if (asym > tolerance)
    throw std::invalid_argument(std::string(fn) + " fails: " + name + " must be symmetric, got ||" +
                                name + " - " + name + "^T||_1 = " + format_number(asym) +
                                " > 100 eps ||" + name + "||_1 = " + format_number(tolerance));
}

double smallest_eigenvalue(const MatrixXd& symmetric) {
  return Eigen::SelfAdjointEigenSolver<MatrixXd>(symmetric, Eigen::EigenvaluesOnly)
      .eigenvalues()(0);
}

}  // namespace cablerobot::care_steps
