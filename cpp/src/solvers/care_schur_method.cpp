// Step 4: the Schur method (Laub 1979) on the balanced Hamiltonian.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "cablerobot/solvers/lyapunov.hpp"
#include "care_steps.hpp"

namespace cablerobot::care_steps {

void SchurMethodWorkspace::resize(int n) {
  const int n2 = 2 * n;
  G.resize(n, n);
  Ab.resize(n, n);
  Qb.resize(n, n);
  Gb.resize(n, n);
  H.resize(n2, n2);
  LU.resize(n, n);
  Y.resize(n, n);
  d.resize(n);
  work_con.resize(4 * n);
  work.resize(n2);
  select.assign(n2, 0);
  ipiv.assign(n, 0);
  iwork.assign(n, 0);
  schur = RealSchurForm(n2);
}

namespace {

// B <- U11^-T B with the LU factors of U11 from dgetrf (U11 = P L U, so U11^-T = P L^-T U^-T):
// what dgetrs("T") does, by Eigen's triangular solves (measured 5.2 against 6.7 us at n = 24
// with 24 right-hand sides, OpenBLAS running its generic kernels here).
void solve_u11_transposed(const MatrixXd& LU, const std::vector<int>& ipiv, MatrixXd& B) {
  LU.triangularView<Eigen::Upper>().transpose().solveInPlace(B);
  LU.triangularView<Eigen::UnitLower>().transpose().solveInPlace(B);
  for (Eigen::Index i = LU.rows() - 1; i >= 0; --i) {
    const Eigen::Index p = ipiv[i] - 1;
    if (p != i) B.row(i).swap(B.row(p));
  }
}

[[noreturn]] void no_solution(const char* fn, const std::string& reason) {
  throw CareError(std::string(fn) + " fails: no stabilising solution: " + reason);
}

}  // namespace

void schur_method(const char* fn, const Problem& p, bool balance, SchurMethodWorkspace& ws,
                  MatrixXd& X, CareInfo& info) {
  const int n = p.n;
  const int n2 = 2 * n;
  info.schur_method = true;
  // G = Bhat Bhat^T (exactly symmetric).
  ws.G.noalias() = p.Bhat * p.Bhat.transpose();
  mirror_lower(ws.G);  // exactly symmetric
  ws.Ab = p.A;
  ws.Qb = p.Q;
  ws.Gb = ws.G;
  if (balance) {
    balance_hamiltonian(ws.Ab, ws.Qb, ws.Gb, ws.d);
  } else {
    ws.d.setOnes();
  }
  ws.H.topLeftCorner(n, n) = ws.Ab;
  ws.H.topRightCorner(n, n) = -ws.Gb;
  ws.H.bottomLeftCorner(n, n) = -ws.Qb;
  ws.H.bottomRightCorner(n, n) = -ws.Ab.transpose();
  const double h_norm = norm1(ws.H);

  // Ordered real Schur form H U = U T (T in H): the QR algorithm (RealSchurForm), then
  // LAPACK's reordering dtrsen moves the stable eigenvalues first (docs/care.md: measured
  // faster than LAPACK's dgees at this size).
  if (!ws.schur.compute(ws.H, true))
    throw CareError(std::string(fn) +
                    " fails: the QR algorithm did not converge on the Hamiltonian");
  // Reordered in place (dtrsen works on the decomposition's own storage: no copies).
  MatrixXd& T = ws.schur.mutable_matrix_t();
  MatrixXd& U = ws.schur.mutable_matrix_u();
  VectorXd& wr = ws.schur.mutable_eigenvalues_real();
  VectorXd& wi = ws.schur.mutable_eigenvalues_imag();
  // Eigenvalues on or within rounding distance of the imaginary axis: no stabilising solution
  // can be told apart there (checked before the reordering, which fails or reports a crossing
  // for such eigenvalues with a less telling message).
  double gap = std::numeric_limits<double>::infinity();
  int closest = 0;
  for (int i = 0; i < n2; ++i) {
    if (std::abs(wr(i)) < gap) {
      gap = std::abs(wr(i));
      closest = i;
    }
  }
  const double axis_tolerance = 100.0 * n2 * kEps * h_norm;
  info.hamiltonian_gap = h_norm > 0.0 ? gap / h_norm : 0.0;
  if (gap <= axis_tolerance) {
    no_solution(fn, "the Hamiltonian has the eigenvalue " + format_number(wr(closest)) +
                        (wi(closest) >= 0.0 ? " + " : " - ") +
                        format_number(std::abs(wi(closest))) +
                        "i on or near the imaginary axis (|Re| <= 100 (2n) eps ||H||_1 = " +
                        format_number(axis_tolerance) +
                        "): (A, B) has an uncontrollable mode or (Q, A) an unobservable mode on "
                        "the imaginary axis, or an indefinite Q puts eigenvalues there");
  }
  auto fail = [&](const std::string& reason) { no_solution(fn, reason); };
  for (int i = 0; i < n2; ++i) ws.select[i] = wr(i) < 0.0 ? 1 : 0;
  int sdim = 0, info_lapack = 0;
  {
    double s_cond = 0.0, sep = 0.0;
    const int lwork = n2, liwork = 1;
    lapack::dtrsen_("N", "V", ws.select.data(), &n2, T.data(), &n2, U.data(), &n2, wr.data(),
                    wi.data(), &sdim, &s_cond, &sep, ws.work.data(), &lwork, ws.iwork.data(),
                    &liwork, &info_lapack, 1, 1);
  }
  if (info_lapack < 0)
    throw CareError(std::string(fn) + " fails: LAPACK dtrsen rejected argument " +
                    std::to_string(-info_lapack));
  if (info_lapack == 1)
    fail(
        "the stable Hamiltonian eigenvalues could not be ordered first (LAPACK dtrsen info = "
        "1: eigenvalues too close to each other or to the imaginary axis)");
  for (int i = 0; i < n2; ++i)
    if ((wr(i) < 0.0) != (i < sdim))
      fail(
          "reordering the Schur form moved eigenvalues across the imaginary axis: Hamiltonian "
          "eigenvalues too close to the imaginary axis");

  if (sdim != n)
    fail("the Hamiltonian has " + std::to_string(sdim) +
         " stable eigenvalues, "
         "expected n = " +
         std::to_string(n));
  double abscissa = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) abscissa = std::max(abscissa, wr(i));
  info.closed_loop_abscissa = abscissa;

  // X = U21 U11^-1: solve U11^T Y = U21^T, so that Y = X^T.
  ws.LU = U.topLeftCorner(n, n);
  const double u11_norm = norm1(ws.LU);
  lapack::dgetrf_(&n, &n, ws.LU.data(), &n, ws.ipiv.data(), &info_lapack);
  if (info_lapack < 0)
    throw CareError(std::string(fn) +
                    " fails: LAPACK dgetrf returned info = " + std::to_string(info_lapack));
  double rcond = 0.0;
  if (info_lapack == 0) {
    lapack::dgecon_("1", &n, ws.LU.data(), &n, &u11_norm, &rcond, ws.work_con.data(),
                    ws.iwork.data(), &info_lapack, 1);
    if (info_lapack != 0)
      throw CareError(std::string(fn) +
                      " fails: LAPACK dgecon returned info = " + std::to_string(info_lapack));
  }
  info.u11_rcond = rcond;
  if (!(rcond > n * kEps))
    fail("U11 is singular (reciprocal condition number " + format_number(rcond) +
         " <= n eps): (A, B) is not stabilisable");
  ws.Y = U.bottomLeftCorner(n, n).transpose();
  solve_u11_transposed(ws.LU, ws.ipiv, ws.Y);
  const double y_norm = norm1(ws.Y);
  info.asymmetry = y_norm > 0.0 ? asymmetry_norm1(ws.Y) / y_norm : 0.0;
  // A pair of eigenvalues on the axis in a Jordan block (an uncontrollable but observable, or
  // unobservable but controllable, mode on the axis) is split by rounding to +-O(sqrt(eps)),
  // passing the test above; the subspace computed then is far from Lagrangian.
  const double sqrt_eps = std::sqrt(kEps);
  if (gap <= sqrt_eps * h_norm && info.asymmetry > sqrt_eps) {
    fail("the Hamiltonian has the eigenvalue " + format_number(wr(closest)) +
         (wi(closest) >= 0.0 ? " + " : " - ") + format_number(std::abs(wi(closest))) +
         "i within sqrt(eps) ||H||_1 = " + format_number(sqrt_eps * h_norm) +
         " of the imaginary axis and the computed stable subspace is not Lagrangian "
         "(||X - X^T||_1 / ||X||_1 = " +
         format_number(info.asymmetry) +
         " > sqrt(eps)): an eigenvalue pair on the imaginary axis split by rounding ((A, B) "
         "has an uncontrollable or (Q, A) an unobservable mode on the imaginary axis)");
  }
  // Symmetrise and undo the balancing: X = D^-1 Xb D^-1.
  for (int j = 0; j < n; ++j) {
    for (int i = j; i < n; ++i) {
      const double x = 0.5 * (ws.Y(i, j) + ws.Y(j, i)) / (ws.d(i) * ws.d(j));
      X(i, j) = x;
      X(j, i) = x;
    }
  }
  info.balance_spread = ws.d.maxCoeff() / ws.d.minCoeff();
}

// In the balanced coordinates (Ab = D^-1 A D, Gb = D^-1 G D^-1, Xb = D X D) the first block row
// of Hb [U11; U21] = [U11; U21] T11 reads (Ab - Gb Xb) U11 = U11 T11 with Xb = U21 U11^-1, so
// the closed loop of the Schur solution is A - G X = D (Ab - Gb Xb) D^-1 = V T11 V^-1 with
// V = D U11: the Newton correction needs no closed-loop Schur form, only the LU of U11 that
// schur_method computed. (T11 is exact for the unsymmetrised Xb; the symmetrisation and
// rounding make this a chord step, checked by the caller's residual.)
bool hamiltonian_basis_correction(const Problem& p, SchurMethodWorkspace& ws, const MatrixXd& Res,
                                  MatrixXd& X, MatrixXd& C, MatrixXd& Tmp) {
  const int n = p.n;
  const MatrixXd& T = ws.schur.matrix_t();
  const auto U11 = ws.schur.matrix_u().topLeftCorner(n, n);
  // C = -V^T Res V = -U11^T (D Res D) U11.
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) C(i, j) = Res(i, j) * ws.d(i) * ws.d(j);
  Tmp.noalias() = U11.transpose() * C;
  C.noalias() = -Tmp * U11;
  if (!solve_schur_lyapunov(T.topLeftCorner(n, n), C)) return false;
  // Delta_b = U11^-T Y U11^-1 = U11^-T (U11^-T Y)^T (Y symmetric): two solves with U11^T.
  solve_u11_transposed(ws.LU, ws.ipiv, C);
  Tmp = C.transpose();
  solve_u11_transposed(ws.LU, ws.ipiv, Tmp);
  // Delta = D^-1 Delta_b D^-1, added symmetrised.
  bool finite = true;
  for (int j = 0; j < n; ++j)
    for (int i = j; i < n; ++i) {
      const double delta = 0.5 * (Tmp(i, j) + Tmp(j, i)) / (ws.d(i) * ws.d(j));
      finite = finite && std::isfinite(delta);
      const double x = X(i, j) + delta;
      X(i, j) = x;
      X(j, i) = x;
    }
  return finite;
}

}  // namespace cablerobot::care_steps
