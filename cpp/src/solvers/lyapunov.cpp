// Bartels-Stewart kernel for T^T Y + Y T = C with T in real Schur form (see lyapunov.hpp).
#include "cablerobot/solvers/lyapunov.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace cablerobot {

namespace {

using Eigen::Index;

// Orders up to this one work on a transposed copy of T in a stack buffer (32 KiB), so that
// every inner loop runs down contiguous columns; larger ones read the rows of T in place.
constexpr Index kBufferedOrder = 64;

// Column j of T^T (= row j of T) read in place, stride = outer stride of T.
struct StridedColumn {
  const double* data;
  Index stride;
  double operator[](Index i) const { return data[i * stride]; }
};

// T^T through a transposed copy (contiguous columns) or through T itself (strided columns).
struct BufferedTranspose {
  const double* data;
  Index ld;
  const double* col(Index j) const { return data + j * ld; }
};
struct InPlaceTranspose {
  const double* data;  // T's
  Index ld;
  StridedColumn col(Index j) const { return {data + j, ld}; }
};

// Explicit inverse of an N x N block operator (N = P Q <= 4; the top-left N x N part is used).
struct BlockInverse {
  double m[4][4];
};

// Inverts K by Gauss-Jordan elimination with partial pivoting (its pivots are those of Gaussian
// elimination with partial pivoting); false if a pivot is not above `small`. The explicit
// inverse makes the solve on the substitution chain a short matrix-vector product. The unroll
// pragmas keep the small arrays in registers (GCC leaves these loops rolled otherwise, and the
// whole solve is then about 1.4x slower at n = 24).
template <int N>
bool invert(const double (&K)[N][N], BlockInverse& inverse, double small) {
  double a[N][2 * N];
#pragma GCC unroll 4
  for (int i = 0; i < N; ++i)
#pragma GCC unroll 8
    for (int j = 0; j < N; ++j) a[i][j] = K[i][j], a[i][N + j] = i == j ? 1.0 : 0.0;
#pragma GCC unroll 4
  for (int c = 0; c < N; ++c) {
    // Bring the largest |a(i, c)|, i >= c, to row c (the first one of equal ones).
#pragma GCC unroll 4
    for (int i = c + 1; i < N; ++i) {
      const bool swap = std::abs(a[i][c]) > std::abs(a[c][c]);
#pragma GCC unroll 8
      for (int j = c; j < 2 * N; ++j) {  // as selects: the compiler may avoid a branch
        const double x = a[c][j], y = a[i][j];
        a[c][j] = swap ? y : x;
        a[i][j] = swap ? x : y;
      }
    }
    if (!(std::abs(a[c][c]) > small)) return false;
    const double s = 1.0 / a[c][c];
#pragma GCC unroll 8
    for (int j = c + 1; j < 2 * N; ++j) a[c][j] *= s;
#pragma GCC unroll 4
    for (int i = 0; i < N; ++i) {
      if (i == c) continue;
      const double m = a[i][c];
#pragma GCC unroll 8
      for (int j = c + 1; j < 2 * N; ++j) a[i][j] -= m * a[c][j];
    }
  }
#pragma GCC unroll 4
  for (int i = 0; i < N; ++i)
#pragma GCC unroll 4
    for (int j = 0; j < N; ++j) inverse.m[i][j] = a[i][N + j];
  return true;
}

// Overwrites r with K^{-1} r.
template <int N>
void substitute(const BlockInverse& inverse, double (&r)[N]) {
  double y[N];
  for (int i = 0; i < N; ++i) {
    double v = 0.0;
    for (int j = 0; j < N; ++j) v += inverse.m[i][j] * r[j];
    y[i] = v;
  }
  for (int i = 0; i < N; ++i) r[i] = y[i];
}

// Operator of the block equation T_kk^T Y + Y T_ll = R (Y, R of size P x Q, column-major
// vec): K = I_Q (x) T_kk^T + T_ll^T (x) I_P.
template <int P, int Q>
void block_operator(const Eigen::Ref<const Eigen::MatrixXd>& T, Index k, Index l,
                    double (&K)[P * Q][P * Q]) {
  if constexpr (P == 1 && Q == 1) {
    K[0][0] = T(k, k) + T(l, l);
  } else if constexpr (P == 2 && Q == 1) {  // T_kk^T + t_ll I
    K[0][0] = T(k, k) + T(l, l), K[0][1] = T(k + 1, k);
    K[1][0] = T(k, k + 1), K[1][1] = T(k + 1, k + 1) + T(l, l);
  } else if constexpr (P == 1 && Q == 2) {  // acts on Y^T: T_ll^T + t_kk I
    K[0][0] = T(l, l) + T(k, k), K[0][1] = T(l + 1, l);
    K[1][0] = T(l, l + 1), K[1][1] = T(l + 1, l + 1) + T(k, k);
  } else {
    const double a00 = T(k, k), a01 = T(k, k + 1), a10 = T(k + 1, k), a11 = T(k + 1, k + 1);
    const double b00 = T(l, l), b01 = T(l, l + 1), b10 = T(l + 1, l), b11 = T(l + 1, l + 1);
    K[0][0] = a00 + b00, K[0][1] = a10, K[0][2] = b10, K[0][3] = 0.0;
    K[1][0] = a01, K[1][1] = a11 + b00, K[1][2] = 0.0, K[1][3] = b10;
    K[2][0] = b01, K[2][1] = 0.0, K[2][2] = a00 + b11, K[2][3] = a10;
    K[3][0] = 0.0, K[3][1] = b01, K[3][2] = a01, K[3][3] = a11 + b11;
  }
}

template <int P, int Q>
bool invert_block(const Eigen::Ref<const Eigen::MatrixXd>& T, Index k, Index l,
                  BlockInverse& inverse, double small) {
  double K[P * Q][P * Q];
  block_operator<P, Q>(T, k, l, K);
  return invert<P * Q>(K, inverse, small);
}

// Rows below block k of the block column l: C(r, l + c) -= sum_i T(k + i, r) Y_kl(i, c) for
// r >= k + P (one pass down the columns for all Q of them).
template <int P, int Q, class Transpose>
void update_below(const Transpose& Tt, double* const (&cl)[Q], Index k, Index n,
                  const double (&y)[P * Q]) {
  const auto t0 = Tt.col(k);
  if constexpr (P == 1) {
    for (Index r = k + 1; r < n; ++r)
      for (int c = 0; c < Q; ++c) cl[c][r] -= t0[r] * y[c];
  } else {
    const auto t1 = Tt.col(k + 1);
    for (Index r = k + 2; r < n; ++r)
      for (int c = 0; c < Q; ++c) cl[c][r] -= t0[r] * y[2 * c] + t1[r] * y[2 * c + 1];
  }
}

// Solves the P x Q block (k, l) with the inverse of its operator; updates the rows below it.
template <int P, int Q, class Transpose>
void substitute_block(const Transpose& Tt, const BlockInverse& inverse, double* const (&cl)[Q],
                      Index k, Index n) {
  double y[P * Q];
  for (int q = 0; q < Q; ++q)
    for (int i = 0; i < P; ++i) y[i + P * q] = cl[q][k + i];
  substitute<P * Q>(inverse, y);
  for (int q = 0; q < Q; ++q)
    for (int i = 0; i < P; ++i) cl[q][k + i] = y[i + P * q];
  update_below<P, Q>(Tt, cl, k, n, y);
}

bool starts_pair(const Eigen::Ref<const Eigen::MatrixXd>& T, Index k) {
  return k + 1 < T.rows() && T(k + 1, k) != 0.0;
}

// Solves block column l (width Q, rows l..n-1 of the lower triangle), then the symmetric
// rank-Q (x2) update of the trailing lower triangle: C22 -= Y21 T12 + T12^T Y21^T.
template <int Q, class Transpose>
bool solve_block_column(const Eigen::Ref<const Eigen::MatrixXd>& T, const Transpose& Tt, double* c,
                        Index ldc, Index l, double small) {
  const Index n = T.rows();
  double* cl[Q];
  for (int q = 0; q < Q; ++q) cl[q] = c + (l + q) * ldc;
  // 1. Diagonal block (symmetric: the upper entry is read from the lower triangle).
  BlockInverse inverse;
  if (!invert_block<Q, Q>(T, l, l, inverse, small)) return false;
  double y_ll[Q * Q];
  if constexpr (Q == 1) {
    y_ll[0] = cl[0][l];
    substitute<1>(inverse, y_ll);
    cl[0][l] = y_ll[0];
  } else {
    y_ll[0] = cl[0][l];
    y_ll[1] = y_ll[2] = cl[0][l + 1];
    y_ll[3] = cl[1][l + 1];
    substitute<4>(inverse, y_ll);
    y_ll[1] = y_ll[2] = 0.5 * (y_ll[1] + y_ll[2]);
    cl[0][l] = y_ll[0];
    cl[0][l + 1] = cl[1][l] = y_ll[1];
    cl[1][l + 1] = y_ll[3];
  }
  update_below<Q, Q>(Tt, cl, l, n, y_ll);
  // 2. Forward substitution down the block column: T_kk^T Y_kl + Y_kl T_ll = C_kl.
  for (Index k = l + Q; k < n;) {
    if (starts_pair(T, k)) {
      if (!invert_block<2, Q>(T, k, l, inverse, small)) return false;
      substitute_block<2, Q>(Tt, inverse, cl, k, n);
      k += 2;
    } else {
      if (!invert_block<1, Q>(T, k, l, inverse, small)) return false;
      substitute_block<1, Q>(Tt, inverse, cl, k, n);
      k += 1;
    }
  }
  // 3. Trailing lower triangle, two columns per pass (they share the loads of Y21 and T12^T):
  //    C(i, j) -= sum_q C(i, l + q) T(l + q, j) + T(l + q, i) C(j, l + q), i >= j >= l + Q.
  decltype(Tt.col(l)) tl[Q];
  for (int q = 0; q < Q; ++q) tl[q] = Tt.col(l + q);
  Index j = l + Q;
  for (; j + 1 < n; j += 2) {
    double t_lj[Q], y_jl[Q], t_lj1[Q], y_jl1[Q];
    for (int q = 0; q < Q; ++q) {
      t_lj[q] = T(l + q, j), y_jl[q] = cl[q][j];
      t_lj1[q] = T(l + q, j + 1), y_jl1[q] = cl[q][j + 1];
    }
    double* cj = c + j * ldc;
    double* cj1 = cj + ldc;
    for (int q = 0; q < Q; ++q) cj[j] -= cl[q][j] * t_lj[q] + tl[q][j] * y_jl[q];
    for (Index i = j + 1; i < n; ++i) {
      double v = 0.0, v1 = 0.0;
      for (int q = 0; q < Q; ++q) {
        const double y_il = cl[q][i], t_li = tl[q][i];
        v += y_il * t_lj[q] + t_li * y_jl[q];
        v1 += y_il * t_lj1[q] + t_li * y_jl1[q];
      }
      cj[i] -= v;
      cj1[i] -= v1;
    }
  }
  if (j < n) {
    double* cj = c + j * ldc;
    for (int q = 0; q < Q; ++q) cj[j] -= cl[q][j] * T(l + q, j) + tl[q][j] * cl[q][j];
  }
  return true;
}

template <class Transpose>
bool solve_lower(const Eigen::Ref<const Eigen::MatrixXd>& T, const Transpose& Tt,
                 Eigen::Ref<Eigen::MatrixXd> C, double small) {
  const Index n = T.rows();
  for (Index l = 0; l < n;) {
    if (starts_pair(T, l)) {
      if (!solve_block_column<2>(T, Tt, C.data(), C.outerStride(), l, small)) return false;
      l += 2;
    } else {
      if (!solve_block_column<1>(T, Tt, C.data(), C.outerStride(), l, small)) return false;
      l += 1;
    }
  }
  return true;
}

}  // namespace

bool solve_schur_lyapunov(const Eigen::Ref<const Eigen::MatrixXd>& T,
                          Eigen::Ref<Eigen::MatrixXd> C) {
  const Index n = T.rows();
  if (T.cols() != n || C.rows() != n || C.cols() != n)
    throw std::invalid_argument(
        "solve_schur_lyapunov fails: T and C must be square of one size, "
        "got " +
        std::to_string(T.rows()) + "x" + std::to_string(T.cols()) + " and " +
        std::to_string(C.rows()) + "x" + std::to_string(C.cols()));
  const bool buffered = n <= kBufferedOrder;
  double Tt[kBufferedOrder * kBufferedOrder];  // only the upper part (as its lower) is set
  double t_max = 0.0;                          // over the upper triangle and the subdiagonal
  for (Index j = 0; j < n; ++j)
    t_max = std::max(t_max, T.col(j).head(std::min(j + 2, n)).cwiseAbs().maxCoeff());
  if (buffered)
    for (Index j = 0; j < n; ++j)
      for (Index i = 0; i <= j; ++i) Tt[j + i * n] = T(i, j);
  const double small = std::max(100.0 * std::numeric_limits<double>::epsilon() * t_max,
                                std::numeric_limits<double>::min());
  const bool ok = buffered ? solve_lower(T, BufferedTranspose{Tt, n}, C, small)
                           : solve_lower(T, InPlaceTranspose{T.data(), T.outerStride()}, C, small);
  if (!ok) return false;
  // Upper triangle from the lower one.
  for (Index j = 1; j < n; ++j)
    for (Index i = 0; i < j; ++i) C(i, j) = C(j, i);
  return true;
}

}  // namespace cablerobot
