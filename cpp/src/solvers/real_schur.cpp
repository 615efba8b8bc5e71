// Francis double-shift QR algorithm for the real Schur form (see real_schur.hpp).
// References: Golub & Van Loan, Matrix Computations (4th ed.), Algorithms 7.5.1-7.5.2;
// LAPACK's dlahqr for the deflation criterion (Ahues & Tisseur) and the exceptional shifts.
#include "cablerobot/solvers/real_schur.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "lapack.hpp"

namespace cablerobot {

namespace {

using Eigen::Index;

constexpr double kUlp = std::numeric_limits<double>::epsilon();
constexpr double kSafeMin = std::numeric_limits<double>::min();

// Householder reflector (I - tau [1; v] [1; v]^T) [alpha; x] = [beta; 0] for x of length
// `len` (1 or 2); on return alpha = beta, x = v. LAPACK's dlarfg without the rescaling loop
// (entries here are far from under/overflow: the matrices are balanced or moderate).
double make_reflector(int len, double& alpha, double* x) {
  const double x1 = len == 2 ? x[1] : 0.0;
  if (x[0] == 0.0 && x1 == 0.0) return 0.0;
  // sqrt(alpha^2 + |x|^2) scaled by the largest entry (std::hypot is several times slower).
  const double scale = std::max({std::abs(alpha), std::abs(x[0]), std::abs(x1)});
  const double a = alpha / scale, b = x[0] / scale, c = x1 / scale;
  const double beta = -std::copysign(scale * std::sqrt(a * a + b * b + c * c), alpha);
  const double tau = (beta - alpha) / beta;
  const double inverse = 1.0 / (alpha - beta);
  x[0] *= inverse;
  if (len == 2) x[1] *= inverse;
  alpha = beta;
  return tau;
}

}  // namespace

RealSchurForm::RealSchurForm(int size) {
  if (size < 0)
    throw std::invalid_argument("RealSchurForm fails: size must be >= 0, got " +
                                std::to_string(size));
  resize(size);
}

void RealSchurForm::resize(Index size) {
  if (t_.rows() == size && t_.cols() == size) return;
  t_.resize(size, size);
  u_.resize(size, size);
  wr_.resize(size);
  wi_.resize(size);
  work_.resize(size);
  tau_.resize(size);
  row_.resize(size);
}

bool RealSchurForm::compute(const Eigen::Ref<const Eigen::MatrixXd>& A, bool compute_u) {
  if (A.rows() != A.cols())
    throw std::invalid_argument("RealSchurForm::compute fails: A must be square, got " +
                                std::to_string(A.rows()) + "x" + std::to_string(A.cols()));
  const Index n = A.rows();
  resize(n);
  if (n == 0) return true;
  if (n == 1) {
    t_ = A;
    u_.setOnes();
    wr_(0) = A(0, 0);
    wi_(0) = 0.0;
    return true;
  }
  t_ = A;
  reduce_to_hessenberg(compute_u);
  return francis_qr(compute_u);
}

// Householder reduction T <- P^T T P to upper Hessenberg form (Golub & Van Loan, Alg. 7.4.2),
// P = P_0 ... P_{n-3}, P_k = I - tau_k v_k v_k^T acting on rows/columns k+1..n-1; U = P,
// accumulated backwards (4/3 n^3 flops). Every inner loop runs down a contiguous column.
void RealSchurForm::reduce_to_hessenberg(bool compute_u) {
  const Index n = t_.rows();
  double* w = work_.data();
  for (Index k = 0; k + 2 < n; ++k) {
    const Index len = n - k - 1;  // rows k+1..n-1
    double* v = &t_(k + 1, k);    // the reflector is stored where it creates zeros
    // Reflector for x = T(k+1:n, k): beta e_1 = (I - tau v v^T) x with v(0) = 1.
    double scale = 0.0;
    for (Index i = 0; i < len; ++i) scale = std::max(scale, std::abs(v[i]));
    double tau = 0.0;
    if (scale > 0.0) {
      double tail = 0.0;
      for (Index i = 1; i < len; ++i) tail += (v[i] / scale) * (v[i] / scale);
      if (tail > 0.0) {
        const double alpha = v[0];
        const double a = alpha / scale;
        const double beta = -std::copysign(scale * std::sqrt(a * a + tail), alpha);
        tau = (beta - alpha) / beta;
        const double inverse = 1.0 / (alpha - beta);
        for (Index i = 1; i < len; ++i) v[i] *= inverse;
        v[0] = beta;
      }
    }
    tau_(k) = tau;
    if (tau == 0.0) continue;
    const double beta = v[0];
    v[0] = 1.0;
    // Left: T(k+1:n, k+1:n) -= tau v (v^T T(k+1:n, k+1:n)); right: T(0:n, k+1:n) -=
    // tau (T(0:n, k+1:n) v) v^T; each a matrix-vector product and a rank-1 update by Eigen
    // (measured 4 % faster for the whole Schur form at n = 48 than column-by-column loops).
    {
      const Eigen::Map<const Eigen::VectorXd> vm(v, len);
      Eigen::Map<Eigen::VectorXd> wm(w, n);
      auto Tl = t_.block(k + 1, k + 1, len, n - k - 1);
      wm.head(n - k - 1).noalias() = Tl.transpose() * vm;
      Tl.noalias() -= (tau * vm) * wm.head(n - k - 1).transpose();
      auto Tr = t_.block(0, k + 1, n, len);
      wm.noalias() = Tr * vm;
      Tr.noalias() -= (tau * wm) * vm.transpose();
    }
    v[0] = beta;
  }
  if (compute_u) {
    u_.setIdentity();
    for (Index k = n - 3; k >= 0; --k) {  // U = P_0 (P_1 (... P_{n-3}))
      const double tau = tau_(k);
      if (tau == 0.0) continue;
      const Index len = n - k - 1;
      work_(0) = 1.0;
      for (Index i = 1; i < len; ++i) work_(i) = t_(k + 1 + i, k);
      const Eigen::Map<const Eigen::VectorXd> v_map(w, len);
      auto Ub = u_.block(k + 1, k + 1, len, n - k - 1);
      row_.head(n - k - 1).noalias() = Ub.transpose() * v_map;
      Ub.noalias() -= (tau * v_map) * row_.head(n - k - 1).transpose();
    }
  }
  for (Index j = 0; j + 2 < n; ++j)
    for (Index i = j + 2; i < n; ++i) t_(i, j) = 0.0;
}

// Rotation [cs, sn; -sn, cs] of rows/columns k, k+1 of T outside the 2x2 block at k (and of
// columns k, k+1 of U), as after dlanv2 in dlahqr.
void RealSchurForm::apply_rotation(Index k, double cs, double sn, bool compute_u) {
  // (x, y) <- (cs x + sn y, cs y - sn x) for `count` pairs `stride` apart.
  auto rotate = [cs, sn](double* x, double* y, Index count, Index stride) {
    for (Index i = 0; i < count; ++i) {
      const double xi = x[i * stride], yi = y[i * stride];
      x[i * stride] = cs * xi + sn * yi;
      y[i * stride] = cs * yi - sn * xi;
    }
  };
  const Index n = t_.rows();
  if (k + 2 < n) rotate(&t_(k, k + 2), &t_(k + 1, k + 2), n - k - 2, t_.outerStride());
  rotate(&t_(0, k), &t_(0, k + 1), k, 1);
  if (compute_u) rotate(&u_(0, k), &u_(0, k + 1), n, 1);
}

bool RealSchurForm::francis_qr(bool compute_u) {
  Eigen::MatrixXd& H = t_;
  const Index n = H.rows();
  const double small_number = kSafeMin * (static_cast<double>(n) / kUlp);
  const Index max_iterations = 30 * std::max<Index>(10, n);
  constexpr Index kExceptionalEvery = 10;  // dlahqr's KEXSH
  Index since_deflation = 0;

  // Eigenvalues found so far occupy rows i+1..n-1; the active block is rows l..i.
  Index i = n - 1;
  while (i >= 0) {
    Index l = 0;
    bool converged = false;
    for (Index iteration = 0; iteration <= max_iterations; ++iteration) {
      // Deflation: look for a negligible subdiagonal entry H(k, k-1), k = i..l+1.
      Index k = i;
      for (; k > l; --k) {
        const double sub = std::abs(H(k, k - 1));
        if (sub <= small_number) break;
        double test = std::abs(H(k - 1, k - 1)) + std::abs(H(k, k));
        if (test == 0.0) {
          if (k - 2 >= l) test += std::abs(H(k - 1, k - 2));
          if (k + 1 <= n - 1) test += std::abs(H(k + 1, k));
        }
        if (sub <= kUlp * test) {  // Ahues & Tisseur's more careful test
          const double ab = std::max(sub, std::abs(H(k - 1, k)));
          const double ba = std::min(sub, std::abs(H(k - 1, k)));
          const double diff = std::abs(H(k - 1, k - 1) - H(k, k));
          const double aa = std::max(std::abs(H(k, k)), diff);
          const double bb = std::min(std::abs(H(k, k)), diff);
          const double s = aa + ab;
          if (ba * (ab / s) <= std::max(small_number, kUlp * (bb * (aa / s)))) break;
        }
      }
      l = k;
      if (l > 0) H(l, l - 1) = 0.0;
      if (l >= i - 1) {  // one or two eigenvalues split off
        converged = true;
        break;
      }
      ++since_deflation;

      // Shifts: the eigenvalues of the trailing 2x2 block, or an exceptional pair.
      double h11, h12, h21, h22;
      if (since_deflation % (2 * kExceptionalEvery) == 0) {
        const double s = std::abs(H(i, i - 1)) + std::abs(H(i - 1, i - 2));
        h11 = 0.75 * s + H(i, i);
        h12 = -0.4375 * s;
        h21 = s;
        h22 = h11;
      } else if (since_deflation % kExceptionalEvery == 0) {
        const double s = std::abs(H(l + 1, l)) + std::abs(H(l + 2, l + 1));
        h11 = 0.75 * s + H(l, l);
        h12 = -0.4375 * s;
        h21 = s;
        h22 = h11;
      } else {
        h11 = H(i - 1, i - 1);
        h21 = H(i, i - 1);
        h12 = H(i - 1, i);
        h22 = H(i, i);
      }
      double rt1r, rt1i, rt2r, rt2i;
      {
        const double s = std::abs(h11) + std::abs(h12) + std::abs(h21) + std::abs(h22);
        if (s == 0.0) {
          rt1r = rt1i = rt2r = rt2i = 0.0;
        } else {
          h11 /= s;
          h21 /= s;
          h12 /= s;
          h22 /= s;
          const double tr = 0.5 * (h11 + h22);
          const double det = (h11 - tr) * (h22 - tr) - h12 * h21;
          const double rtdisc = std::sqrt(std::abs(det));
          if (det >= 0.0) {  // complex conjugate shifts
            rt1r = tr * s;
            rt2r = rt1r;
            rt1i = rtdisc * s;
            rt2i = -rt1i;
          } else {  // real shifts: use the one closer to h22 twice
            rt1r = tr + rtdisc;
            rt2r = tr - rtdisc;
            rt1r = (std::abs(rt1r - h22) <= std::abs(rt2r - h22)) ? rt1r * s : rt2r * s;
            rt2r = rt1r;
            rt1i = rt2i = 0.0;
          }
        }
      }

      // Start of the bulge: the lowest m with two consecutive small subdiagonal entries, and
      // v = first column of (H - rt1) (H - rt2) at rows m..m+2 (scaled).
      double v[3];
      Index m = i - 2;
      for (; m >= l; --m) {
        double h21s = H(m + 1, m);
        double s = std::abs(H(m, m) - rt2r) + std::abs(rt2i) + std::abs(h21s);
        h21s /= s;
        v[0] = h21s * H(m, m + 1) + (H(m, m) - rt1r) * ((H(m, m) - rt2r) / s) - rt1i * (rt2i / s);
        v[1] = h21s * (H(m, m) + H(m + 1, m + 1) - rt1r - rt2r);
        v[2] = h21s * H(m + 2, m + 1);
        s = std::abs(v[0]) + std::abs(v[1]) + std::abs(v[2]);
        v[0] /= s;
        v[1] /= s;
        v[2] /= s;
        if (m == l) break;
        const double h00 = std::abs(H(m, m - 1)) * (std::abs(v[1]) + std::abs(v[2]));
        const double h01 = std::abs(v[0]) * (std::abs(H(m - 1, m - 1)) + std::abs(H(m, m)) +
                                             std::abs(H(m + 1, m + 1)));
        if (h00 <= kUlp * h01) break;
      }

      // Double-shift QR sweep: chase the bulge from row m down to row i.
      for (Index kk = m; kk <= i - 1; ++kk) {
        const int nr = static_cast<int>(std::min<Index>(3, i - kk + 1));
        if (kk > m) {
          v[0] = H(kk, kk - 1);
          v[1] = H(kk + 1, kk - 1);
          if (nr == 3) v[2] = H(kk + 2, kk - 1);
        }
        const double t1 = make_reflector(nr - 1, v[0], v + 1);
        if (kk > m) {
          H(kk, kk - 1) = v[0];
          H(kk + 1, kk - 1) = 0.0;
          if (kk < i - 1) H(kk + 2, kk - 1) = 0.0;
        } else if (m > l) {
          // dlahqr: instead of H(k, k-1) = -H(k, k-1), robust when v(2), v(3) underflow.
          H(kk, kk - 1) *= (1.0 - t1);
        }
        const double v2 = v[1], t2 = t1 * v2;
        if (nr == 3) {
          const double v3 = v[2], t3 = t1 * v3;
          for (Index j = kk; j < n; ++j) {  // rows kk..kk+2 (left multiplication)
            const double sum = H(kk, j) + v2 * H(kk + 1, j) + v3 * H(kk + 2, j);
            H(kk, j) -= sum * t1;
            H(kk + 1, j) -= sum * t2;
            H(kk + 2, j) -= sum * t3;
          }
          const Index rows = std::min(kk + 3, i) + 1;
          double* c0 = &H(0, kk);
          double* c1 = &H(0, kk + 1);
          double* c2 = &H(0, kk + 2);
          for (Index r = 0; r < rows; ++r) {  // columns kk..kk+2 (right multiplication)
            const double sum = c0[r] + v2 * c1[r] + v3 * c2[r];
            c0[r] -= sum * t1;
            c1[r] -= sum * t2;
            c2[r] -= sum * t3;
          }
          if (compute_u) {
            double* u0 = &u_(0, kk);
            double* u1 = &u_(0, kk + 1);
            double* u2 = &u_(0, kk + 2);
            for (Index r = 0; r < n; ++r) {
              const double sum = u0[r] + v2 * u1[r] + v3 * u2[r];
              u0[r] -= sum * t1;
              u1[r] -= sum * t2;
              u2[r] -= sum * t3;
            }
          }
        } else {
          for (Index j = kk; j < n; ++j) {
            const double sum = H(kk, j) + v2 * H(kk + 1, j);
            H(kk, j) -= sum * t1;
            H(kk + 1, j) -= sum * t2;
          }
          double* c0 = &H(0, kk);
          double* c1 = &H(0, kk + 1);
          for (Index r = 0; r <= i; ++r) {
            const double sum = c0[r] + v2 * c1[r];
            c0[r] -= sum * t1;
            c1[r] -= sum * t2;
          }
          if (compute_u) {
            double* u0 = &u_(0, kk);
            double* u1 = &u_(0, kk + 1);
            for (Index r = 0; r < n; ++r) {
              const double sum = u0[r] + v2 * u1[r];
              u0[r] -= sum * t1;
              u1[r] -= sum * t2;
            }
          }
        }
      }
    }
    if (!converged) return false;

    if (l == i) {  // 1x1 block
      wr_(i) = H(i, i);
      wi_(i) = 0.0;
    } else {  // 2x2 block: standard form, its eigenvalues, the rotation applied elsewhere
      double cs = 1.0, sn = 0.0;
      lapack::dlanv2_(&H(i - 1, i - 1), &H(i - 1, i), &H(i, i - 1), &H(i, i), &wr_(i - 1),
                      &wi_(i - 1), &wr_(i), &wi_(i), &cs, &sn);
      apply_rotation(i - 1, cs, sn, compute_u);
    }
    since_deflation = 0;
    i = l - 1;
  }
  // Exact zeros below the subdiagonal (the bulge chase leaves none, Hessenberg had none).
  for (Index j = 0; j + 2 < n; ++j) H.col(j).tail(n - j - 2).setZero();
  return true;
}

}  // namespace cablerobot
