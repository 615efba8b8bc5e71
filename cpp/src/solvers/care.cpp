// CARE solvers: the Schur method on the balanced Hamiltonian and warm-started Newton-Kleinman.
// Method and choices: docs/care.md.
#include "cablerobot/solvers/care.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "cablerobot/solvers/lyapunov.hpp"
#include "cablerobot/solvers/real_schur.hpp"
#include "lapack.hpp"

namespace cablerobot::solvers {

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using ConstRef = Eigen::Ref<const Eigen::MatrixXd>;

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Balancing spread max(d) / min(d) from which a Schur solution is refined once (see refine).
constexpr double kSpreadForRefinement = 1024.0;

std::string shape(const ConstRef& M) {
  return std::to_string(M.rows()) + "x" + std::to_string(M.cols());
}

std::string format_number(double value) {
  std::ostringstream out;
  out.precision(3);
  out << value;
  return out.str();
}

// Cholesky factorisation M = L L^T in place (lower triangle; the upper one is not used), for
// the small positive-definiteness tests of the warm path: column-oriented (left-looking), the
// inner loops run down contiguous columns. False when a pivot is not positive (M is then
// not positive definite to working precision).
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

// Copies the lower triangle of a square matrix onto its upper triangle.
void mirror_lower(MatrixXd& M) {
  const Eigen::Index n = M.rows();
  for (Eigen::Index j = 1; j < n; ++j)
    for (Eigen::Index i = 0; i < j; ++i) M(i, j) = M(j, i);
}

// ||M||_1 (largest column sum of |m_ij|).
double norm1(const ConstRef& M) {
  double largest = 0.0;
  for (Eigen::Index j = 0; j < M.cols(); ++j) largest = std::max(largest, M.col(j).lpNorm<1>());
  return largest;
}

// ||M - M^T||_1.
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

double smallest_eigenvalue(const MatrixXd& symmetric) {  // error paths only (allocates)
  return Eigen::SelfAdjointEigenSolver<MatrixXd>(symmetric, Eigen::EigenvaluesOnly)
      .eigenvalues()(0);
}

}  // namespace

const char* to_string(CareFallback reason) {
  switch (reason) {
    case CareFallback::none:
      return "none";
    case CareFallback::not_stabilising:
      return "not_stabilising";
    case CareFallback::not_converged:
      return "not_converged";
    case CareFallback::lyapunov_failed:
      return "lyapunov_failed";
  }
  return "unknown";
}

// ---------------------------------------------------------------------------------------------
// Workspace: every matrix the solves need, sized once per (n, m).
struct CareSolver::Workspace {
  CareOptions options;
  const char* fn = "CareSolver::solve";
  int n = 0, m = 0;

  // The problem of the last solve (Q, R symmetrised; L the Cholesky factor of R).
  MatrixXd A, Q, R, L, Bhat;  // Bhat = B L^-T, so that G = Bhat Bhat^T
  MatrixXd Q_input, R_input;  // Q and R as last validated (skip re-validation when equal)
  bool q_validated = false, r_validated = false;
  double q_norm = 0.0;  // ||Q||_F

  // Solution and residual terms: W = X Bhat, P = X A, XGX = W W^T, Res the CARE residual.
  MatrixXd X, K, Kt, W, P, XGX, Res, X_previous;
  bool has_solution = false;
  // The solutions of the last two solves of a warm sequence, for the linear predictor.
  MatrixXd X_last, X_before_last, X_third_last;
  bool has_history = false;
  int history_depth = 0;  // valid entries among X_last, X_before_last, X_third_last
  CareInfo info;

  // Schur method.
  MatrixXd G, Ab, Qb, Gb, H, U, LU, Y;
  VectorXd d, wr2, wi2, work2, work_con;
  std::vector<lapack::Logical> select2;
  std::vector<int> ipiv, iwork;
  RealSchurForm hamiltonian_schur;

  // Newton: Schur form Acl = Z T Z^T of a closed-loop matrix, and scratch.
  MatrixXd T, Z, C, Tmp, Chol;
  RealSchurForm closed_loop_schur;
  bool schur_reference = false;

  explicit Workspace(const CareOptions& opts) : options(opts) { check_options(options); }

  static void check_options(const CareOptions& o) {
    if (!(o.tolerance > 0.0) || !std::isfinite(o.tolerance))
      throw std::invalid_argument("CareOptions fails: tolerance must be positive and finite, got " +
                                  format_number(o.tolerance));
    if (o.max_refinements < 0)
      throw std::invalid_argument("CareOptions fails: max_refinements must be >= 0, got " +
                                  std::to_string(o.max_refinements));
    if (o.max_iterations < 0)
      throw std::invalid_argument("CareOptions fails: max_iterations must be >= 0, got " +
                                  std::to_string(o.max_iterations));
  }

  void resize(int states, int inputs) {
    if (states == n && inputs == m) return;
    n = states;
    m = inputs;
    const int n2 = 2 * n;
    A.resize(n, n);
    Q.resize(n, n);
    R.resize(m, m);
    L.resize(m, m);
    Bhat.resize(n, m);
    Q_input.resize(n, n);
    R_input.resize(m, m);
    X.resize(n, n);
    K.resize(m, n);
    Kt.resize(n, m);
    W.resize(n, m);
    P.resize(n, n);
    XGX.resize(n, n);
    Res.resize(n, n);
    X_previous.resize(n, n);
    X_last.resize(n, n);
    X_before_last.resize(n, n);
    X_third_last.resize(n, n);
    history_depth = 0;
    has_history = false;
    G.resize(n, n);
    Ab.resize(n, n);
    Qb.resize(n, n);
    Gb.resize(n, n);
    H.resize(n2, n2);
    U.resize(n2, n2);
    LU.resize(n, n);
    Y.resize(n, n);
    d.resize(n);
    wr2.resize(n2);
    wi2.resize(n2);
    work_con.resize(4 * n);
    work2.resize(n2);
    select2.assign(n2, 0);
    ipiv.assign(n, 0);
    iwork.assign(n, 0);
    hamiltonian_schur = RealSchurForm(n2);
    T.resize(n, n);
    Z.resize(n, n);
    C.resize(n, n);
    Tmp.resize(n, n);
    Chol.resize(n, n);
    closed_loop_schur = RealSchurForm(n);
    q_validated = r_validated = false;
    has_solution = false;
    schur_reference = false;
  }

  // --- Input checks ------------------------------------------------------------------------
  void prepare(const ConstRef& A_in, const ConstRef& B_in, const ConstRef& Q_in,
               const ConstRef& R_in) {
    auto f = [this] { return std::string(fn); };
    if (A_in.rows() < 1 || A_in.rows() != A_in.cols())
      throw std::invalid_argument(f() + " fails: A must be square and non-empty, got " +
                                  shape(A_in));
    const Eigen::Index states = A_in.rows();
    if (B_in.rows() != states || B_in.cols() < 1)
      throw std::invalid_argument(f() + " fails: B must have " + std::to_string(states) +
                                  " rows (as A is " + shape(A_in) +
                                  ") and at least one column, got " + shape(B_in));
    const Eigen::Index inputs = B_in.cols();
    if (Q_in.rows() != states || Q_in.cols() != states)
      throw std::invalid_argument(f() + " fails: Q must be " + std::to_string(states) + "x" +
                                  std::to_string(states) + " (as A), got " + shape(Q_in));
    if (R_in.rows() != inputs || R_in.cols() != inputs)
      throw std::invalid_argument(f() + " fails: R must be " + std::to_string(inputs) + "x" +
                                  std::to_string(inputs) + " (B has " + std::to_string(inputs) +
                                  " columns), got " + shape(R_in));
    check_finite(fn, "A", A_in);
    check_finite(fn, "B", B_in);
    check_finite(fn, "Q", Q_in);
    check_finite(fn, "R", R_in);
    resize(static_cast<int>(states), static_cast<int>(inputs));

    if (!q_validated || !(Q_input.array() == Q_in.array()).all()) validate_q(Q_in);
    if (!r_validated || !(R_input.array() == R_in.array()).all()) validate_r(R_in);
    A = A_in;
    // Bhat = B L^-T: Bhat L^T = B column by column, Bhat_j = (B_j - sum_{k<j} Bhat_k l_jk) / l_jj
    // (m x m triangular solves this small are several times faster as plain loops).
    for (int j = 0; j < m; ++j) {
      Bhat.col(j) = B_in.col(j);
      for (int k = 0; k < j; ++k) Bhat.col(j) -= L(j, k) * Bhat.col(k);
      Bhat.col(j) /= L(j, j);
    }
  }

  void validate_q(const ConstRef& Q_in) {
    q_validated = false;
    check_symmetric(fn, "Q", Q_in);
    Q = 0.5 * (Q_in + Q_in.transpose());
    // Positive semi-definite up to rounding: Q + delta I must have a Cholesky factor.
    const double delta = 100.0 * n * kEps * norm1(Q) + std::numeric_limits<double>::min();
    Chol = Q;
    Chol.diagonal().array() += delta;
    int info_chol = 0;
    lapack::dpotrf_("L", &n, Chol.data(), &n, &info_chol, 1);
    if (info_chol < 0)
      throw CareError(std::string(fn) +
                      " fails: LAPACK dpotrf returned info = " + std::to_string(info_chol));
    if (info_chol > 0)
      throw std::invalid_argument(std::string(fn) +
                                  " fails: Q must be positive semi-definite, got smallest "
                                  "eigenvalue " +
                                  format_number(smallest_eigenvalue(Q)) +
                                  " (below -delta = -100 n eps ||Q||_1 = " + format_number(-delta) +
                                  ")");
    Q_input = Q_in;
    q_norm = Q.norm();
    q_validated = true;
  }

  void validate_r(const ConstRef& R_in) {
    r_validated = false;
    check_symmetric(fn, "R", R_in);
    R = 0.5 * (R_in + R_in.transpose());
    L = R;
    int info_chol = 0;
    lapack::dpotrf_("L", &m, L.data(), &m, &info_chol, 1);
    if (info_chol < 0)
      throw CareError(std::string(fn) +
                      " fails: LAPACK dpotrf returned info = " + std::to_string(info_chol));
    if (info_chol > 0)
      throw std::invalid_argument(std::string(fn) +
                                  " fails: R must be positive definite, got smallest "
                                  "eigenvalue " +
                                  format_number(smallest_eigenvalue(R)));
    L.triangularView<Eigen::StrictlyUpper>().setZero();
    R_input = R_in;
    r_validated = true;
  }

  // --- Residual, gain ------------------------------------------------------------------------
  // W = X Bhat, P = X A, XGX = W W^T, Res = P + P^T - XGX + Q; returns the relative residual.
  double evaluate() {
    W.noalias() = X * Bhat;
    P.noalias() = X * A;
    XGX.noalias() = W * W.transpose();
    double res2 = 0.0, p2 = 0.0, g2 = 0.0;
    for (int j = 0; j < n; ++j) {
      for (int i = j; i < n; ++i) {
        const double r = P(i, j) + P(j, i) - XGX(i, j) + Q(i, j);
        Res(i, j) = r;
        Res(j, i) = r;
        XGX(j, i) = XGX(i, j);
        const double weight = (i == j) ? 1.0 : 2.0;
        res2 += weight * r * r;
        g2 += weight * XGX(i, j) * XGX(i, j);
        p2 += P(i, j) * P(i, j) + (i == j ? 0.0 : P(j, i) * P(j, i));
      }
    }
    const double scale = q_norm + 2.0 * std::sqrt(p2) + std::sqrt(g2);
    const double residual = std::sqrt(res2);
    return scale > 0.0 ? residual / scale : (residual > 0.0 ? 1.0 : 0.0);
  }

  // K = R^-1 B^T X = L^-T W^T: K^T L = W column by column from the last,
  // K^T_j = (W_j - sum_{k>j} K^T_k l_kj) / l_jj.
  void compute_gain() {
    for (int j = m - 1; j >= 0; --j) {
      Kt.col(j) = W.col(j);
      for (int k = j + 1; k < m; ++k) Kt.col(j) -= L(k, j) * Kt.col(k);
      Kt.col(j) /= L(j, j);
    }
    K = Kt.transpose();
  }

  // --- Schur method ------------------------------------------------------------------------
  // Symplectic diagonal balancing: T = diag(D, D^-1), D = diag(d), d_i powers of 2 (exact), so
  // that T^-1 H T = [[D^-1 A D, -D^-1 G D^-1], [-D Q D, -(D^-1 A D)^T]] is again Hamiltonian
  // (the CARE of the state x = D z, whose solution is D X D). Starts from the scalar d that
  // equalises ||Q|| and ||G||, then coordinate descent on each d_i minimising the sum of
  // |entries| of the off-diagonal part of the balanced H (LAPACK dgebal's rule, with the
  // squared factors of the diagonals of Q and G counted exactly).
  void balance() {
    d.setOnes();
    const double q1 = norm1(Qb), g1 = norm1(Gb);
    if (q1 > 0.0 && g1 > 0.0) {
      const double s = std::exp2(std::round(std::log2(g1 / q1) / 4.0));
      Qb *= s * s;
      Gb /= s * s;
      d.setConstant(s);
    }
    constexpr int kMaxSweeps = 40;
    constexpr int kMaxExponentStep = 64;
    for (int sweep = 0; sweep < kMaxSweeps; ++sweep) {
      bool changed = false;
      for (int i = 0; i < n; ++i) {
        double a_col = 0.0, a_row = 0.0, q_off = 0.0, g_off = 0.0;
        for (int j = 0; j < n; ++j) {
          if (j == i) continue;
          a_col += std::abs(Ab(j, i));
          a_row += std::abs(Ab(i, j));
          q_off += std::abs(Qb(j, i));
          g_off += std::abs(Gb(j, i));
        }
        const double q_diag = std::abs(Qb(i, i)), g_diag = std::abs(Gb(i, i));
        // Off-diagonal mass of the balanced H that depends on d_i, if d_i is multiplied by f.
        auto mass = [&](double f) {
          return 2.0 * (a_col + q_off) * f + q_diag * f * f + 2.0 * (a_row + g_off) / f +
                 g_diag / (f * f);
        };
        // As in dgebal: an index with nothing on one side has no balancing scale (the mass
        // would be minimised by an infinite d_i, decoupling the index instead of balancing it).
        if (a_col + q_off + q_diag == 0.0 || a_row + g_off + g_diag == 0.0) continue;
        const double base = mass(1.0);
        double f = 1.0, best = base;
        for (int step = 0; step < kMaxExponentStep; ++step) {
          const double trial = mass(2.0 * f);
          if (!(trial < best)) break;
          f *= 2.0;
          best = trial;
        }
        if (f == 1.0) {
          for (int step = 0; step < kMaxExponentStep; ++step) {
            const double trial = mass(0.5 * f);
            if (!(trial < best)) break;
            f *= 0.5;
            best = trial;
          }
        }
        if (f == 1.0 || best >= 0.95 * base) continue;
        changed = true;
        d(i) *= f;
        Ab.row(i) /= f;
        Ab.col(i) *= f;
        Qb.row(i) *= f;
        Qb.col(i) *= f;
        Gb.row(i) /= f;
        Gb.col(i) /= f;
      }
      if (!changed) break;
    }
  }

  void throw_no_solution(const std::string& reason) const {
    throw CareError(std::string(fn) + " fails: no stabilising solution: " + reason);
  }

  void schur_solve() {
    const int n2 = 2 * n;
    info.schur_method = true;
    // G = Bhat Bhat^T (exactly symmetric).
    G.noalias() = Bhat * Bhat.transpose();
    mirror_lower(G);  // exactly symmetric
    Ab = A;
    Qb = Q;
    Gb = G;
    if (options.balance) {
      balance();
    } else {
      d.setOnes();
    }
    H.topLeftCorner(n, n) = Ab;
    H.topRightCorner(n, n) = -Gb;
    H.bottomLeftCorner(n, n) = -Qb;
    H.bottomRightCorner(n, n) = -Ab.transpose();
    const double h_norm = norm1(H);

    // Ordered real Schur form H U = U T (T in H): the QR algorithm (RealSchurForm), then
    // LAPACK's reordering dtrsen moves the stable eigenvalues first (docs/care.md: measured
    // faster than LAPACK's dgees at this size).
    if (!hamiltonian_schur.compute(H, true))
      throw CareError(std::string(fn) +
                      " fails: the QR algorithm did not converge on the Hamiltonian");
    H = hamiltonian_schur.matrix_t();
    U = hamiltonian_schur.matrix_u();
    wr2 = hamiltonian_schur.eigenvalues_real();
    wi2 = hamiltonian_schur.eigenvalues_imag();
    for (int i = 0; i < n2; ++i) select2[i] = wr2(i) < 0.0 ? 1 : 0;
    int sdim = 0, info_lapack = 0;
    {
      double s_cond = 0.0, sep = 0.0;
      const int lwork = n2, liwork = 1;
      lapack::dtrsen_("N", "V", select2.data(), &n2, H.data(), &n2, U.data(), &n2, wr2.data(),
                      wi2.data(), &sdim, &s_cond, &sep, work2.data(), &lwork, iwork.data(), &liwork,
                      &info_lapack, 1, 1);
    }
    if (info_lapack < 0)
      throw CareError(std::string(fn) + " fails: LAPACK dtrsen rejected argument " +
                      std::to_string(-info_lapack));
    if (info_lapack == 1)
      throw_no_solution(
          "the stable Hamiltonian eigenvalues could not be ordered first (LAPACK dtrsen info = "
          "1: eigenvalues too close to each other or to the imaginary axis)");
    for (int i = 0; i < n2; ++i)
      if ((wr2(i) < 0.0) != (i < sdim))
        throw_no_solution(
            "reordering the Schur form moved eigenvalues across the imaginary axis: Hamiltonian "
            "eigenvalues too close to the imaginary axis");

    // Eigenvalues on or within rounding distance of the imaginary axis.
    double gap = std::numeric_limits<double>::infinity();
    int closest = 0;
    for (int i = 0; i < n2; ++i) {
      if (std::abs(wr2(i)) < gap) {
        gap = std::abs(wr2(i));
        closest = i;
      }
    }
    const double axis_tolerance = 100.0 * n2 * kEps * h_norm;
    info.hamiltonian_gap = h_norm > 0.0 ? gap / h_norm : 0.0;
    if (gap <= axis_tolerance) {
      throw_no_solution(
          "the Hamiltonian has the eigenvalue " + format_number(wr2(closest)) +
          (wi2(closest) >= 0.0 ? " + " : " - ") + format_number(std::abs(wi2(closest))) +
          "i on or near the imaginary axis (|Re| <= 100 (2n) eps ||H||_1 = " +
          format_number(axis_tolerance) +
          "): (A, B) has an uncontrollable mode or (Q, A) an unobservable mode on the "
          "imaginary axis");
    }
    if (sdim != n)
      throw_no_solution("the Hamiltonian has " + std::to_string(sdim) +
                        " stable eigenvalues, "
                        "expected n = " +
                        std::to_string(n));
    double abscissa = -std::numeric_limits<double>::infinity();
    for (int i = 0; i < n; ++i) abscissa = std::max(abscissa, wr2(i));
    info.closed_loop_abscissa = abscissa;

    // X = U21 U11^-1: solve U11^T Y = U21^T, so that Y = X^T.
    LU = U.topLeftCorner(n, n);
    const double u11_norm = norm1(LU);
    lapack::dgetrf_(&n, &n, LU.data(), &n, ipiv.data(), &info_lapack);
    if (info_lapack < 0)
      throw CareError(std::string(fn) +
                      " fails: LAPACK dgetrf returned info = " + std::to_string(info_lapack));
    double rcond = 0.0;
    if (info_lapack == 0) {
      lapack::dgecon_("1", &n, LU.data(), &n, &u11_norm, &rcond, work_con.data(), iwork.data(),
                      &info_lapack, 1);
      if (info_lapack != 0)
        throw CareError(std::string(fn) +
                        " fails: LAPACK dgecon returned info = " + std::to_string(info_lapack));
    }
    info.u11_rcond = rcond;
    if (!(rcond > n * kEps))
      throw_no_solution("U11 is singular (reciprocal condition number " + format_number(rcond) +
                        " <= n eps): (A, B) is not stabilisable");
    Y = U.bottomLeftCorner(n, n).transpose();
    lapack::dgetrs_("T", &n, &n, LU.data(), &n, ipiv.data(), Y.data(), &n, &info_lapack, 1);
    if (info_lapack != 0)
      throw CareError(std::string(fn) +
                      " fails: LAPACK dgetrs returned info = " + std::to_string(info_lapack));
    const double y_norm = norm1(Y);
    info.asymmetry = y_norm > 0.0 ? asymmetry_norm1(Y) / y_norm : 0.0;
    // A pair of eigenvalues on the axis in a Jordan block (an uncontrollable but observable, or
    // unobservable but controllable, mode on the axis) is split by rounding to +-O(sqrt(eps)),
    // passing the test above; the subspace computed then is far from Lagrangian.
    const double sqrt_eps = std::sqrt(kEps);
    if (gap <= sqrt_eps * h_norm && info.asymmetry > sqrt_eps) {
      throw_no_solution(
          "the Hamiltonian has the eigenvalue " + format_number(wr2(closest)) +
          (wi2(closest) >= 0.0 ? " + " : " - ") + format_number(std::abs(wi2(closest))) +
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
        const double x = 0.5 * (Y(i, j) + Y(j, i)) / (d(i) * d(j));
        X(i, j) = x;
        X(j, i) = x;
      }
    }
    info.relative_residual = evaluate();
    schur_reference = false;
    info.balance_spread = d.maxCoeff() / d.minCoeff();
    refine(info.balance_spread >= kSpreadForRefinement);
    compute_gain();
    has_solution = true;
  }

  // Newton refinement of a Schur solution whose residual is above the tolerance (rounding in
  // an ill-conditioned Schur form): up to max_refinements corrections, each kept only if it
  // lowers the residual.
  // `badly_scaled`: the balancing spread the coordinates by kSpreadForRefinement or more;
  // rounding in the balanced coordinates then shows in the small entries of X more than in
  // the residual, and one correction in the original coordinates is applied regardless of
  // the residual (kept unless it raises the residual above max(2 x, tolerance)).
  void refine(bool badly_scaled) {
    for (int k = 0; k < options.max_refinements &&
                    (info.relative_residual > options.tolerance || (badly_scaled && k == 0));
         ++k) {
      if (!factorize_closed_loop()) break;
      X_previous = X;
      const bool solved = newton_correction();
      const double residual = solved ? evaluate() : kNaN;
      const double accept = (badly_scaled && k == 0)
                                ? std::max(2.0 * info.relative_residual, options.tolerance)
                                : info.relative_residual;
      if (!(residual < accept)) {
        X = X_previous;
        evaluate();
        break;
      }
      info.relative_residual = residual;
      ++info.refinements;
    }
  }

  // --- Newton-Kleinman -----------------------------------------------------------------------
  // Schur form of the closed loop Acl = A - G X = A - Bhat W^T into T, Z; false when Acl is not
  // Hurwitz.
  bool factorize_closed_loop() {
    Tmp = A;
    Tmp.noalias() -= Bhat * W.transpose();
    if (!closed_loop_schur.compute(Tmp, true))
      throw CareError(std::string(fn) +
                      " fails: the QR algorithm did not converge on the closed-loop matrix");
    T = closed_loop_schur.matrix_t();
    Z = closed_loop_schur.matrix_u();
    ++info.closed_loop_factorizations;
    schur_reference = true;
    return closed_loop_schur.eigenvalues_real().maxCoeff() < 0.0;
  }

  // Lyapunov certificate of A - G X Hurwitz: X > 0 and -(Acl^T X + X Acl) = 2 XGX - P - P^T > 0
  // (with a margin for the rounding in forming it). Uses the current W, P, XGX.
  bool certify_stabilising() {
    Chol = X;
    if (!cholesky_lower_in_place(Chol)) return false;
    double scale = 0.0;
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        Chol(i, j) = 2.0 * XGX(i, j) - P(i, j) - P(j, i);
        scale = std::max(scale, std::abs(P(i, j)) + XGX(i, j));
      }
    Chol.diagonal().array() -= 100.0 * n * kEps * scale;
    return cholesky_lower_in_place(Chol);
  }

  // max Re eig(A - G X) for the current X (uses W), in the Newton workspace.
  double closed_loop_abscissa() {
    Tmp = A;
    Tmp.noalias() -= Bhat * W.transpose();
    // T, Z (a lagged Schur form) stay valid: the factorisation is computed into its own storage.
    if (!closed_loop_schur.compute(Tmp, false))
      throw CareError(std::string(fn) +
                      " fails: the QR algorithm did not converge on the closed-loop matrix");
    return closed_loop_schur.eigenvalues_real().maxCoeff();
  }

  // One correction: solve Acl^T D + D Acl = -Res with Acl = Z T Z^T, then X += D.
  // Returns false when the Lyapunov equation is (nearly) singular.
  bool newton_correction() {
    // C = -Z^T Res Z.
    Tmp.noalias() = Z.transpose() * Res;
    C.noalias() = -Tmp * Z;
    // T^T Y + Y T = C (Bartels-Stewart in Schur coordinates; LAPACK's dtrsyl solves the same
    // equation as a general Sylvester one, about 4x slower at n = 24).
    if (!solve_schur_lyapunov(T, C)) return false;
    // Delta = Z Y Z^T, added symmetrised.
    Tmp.noalias() = Z * C;
    C.noalias() = Tmp * Z.transpose();
    for (int j = 0; j < n; ++j)
      for (int i = j; i < n; ++i) {
        const double x = X(i, j) + 0.5 * (C(i, j) + C(j, i));
        X(i, j) = x;
        X(j, i) = x;
      }
    return C.allFinite();
  }

  // X = the polynomial predictor through the last solutions of the sequence.
  void predict() {
    if (history_depth >= 3) {  // quadratic through the last three
      X = 3.0 * (X_last - X_before_last) + X_third_last;
    } else {
      X = 2.0 * X_last - X_before_last;
    }
  }

  // Warm solve from X (already set, symmetric), or from the predictor through the last
  // solutions when it is better. Returns the fallback reason (none: converged).
  CareFallback newton_solve(bool use_predictor) {
    info.warm_start = true;
    double residual = 0.0;
    if (use_predictor) {
      // Polynomial predictor along a smooth sequence (residual O(h^3) for the quadratic one,
      // O(h) for the previous solution). Kept when its residual is below sqrt(tolerance)
      // (then far below that of X_k on any smooth sequence, which is not evaluated), otherwise
      // only if it is the smaller of the two.
      X_previous = X;
      predict();
      const double predicted = evaluate();
      info.predicted = true;
      residual = predicted;
      if (!(predicted <= std::sqrt(options.tolerance))) {
        X = X_previous;
        residual = evaluate();
        if (predicted < residual) {
          predict();
          residual = evaluate();
        } else {
          info.predicted = false;
        }
      }
    } else {
      residual = evaluate();
    }
    info.relative_residual = residual;
    info.initial_residual = residual;
    if (residual <= options.tolerance && certify_stabilising()) {
      info.lyapunov_certified = true;
      return CareFallback::none;
    }
    bool refresh = !(options.reuse_schur && schur_reference);
    while (info.iterations < options.max_iterations) {
      if (!options.reuse_schur) refresh = true;
      const bool lagged = !refresh;
      if (refresh) {
        const bool hurwitz = factorize_closed_loop();
        if (!hurwitz) {
          // Newton needs a stabilising iterate; a lagged correction may have left one that is
          // not: retreat to the last good iterate is pointless, let the Schur method decide.
          return CareFallback::not_stabilising;
        }
        refresh = false;
      }
      X_previous = X;
      if (!newton_correction()) {
        X = X_previous;
        if (lagged) {
          residual = evaluate();
          refresh = true;
          continue;
        }
        return CareFallback::lyapunov_failed;
      }
      ++info.iterations;
      const double previous = residual;
      residual = evaluate();
      info.relative_residual = residual;
      if (residual <= options.tolerance) {
        if (certify_stabilising()) {
          info.lyapunov_certified = true;
          return CareFallback::none;
        }
        const double abscissa = closed_loop_abscissa();
        if (abscissa < 0.0) {
          info.closed_loop_abscissa = abscissa;
          return CareFallback::none;
        }
        return CareFallback::not_stabilising;
      }
      if (lagged) {
        if (!(residual < previous)) {  // the lagged correction did not help: undo it
          X = X_previous;
          residual = evaluate();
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
    return CareFallback::not_converged;
  }

  void reset_info() {
    info = CareInfo{};
    info.closed_loop_abscissa = kNaN;
    info.hamiltonian_gap = kNaN;
    info.u11_rcond = kNaN;
    info.asymmetry = kNaN;
    info.initial_residual = kNaN;
    info.balance_spread = kNaN;
  }

  void run_cold() {
    reset_info();
    has_solution = false;
    has_history = false;
    schur_solve();
  }

  // Warm solve from X; `sequence`: X is the previous solution of this solver (enables the
  // predictor and records the history), otherwise a start given by the caller.
  void run_warm(bool sequence) {
    reset_info();
    has_solution = false;
    if (!has_history) history_depth = 0;
    if (sequence) {
      if (history_depth >= 2) X_third_last = X_before_last;
      if (history_depth >= 1) X_before_last = X_last;
      X_last = X;
      history_depth = std::min(history_depth + 1, 3);
      has_history = false;  // set again below on success
    }
    const bool predictor = sequence && options.extrapolate && history_depth >= 2;
    const CareFallback reason = newton_solve(predictor);
    if (reason == CareFallback::none) {
      compute_gain();
      has_solution = true;
      has_history = sequence;
      return;
    }
    const int iterations = info.iterations;
    const int factorizations = info.closed_loop_factorizations;
    const double initial = info.initial_residual;
    const bool predicted = info.predicted;
    reset_info();
    info.initial_residual = initial;
    info.predicted = predicted;
    info.warm_start = true;
    info.iterations = iterations;
    info.closed_loop_factorizations = factorizations;
    info.fallback = true;
    info.fallback_reason = reason;
    schur_solve();
    has_history = sequence;
  }
};

// ---------------------------------------------------------------------------------------------
CareSolver::CareSolver(const CareOptions& options) : ws_(std::make_unique<Workspace>(options)) {}

CareSolver::CareSolver(int num_states, int num_inputs, const CareOptions& options)
    : ws_(std::make_unique<Workspace>(options)) {
  if (num_states < 1 || num_inputs < 1)
    throw std::invalid_argument("CareSolver fails: num_states and num_inputs must be >= 1, got " +
                                std::to_string(num_states) + " and " + std::to_string(num_inputs));
  ws_->resize(num_states, num_inputs);
}

CareSolver::CareSolver(const CareSolver& other) : ws_(std::make_unique<Workspace>(*other.ws_)) {}

CareSolver& CareSolver::operator=(const CareSolver& other) {
  if (this != &other) ws_ = std::make_unique<Workspace>(*other.ws_);
  return *this;
}

CareSolver::CareSolver(CareSolver&&) noexcept = default;
CareSolver& CareSolver::operator=(CareSolver&&) noexcept = default;
CareSolver::~CareSolver() = default;

const Eigen::MatrixXd& CareSolver::solve(const ConstRef& A, const ConstRef& B, const ConstRef& Q,
                                         const ConstRef& R) {
  Workspace& w = *ws_;
  w.fn = "CareSolver::solve";
  const bool warm = w.has_solution && A.rows() == w.n && B.cols() == w.m;
  w.prepare(A, B, Q, R);
  if (warm) {
    w.run_warm(true);  // X still holds the previous solution
  } else {
    w.run_cold();
  }
  return w.X;
}

const Eigen::MatrixXd& CareSolver::solve(const ConstRef& A, const ConstRef& B, const ConstRef& Q,
                                         const ConstRef& R, const ConstRef& X0) {
  Workspace& w = *ws_;
  w.fn = "CareSolver::solve";
  w.prepare(A, B, Q, R);
  if (X0.rows() != w.n || X0.cols() != w.n)
    throw std::invalid_argument("CareSolver::solve fails: X0 must be " + std::to_string(w.n) + "x" +
                                std::to_string(w.n) + " (as A), got " + shape(X0));
  check_finite(w.fn, "X0", X0);
  for (int j = 0; j < w.n; ++j)
    for (int i = j; i < w.n; ++i) {
      const double x = 0.5 * (X0(i, j) + X0(j, i));
      w.X(i, j) = x;
      w.X(j, i) = x;
    }
  w.has_history = false;
  w.run_warm(false);
  return w.X;
}

const Eigen::MatrixXd& CareSolver::solve_cold(const ConstRef& A, const ConstRef& B,
                                              const ConstRef& Q, const ConstRef& R) {
  Workspace& w = *ws_;
  w.fn = "CareSolver::solve_cold";
  w.prepare(A, B, Q, R);
  w.run_cold();
  return w.X;
}

const Eigen::MatrixXd& CareSolver::solution() const {
  static const Eigen::MatrixXd empty;
  return ws_->has_solution ? ws_->X : empty;
}

const Eigen::MatrixXd& CareSolver::gain() const {
  static const Eigen::MatrixXd empty;
  return ws_->has_solution ? ws_->K : empty;
}

const CareInfo& CareSolver::info() const { return ws_->info; }

bool CareSolver::has_solution() const { return ws_->has_solution; }

double CareSolver::closed_loop_abscissa() {
  if (!ws_->has_solution)
    throw std::logic_error("CareSolver::closed_loop_abscissa fails: no solution yet");
  ws_->fn = "CareSolver::closed_loop_abscissa";
  return ws_->closed_loop_abscissa();
}

void CareSolver::reset() {
  ws_->has_solution = false;
  ws_->has_history = false;
  ws_->schur_reference = false;
}

const CareOptions& CareSolver::options() const { return ws_->options; }

void CareSolver::set_options(const CareOptions& options) {
  Workspace::check_options(options);
  ws_->options = options;
}

Eigen::MatrixXd solve_care(const ConstRef& A, const ConstRef& B, const ConstRef& Q,
                           const ConstRef& R, CareInfo* info, const CareOptions& options) {
  CareSolver solver(options);
  solver.ws_->fn = "solve_care";
  solver.ws_->prepare(A, B, Q, R);
  solver.ws_->run_cold();
  if (info != nullptr) *info = solver.ws_->info;
  return std::move(solver.ws_->X);
}

}  // namespace cablerobot::solvers
