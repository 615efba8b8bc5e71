// Step 1 of a CARE solve: check the data and set up the problem (R = L L^T, Bhat = B L^-T).
#include <stdexcept>
#include <string>

#include "care_steps.hpp"

namespace cablerobot::care_steps {

void Problem::resize(int states, int inputs) {
  n = states;
  m = inputs;
  A.resize(n, n);
  B.resize(n, m);
  Q.resize(n, n);
  R.resize(m, m);
  L.resize(m, m);
  Bhat.resize(n, m);
}

void check_shapes(const char* fn, const ConstRef& A, const ConstRef& B, const ConstRef& Q,
                  const ConstRef& R) {
  auto f = [fn] { return std::string(fn); };  // built only when throwing (no allocation)
  if (A.rows() < 1 || A.rows() != A.cols())
    throw std::invalid_argument(f() + " fails: A must be square and non-empty, got " + shape(A));
  const Eigen::Index states = A.rows();
  if (B.rows() != states || B.cols() < 1)
    throw std::invalid_argument(f() + " fails: B must have " + std::to_string(states) +
                                " rows (as A is " + shape(A) + ") and at least one column, got " +
                                shape(B));
  const Eigen::Index inputs = B.cols();
  if (Q.rows() != states || Q.cols() != states)
    throw std::invalid_argument(f() + " fails: Q must be " + std::to_string(states) + "x" +
                                std::to_string(states) + " (as A), got " + shape(Q));
  if (R.rows() != inputs || R.cols() != inputs)
    throw std::invalid_argument(f() + " fails: R must be " + std::to_string(inputs) + "x" +
                                std::to_string(inputs) + " (B has " + std::to_string(inputs) +
                                " columns), got " + shape(R));
}

namespace {

// Q symmetric (any inertia: the stabilising solution exists whenever the Hamiltonian has no
// eigenvalue on the imaginary axis and (A, B) is stabilisable, which the Schur method checks).
void validate_q(const char* fn, const ConstRef& Q_in, ValidatedWeights& cache, Problem& p) {
  cache.q_valid = false;
  check_symmetric(fn, "Q", Q_in);
  p.Q = 0.5 * (Q_in + Q_in.transpose());
  p.q_norm = p.Q.norm();
  cache.Q_input = Q_in;
  cache.q_valid = true;
}

void validate_r(const char* fn, const ConstRef& R_in, ValidatedWeights& cache, Problem& p) {
  cache.r_valid = false;
  check_symmetric(fn, "R", R_in);
  p.R = 0.5 * (R_in + R_in.transpose());
  p.L = p.R;
  int info = 0;
  lapack::dpotrf_("L", &p.m, p.L.data(), &p.m, &info, 1);
  if (info < 0)
    throw CareError(std::string(fn) +
                    " fails: LAPACK dpotrf returned info = " + std::to_string(info));
  if (info > 0)
    throw std::invalid_argument(std::string(fn) +
                                " fails: R must be positive definite, got smallest eigenvalue " +
                                format_number(smallest_eigenvalue(p.R)));
  p.L.triangularView<Eigen::StrictlyUpper>().setZero();
  const double spread = p.L.diagonal().maxCoeff() / p.L.diagonal().minCoeff();
  p.r_spread = spread * spread;
  cache.R_input = R_in;
  cache.r_valid = true;
}

}  // namespace

void set_problem(const char* fn, const ConstRef& A, const ConstRef& B, const ConstRef& Q,
                 const ConstRef& R, ValidatedWeights& cache, Problem& p) {
  check_finite(fn, "A", A);
  check_finite(fn, "B", B);
  check_finite(fn, "Q", Q);
  check_finite(fn, "R", R);
  if (!cache.q_valid || cache.Q_input.rows() != Q.rows() ||
      !(cache.Q_input.array() == Q.array()).all())
    validate_q(fn, Q, cache, p);
  if (!cache.r_valid || cache.R_input.rows() != R.rows() ||
      !(cache.R_input.array() == R.array()).all())
    validate_r(fn, R, cache, p);
  p.A = A;
  p.B = B;
  // Bhat = B L^-T: Bhat L^T = B column by column, Bhat_j = (B_j - sum_{k<j} Bhat_k l_jk) / l_jj
  // (m x m triangular solves this small are several times faster as plain loops).
  for (int j = 0; j < p.m; ++j) {
    p.Bhat.col(j) = B.col(j);
    for (int k = 0; k < j; ++k) p.Bhat.col(j) -= p.L(j, k) * p.Bhat.col(k);
    p.Bhat.col(j) /= p.L(j, j);
  }
}

}  // namespace cablerobot::care_steps
