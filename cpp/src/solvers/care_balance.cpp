// Step 3: symplectic diagonal balancing of the Hamiltonian.
#include <cmath>

#include "care_steps.hpp"

namespace cablerobot::care_steps {

// T = diag(D, D^-1), D = diag(d), d_i powers of 2 (exact), so that
// T^-1 H T = [[D^-1 A D, -D^-1 G D^-1], [-D Q D, -(D^-1 A D)^T]] is again Hamiltonian (the CARE
// of the state x = D z, whose solution is D X D). Starts from the scalar d that equalises ||Q||
// and ||G||, then coordinate descent on each d_i minimising the sum of |entries| of the
// off-diagonal part of the balanced H (LAPACK dgebal's rule, with the squared factors of the
// diagonals of Q and G counted exactly).
void balance_hamiltonian(MatrixXd& Ab, MatrixXd& Qb, MatrixXd& Gb, VectorXd& d) {
  const int n = static_cast<int>(Ab.rows());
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

}  // namespace cablerobot::care_steps
