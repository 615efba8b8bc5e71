// Step 6: condition estimate and forward error bound of a CARE solution (as SLICOT's SB02QD:
// the closed-loop Lyapunov operator's inverse, its norm estimated by LAPACK's dlacn2).
#include <algorithm>
#include <cmath>
#include <limits>

#include "cablerobot/solvers/lyapunov.hpp"
#include "care_steps.hpp"

namespace cablerobot::care_steps {

void AccuracyWorkspace::resize(int n) {
  const int size = n * (n + 1) / 2;
  S.resize(n, n);
  M.resize(n, n);
  Work.resize(n, n);
  v.resize(size);
  x.resize(size);
  weights.resize(size);
  isgn.assign(size, 0);
}

namespace {

// The operator Omega(Y) = Acl^T Y + Y Acl on symmetric matrices, parametrised by their lower
// triangles (vech, column by column), and its adjoint. With Acl = Z T Z^T:
//  - Omega^-1(C) = Z Y Z^T, T^T Y + Y T = Z^T C Z (the kernel);
//  - Omega^-*(C) (solves Acl Y + Y Acl^T = C) = Z Y Z^T, T Y + Y T^T = Z^T C Z, which with the
//    reversal P (P = P^T = P^-1) and S = P T^T P (again quasi-triangular in standard form)
//    reads S^T (P Y P) + (P Y P) S = P Z^T C Z P: the same kernel.
class LyapunovOperator {
 public:
  LyapunovOperator(const ClosedLoopSchur& schur, AccuracyWorkspace& ws, NewtonScratch& scratch)
      : s_(schur), ws_(ws), w_(scratch), n_(schur.T.rows()) {
    for (Eigen::Index j = 0; j < n_; ++j)
      for (Eigen::Index i = 0; i < n_; ++i) ws_.S(i, j) = s_.T(n_ - 1 - j, n_ - 1 - i);
  }

  // x <- vech(Omega^-1(M(x))), M(x) the symmetric matrix of x. False when singular.
  bool apply_inverse(double* x) {
    to_symmetric(x, ws_.M);
    w_.Tmp.noalias() = s_.Z.transpose() * ws_.M;
    w_.C.noalias() = w_.Tmp * s_.Z;
    if (!solve_schur_lyapunov(s_.T, w_.C)) return false;
    w_.Tmp.noalias() = s_.Z * w_.C;
    ws_.M.noalias() = w_.Tmp * s_.Z.transpose();
    return to_vech(ws_.M, 1.0, x);
  }

  // x <- adjoint of the above: M^*(Omega^-*(sym L(x))), L(x) the lower triangle of x.
  bool apply_inverse_adjoint(double* x) {
    Eigen::Index k = 0;
    for (Eigen::Index j = 0; j < n_; ++j) {
      ws_.M(j, j) = x[k++];
      for (Eigen::Index i = j + 1; i < n_; ++i, ++k) ws_.M(i, j) = ws_.M(j, i) = 0.5 * x[k];
    }
    w_.Tmp.noalias() = s_.Z.transpose() * ws_.M;
    ws_.Work.noalias() = w_.Tmp * s_.Z;
    for (Eigen::Index j = 0; j < n_; ++j)  // C = P Work P
      for (Eigen::Index i = 0; i < n_; ++i) w_.C(i, j) = ws_.Work(n_ - 1 - i, n_ - 1 - j);
    if (!solve_schur_lyapunov(ws_.S, w_.C)) return false;
    for (Eigen::Index j = 0; j < n_; ++j)  // Y = P C P
      for (Eigen::Index i = 0; i < n_; ++i) ws_.Work(i, j) = w_.C(n_ - 1 - i, n_ - 1 - j);
    w_.Tmp.noalias() = s_.Z * ws_.Work;
    ws_.M.noalias() = w_.Tmp * s_.Z.transpose();
    return to_vech(ws_.M, 2.0, x);
  }

 private:
  void to_symmetric(const double* x, MatrixXd& M) const {
    Eigen::Index k = 0;
    for (Eigen::Index j = 0; j < n_; ++j)
      for (Eigen::Index i = j; i < n_; ++i, ++k) M(i, j) = M(j, i) = x[k];
  }
  // x_k = Y_ii on the diagonal, off_diagonal * (Y_ij + Y_ji) / 2 below it; false if not finite.
  bool to_vech(const MatrixXd& Y, double off_diagonal, double* x) const {
    Eigen::Index k = 0;
    bool finite = true;
    for (Eigen::Index j = 0; j < n_; ++j) {
      x[k++] = Y(j, j);
      for (Eigen::Index i = j + 1; i < n_; ++i, ++k)
        x[k] = off_diagonal * 0.5 * (Y(i, j) + Y(j, i));
    }
    for (Eigen::Index i = 0; i < k; ++i) finite = finite && std::isfinite(x[i]);
    return finite;
  }

  const ClosedLoopSchur& s_;
  AccuracyWorkspace& ws_;
  NewtonScratch& w_;
  Eigen::Index n_;
};

// ||K||_1 by LAPACK's estimator (Hager, Higham), K given by apply(x, transposed). NaN when an
// application fails (singular operator).
template <class Apply>
double estimate_norm1(AccuracyWorkspace& ws, Apply&& apply) {
  int size = static_cast<int>(ws.x.size());
  int kase = 0;
  int isave[3] = {0, 0, 0};
  double est = 0.0;
  for (;;) {
    lapack::dlacn2_(&size, ws.v.data(), ws.x.data(), ws.isgn.data(), &est, &kase, isave);
    if (kase == 0) return est;
    if (!apply(ws.x.data(), kase == 2)) return kNaN;
  }
}

}  // namespace

void estimate_accuracy(const Problem& p, const CareOptions& options, const MatrixXd& X,
                       const Residual& t, const ClosedLoopSchur& schur, AccuracyWorkspace& ws,
                       NewtonScratch& scratch, CareInfo& info) {
  const Eigen::Index n = X.rows();
  constexpr double kInf = std::numeric_limits<double>::infinity();
  LyapunovOperator omega(schur, ws, scratch);

  // ||F||_1 for F = vech o Omega^-1 o M: 1 / sep.
  const double inverse_norm = estimate_norm1(ws, [&](double* x, bool adjoint) {
    return adjoint ? omega.apply_inverse_adjoint(x) : omega.apply_inverse(x);
  });

  // Byers' bound of the relative condition number (1-norms).
  const double x1 = norm1(X);
  MatrixXd& G = ws.Work;  // G = Bhat Bhat^T
  G.noalias() = p.Bhat * p.Bhat.transpose();
  const double g1 = norm1(G);
  info.condition_estimate =
      x1 > 0.0 ? inverse_norm * (norm1(p.Q) + 2.0 * norm1(p.A) * x1 + g1 * x1 * x1) / x1 : kNaN;
  if (std::isnan(inverse_norm)) info.condition_estimate = kInf;

  // Bound of the error in the computed residual: gamma (|Q| + |A^T| |X| + |X| |A| +
  // |X| |Bhat| |Bhat|^T |X|), gamma = (n + m + 4) eps (inner products of length n and m).
  scratch.Tmp.noalias() = X.cwiseAbs() * p.A.cwiseAbs();  // |X| |A|
  MatrixXd& bound = scratch.C;
  bound = scratch.Tmp + scratch.Tmp.transpose() + p.Q.cwiseAbs();
  // |X| |Bhat| (n x m) into the first m columns of Acl's storage, then times its transpose.
  auto XB = scratch.Acl.leftCols(p.m);
  XB.noalias() = X.cwiseAbs() * p.Bhat.cwiseAbs();
  bound.noalias() += XB * XB.transpose();
  const double gamma = (n + p.m + 4) * kEps;
  {
    Eigen::Index k = 0;
    for (Eigen::Index j = 0; j < n; ++j)
      for (Eigen::Index i = j; i < n; ++i, ++k)
        ws.weights(k) = std::abs(t.Res(i, j)) + gamma * bound(i, j);
  }
  // max|X - X_exact| <= || |F| w ||_inf = ||F diag(w)||_inf = ||diag(w) F^T||_1 (first order:
  // Omega(X_exact - X) = -Res(X) up to the quadratic term).
  const double absolute = estimate_norm1(ws, [&](double* x, bool transposed) {
    const Eigen::Index size = ws.weights.size();
    if (transposed) {  // (diag(w) F^T)^T x = F (w .* x)
      for (Eigen::Index k = 0; k < size; ++k) x[k] *= ws.weights(k);
      return omega.apply_inverse(x);
    }
    if (!omega.apply_inverse_adjoint(x)) return false;
    for (Eigen::Index k = 0; k < size; ++k) x[k] *= ws.weights(k);
    return true;
  });
  const double x_max = X.cwiseAbs().maxCoeff();
  if (std::isnan(absolute)) {
    info.forward_error_bound = kInf;
  } else if (x_max > 0.0) {
    info.forward_error_bound = absolute / x_max;
  } else {
    info.forward_error_bound = absolute > 0.0 ? kInf : 0.0;
  }
  info.accuracy_limited =
      info.accuracy_limited || !(info.forward_error_bound <= options.accuracy_threshold);
}

}  // namespace cablerobot::care_steps
