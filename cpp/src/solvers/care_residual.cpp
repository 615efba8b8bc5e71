// Step 2: the CARE residual of an iterate and the gain.
#include <Eigen/Cholesky>
#include <cmath>

#include "care_steps.hpp"

namespace cablerobot::care_steps {

void Residual::resize(int n, int m) {
  W.resize(n, m);
  P.resize(n, n);
  XGX.resize(n, n);
  Res.resize(n, n);
}

double evaluate_residual(const Problem& p, const MatrixXd& X, Residual& out) {
  const int n = p.n;
  out.W.noalias() = X * p.Bhat;
  out.P.noalias() = X * p.A;
  out.XGX.noalias() = out.W * out.W.transpose();
  double res2 = 0.0, p2 = 0.0, g2 = 0.0;
  for (int j = 0; j < n; ++j) {
    for (int i = j; i < n; ++i) {
      const double r = out.P(i, j) + out.P(j, i) - out.XGX(i, j) + p.Q(i, j);
      out.Res(i, j) = r;
      out.Res(j, i) = r;
      out.XGX(j, i) = out.XGX(i, j);
      const double weight = (i == j) ? 1.0 : 2.0;
      res2 += weight * r * r;
      g2 += weight * out.XGX(i, j) * out.XGX(i, j);
      p2 += out.P(i, j) * out.P(i, j) + (i == j ? 0.0 : out.P(j, i) * out.P(j, i));
    }
  }
  const double scale = p.q_norm + 2.0 * std::sqrt(p2) + std::sqrt(g2);
  const double residual = std::sqrt(res2);
  return scale > 0.0 ? residual / scale : (residual > 0.0 ? 1.0 : 0.0);
}

double evaluate_residual_extended(const Problem& p, const MatrixXd& X, MatrixXd& Res) {
  using MatrixL = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
  const MatrixL Xl = X.cast<long double>();
  const MatrixL N = Xl * p.B.cast<long double>();  // X B
  const Eigen::LLT<MatrixL> llt(p.R.cast<long double>());
  const MatrixL Z = llt.matrixL().solve(N.transpose());  // L^-1 B^T X
  const MatrixL XGX = Z.transpose() * Z;
  const MatrixL P = Xl * p.A.cast<long double>();
  const MatrixL residual = P + P.transpose() - XGX + p.Q.cast<long double>();
  Res = residual.cast<double>();
  const long double scale = static_cast<long double>(p.q_norm) + 2 * P.norm() + XGX.norm();
  const double value = static_cast<double>(residual.norm());
  return scale > 0 ? static_cast<double>(residual.norm() / scale) : (value > 0.0 ? 1.0 : 0.0);
}

// K^T L = W column by column from the last: K^T_j = (W_j - sum_{k>j} K^T_k l_kj) / l_jj.
void compute_gain(const Problem& p, const MatrixXd& W, MatrixXd& Kt, MatrixXd& K) {
  for (int j = p.m - 1; j >= 0; --j) {
    Kt.col(j) = W.col(j);
    for (int k = j + 1; k < p.m; ++k) Kt.col(j) -= p.L(k, j) * Kt.col(k);
    Kt.col(j) /= p.L(j, j);
  }
  K = Kt.transpose();
}

}  // namespace cablerobot::care_steps
