// Step 5: Newton-Kleinman corrections with lagged closed-loop Schur forms.
#include <algorithm>
#include <cmath>
#include <string>

#include "cablerobot/solvers/lyapunov.hpp"
#include "care_steps.hpp"

namespace cablerobot::care_steps {

void ClosedLoopSchur::resize(int n) {
  T.resize(n, n);
  Z.resize(n, n);
  schur = RealSchurForm(n);
  valid = false;
}

void NewtonScratch::resize(int n) {
  Acl.resize(n, n);
  C.resize(n, n);
  Tmp.resize(n, n);
  Chol.resize(n, n);
  X_previous.resize(n, n);
}

bool factorize_closed_loop(const char* fn, const Problem& p, const MatrixXd& W,
                           ClosedLoopSchur& out, NewtonScratch& scratch) {
  scratch.Acl = p.A;
  scratch.Acl.noalias() -= p.Bhat * W.transpose();
  if (!out.schur.compute(scratch.Acl, true))
    throw CareError(std::string(fn) +
                    " fails: the QR algorithm did not converge on the closed-loop matrix");
  out.T = out.schur.matrix_t();
  out.Z = out.schur.matrix_u();
  out.valid = true;
  return out.schur.eigenvalues_real().maxCoeff() < 0.0;
}

bool newton_correction(const ClosedLoopSchur& s, const MatrixXd& Res, MatrixXd& X,
                       NewtonScratch& w) {
  const Eigen::Index n = X.rows();
  // C = -Z^T Res Z.
  w.Tmp.noalias() = s.Z.transpose() * Res;
  w.C.noalias() = -w.Tmp * s.Z;
  // T^T Y + Y T = C (Bartels-Stewart in Schur coordinates; LAPACK's dtrsyl solves the same
  // equation as a general Sylvester one, about 4x slower at n = 24).
  if (!solve_schur_lyapunov(s.T, w.C)) return false;
  // Delta = Z Y Z^T, added symmetrised.
  w.Tmp.noalias() = s.Z * w.C;
  w.C.noalias() = w.Tmp * s.Z.transpose();
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = j; i < n; ++i) {
      const double x = X(i, j) + 0.5 * (w.C(i, j) + w.C(j, i));
      X(i, j) = x;
      X(j, i) = x;
    }
  return w.C.allFinite();
}

// -(Acl^T X + X Acl) = 2 XGX - P - P^T > 0, with a margin for the rounding in forming it.
bool certify_stabilising(const MatrixXd& X, const Residual& t, MatrixXd& chol) {
  const Eigen::Index n = X.rows();
  chol = X;
  if (!cholesky_lower_in_place(chol)) return false;
  double scale = 0.0;
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = 0; i < n; ++i) {
      chol(i, j) = 2.0 * t.XGX(i, j) - t.P(i, j) - t.P(j, i);
      scale = std::max(scale, std::abs(t.P(i, j)) + t.XGX(i, j));
    }
  chol.diagonal().array() -= 100.0 * static_cast<double>(n) * kEps * scale;
  return cholesky_lower_in_place(chol);
}

double closed_loop_abscissa(const char* fn, const Problem& p, const MatrixXd& W,
                            RealSchurForm& schur, NewtonScratch& scratch) {
  scratch.Acl = p.A;
  scratch.Acl.noalias() -= p.Bhat * W.transpose();
  if (!schur.compute(scratch.Acl, false))
    throw CareError(std::string(fn) +
                    " fails: the QR algorithm did not converge on the closed-loop matrix");
  return schur.eigenvalues_real().maxCoeff();
}

CareFallback newton_iterate(const char* fn, const Problem& p, const CareOptions& options,
                            double residual, NewtonState s, CareInfo& info) {
  info.relative_residual = residual;
  if (residual <= options.tolerance && certify_stabilising(s.X, s.terms, s.scratch.Chol)) {
    info.lyapunov_certified = true;
    return CareFallback::kNone;
  }
  bool refresh = !(options.reuse_schur && s.schur.valid);
  while (info.iterations < options.max_iterations) {
    if (!options.reuse_schur) refresh = true;
    const bool lagged = !refresh;
    if (refresh) {
      ++info.closed_loop_factorizations;
      // Newton needs a stabilising iterate; a lagged correction may have left one that is
      // not: let the Schur method decide.
      if (!factorize_closed_loop(fn, p, s.terms.W, s.schur, s.scratch))
        return CareFallback::kNotStabilising;
      refresh = false;
    }
    s.scratch.X_previous = s.X;
    if (!newton_correction(s.schur, s.terms.Res, s.X, s.scratch)) {
      s.X = s.scratch.X_previous;
      if (lagged) {
        residual = evaluate_residual(p, s.X, s.terms);
        refresh = true;
        continue;
      }
      return CareFallback::kLyapunovFailed;
    }
    ++info.iterations;
    const double previous = residual;
    residual = evaluate_residual(p, s.X, s.terms);
    info.relative_residual = residual;
    if (residual <= options.tolerance) {
      if (certify_stabilising(s.X, s.terms, s.scratch.Chol)) {
        info.lyapunov_certified = true;
        return CareFallback::kNone;
      }
      const double abscissa = closed_loop_abscissa(fn, p, s.terms.W, s.schur.schur, s.scratch);
      if (abscissa < 0.0) {
        info.closed_loop_abscissa = abscissa;
        return CareFallback::kNone;
      }
      return CareFallback::kNotStabilising;
    }
    if (lagged) {
      if (!(residual < previous)) {  // the lagged correction did not help: undo it
        s.X = s.scratch.X_previous;
        residual = evaluate_residual(p, s.X, s.terms);
        info.relative_residual = residual;
        refresh = true;
      } else {
        // Lagged corrections converge linearly with the observed contraction c; refresh
        // (one closed-loop Schur form, about the cost of two lagged corrections, after which
        // Newton converges quadratically) when more than two would still be needed.
        const double contraction = residual / previous;
        if (contraction * contraction > options.tolerance / residual) refresh = true;
      }
    }
  }
  return CareFallback::kNotConverged;
}

// A Schur solution above the tolerance carries rounding from an ill-conditioned Schur form;
// with force_first (badly scaled data: rounding in the balanced coordinates shows in the small
// entries of X more than in the residual, or an accuracy estimate that needs the closed-loop
// Schur form anyway) one correction runs whatever the residual.
void refine(const char* fn, const Problem& p, const CareOptions& options, int max_steps,
            bool force_first, double first_acceptance, NewtonState s, CareInfo& info) {
  for (int k = 0;
       k < max_steps && (info.relative_residual > options.tolerance || (force_first && k == 0));
       ++k) {
    ++info.closed_loop_factorizations;
    if (!factorize_closed_loop(fn, p, s.terms.W, s.schur, s.scratch)) break;
    s.scratch.X_previous = s.X;
    const bool solved = newton_correction(s.schur, s.terms.Res, s.X, s.scratch);
    const double residual = solved ? evaluate_residual(p, s.X, s.terms) : kNaN;
    const double accept = (force_first && k == 0) ? first_acceptance : info.relative_residual;
    if (!(residual < accept)) {
      s.X = s.scratch.X_previous;
      evaluate_residual(p, s.X, s.terms);
      break;
    }
    info.relative_residual = residual;
    ++info.refinements;
  }
}

}  // namespace cablerobot::care_steps
