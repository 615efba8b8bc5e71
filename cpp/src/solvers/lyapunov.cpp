// Bartels-Stewart kernel for T^T Y + Y T = C with T in real Schur form (see lyapunov.hpp).
#include "cablerobot/solvers/lyapunov.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace cablerobot::solvers {

namespace {

// Solves the (p q) x (p q) system K y = r (p, q in {1, 2}) by Gaussian elimination with
// partial pivoting; false if a pivot is below `small`.
bool solve_small(int size, double K[4][4], double r[4], double small) {
  for (int c = 0; c < size; ++c) {
    int pivot = c;
    for (int i = c + 1; i < size; ++i)
      if (std::abs(K[i][c]) > std::abs(K[pivot][c])) pivot = i;
    if (!(std::abs(K[pivot][c]) > small)) return false;
    if (pivot != c) {
      for (int j = 0; j < size; ++j) std::swap(K[c][j], K[pivot][j]);
      std::swap(r[c], r[pivot]);
    }
    for (int i = c + 1; i < size; ++i) {
      const double f = K[i][c] / K[c][c];
      for (int j = c; j < size; ++j) K[i][j] -= f * K[c][j];
      r[i] -= f * r[c];
    }
  }
  for (int c = size - 1; c >= 0; --c) {
    double v = r[c];
    for (int j = c + 1; j < size; ++j) v -= K[c][j] * r[j];
    r[c] = v / K[c][c];
  }
  return true;
}

// Block equation T_kk^T Y + Y T_ll = R (sizes p x q); R and Y column-major in y[].
bool solve_block(const Eigen::Ref<const Eigen::MatrixXd>& T, int k, int p, int l, int q,
                 double y[4], double small) {
  double K[4][4] = {};
  const int size = p * q;
  for (int c = 0; c < q; ++c)
    for (int r = 0; r < p; ++r) {
      const int row = r + p * c;
      for (int i = 0; i < p; ++i) K[row][i + p * c] += T(k + i, k + r);  // (T_kk^T Y)(r, c)
      for (int j = 0; j < q; ++j) K[row][r + p * j] += T(l + j, l + c);  // (Y T_ll)(r, c)
    }
  return solve_small(size, K, y, small);
}

int block_size(const Eigen::Ref<const Eigen::MatrixXd>& T, int k) {
  return (k + 1 < T.rows() && T(k + 1, k) != 0.0) ? 2 : 1;
}

}  // namespace

bool solve_schur_lyapunov(const Eigen::Ref<const Eigen::MatrixXd>& T,
                          Eigen::Ref<Eigen::MatrixXd> C) {
  const int n = static_cast<int>(T.rows());
  if (T.cols() != n || C.rows() != n || C.cols() != n)
    throw std::invalid_argument("solve_schur_lyapunov fails: T and C must be square of one size, "
                                "got " + std::to_string(T.rows()) + "x" +
                                std::to_string(T.cols()) + " and " + std::to_string(C.rows()) +
                                "x" + std::to_string(C.cols()));
  double t_max = 0.0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i <= std::min(j + 1, n - 1); ++i) t_max = std::max(t_max, std::abs(T(i, j)));
  const double small =
      std::max(100.0 * std::numeric_limits<double>::epsilon() * t_max,
               std::numeric_limits<double>::min());
  double y[4];
  for (int l = 0; l < n;) {
    const int q = block_size(T, l);
    // 1. Diagonal block (symmetric: the upper entry is read from the lower triangle).
    y[0] = C(l, l);
    if (q == 2) {
      y[1] = C(l + 1, l);
      y[2] = C(l + 1, l);
      y[3] = C(l + 1, l + 1);
    }
    if (!solve_block(T, l, q, l, q, y, small)) return false;
    C(l, l) = y[0];
    if (q == 2) {
      const double off = 0.5 * (y[1] + y[2]);
      C(l + 1, l) = off;
      C(l, l + 1) = off;
      C(l + 1, l + 1) = y[3];
    }
    const int r0 = l + q;
    // 2. Rows below in this block column: C21 -= T12^T Y_ll.
    for (int c = 0; c < q; ++c)
      for (int r = r0; r < n; ++r) {
        double v = 0.0;
        for (int i = 0; i < q; ++i) v += T(l + i, r) * C(l + i, l + c);
        C(r, l + c) -= v;
      }
    // 3. Forward substitution down the block column: T_kk^T Y_kl + Y_kl T_ll = C_kl.
    for (int k = r0; k < n;) {
      const int p = block_size(T, k);
      for (int c = 0; c < q; ++c)
        for (int r = 0; r < p; ++r) y[r + p * c] = C(k + r, l + c);
      if (!solve_block(T, k, p, l, q, y, small)) return false;
      for (int c = 0; c < q; ++c)
        for (int r = 0; r < p; ++r) C(k + r, l + c) = y[r + p * c];
      // Rows after block k: C(r, l + c) -= sum_i T(k + i, r) Y_kl(i, c).
      for (int c = 0; c < q; ++c)
        for (int r = k + p; r < n; ++r) {
          double v = 0.0;
          for (int i = 0; i < p; ++i) v += T(k + i, r) * y[i + p * c];
          C(r, l + c) -= v;
        }
      k += p;
    }
    // 4. Trailing lower triangle: C22 -= Y21 T12 + T12^T Y21^T.
    for (int j = r0; j < n; ++j) {
      double t_lj[2] = {T(l, j), q == 2 ? T(l + 1, j) : 0.0};
      double y_jl[2] = {C(j, l), q == 2 ? C(j, l + 1) : 0.0};
      for (int i = j; i < n; ++i) {
        double v = C(i, l) * t_lj[0] + T(l, i) * y_jl[0];
        if (q == 2) v += C(i, l + 1) * t_lj[1] + T(l + 1, i) * y_jl[1];
        C(i, j) -= v;
      }
    }
    l += q;
  }
  // Upper triangle from the lower one.
  for (int j = 1; j < n; ++j)
    for (int i = 0; i < j; ++i) C(i, j) = C(j, i);
  return true;
}

}  // namespace cablerobot::solvers
