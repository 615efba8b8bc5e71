// Tension distribution within bounds (docs/tension-distribution.md).
#include "cablerobot/model/tension_distribution.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace cablerobot {
namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kEps = std::numeric_limits<double>::epsilon();

std::string number(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

// Bounds are respected to this relative tolerance (rounding of L^T T = w).
double bound_tolerance(const Eigen::Ref<const VectorXd>& lower,
                       const Eigen::Ref<const VectorXd>& upper) {
  double scale = 1.0;
  for (Index i = 0; i < lower.size(); ++i) {
    scale = std::max(scale, std::abs(lower[i]));
    if (std::isfinite(upper[i])) scale = std::max(scale, std::abs(upper[i]));
  }
  return 1e-12 * scale;
}

// The worst bound violation of T beyond `tol` among cables with mask[i] (all if mask empty):
// returns the cable or -1, and sets `upper`.
int worst_violation(const Eigen::Ref<const VectorXd>& T, const Eigen::Ref<const VectorXd>& lower,
                    const Eigen::Ref<const VectorXd>& upper, const std::vector<char>* mask,
                    double tol, bool& is_upper) {
  int worst = -1;
  double amount = tol;
  for (Index i = 0; i < T.size(); ++i) {
    if (mask != nullptr && !(*mask)[i]) continue;
    if (lower[i] - T[i] > amount) {
      amount = lower[i] - T[i];
      worst = static_cast<int>(i);
      is_upper = false;
    }
    if (T[i] - upper[i] > amount) {
      amount = T[i] - upper[i];
      worst = static_cast<int>(i);
      is_upper = true;
    }
  }
  return worst;
}

}  // namespace

const char* tension_method_name(TensionMethod method) {
  switch (method) {
    case TensionMethod::nearest:
      return "nearest";
    case TensionMethod::closed_form:
      return "closed_form";
    case TensionMethod::qp:
      return "qp";
  }
  return "?";
}

TensionMethod parse_tension_method(const std::string& name, const std::string& where) {
  if (name == "nearest") return TensionMethod::nearest;
  if (name == "closed_form") return TensionMethod::closed_form;
  if (name == "qp") return TensionMethod::qp;
  throw std::invalid_argument(where + ": expected a tension method \"qp\", \"closed_form\" or " +
                              "\"nearest\", got \"" + name + "\"");
}

std::string TensionStatus::describe(const std::vector<std::string>& cable_names) const {
  if (feasible) return "feasible";
  const std::string cable_name = (cable >= 0 && cable < static_cast<int>(cable_names.size()))
                                     ? "cable '" + cable_names[cable] + "'"
                                     : "cable " + std::to_string(cable);
  std::string text = proven ? "no tension distribution within the bounds exists"
                            : std::string("the ") + tension_method_name(method) +
                                  " distribution finds no tensions within the bounds";
  text += ": " + cable_name +
          (proven ? " cannot respect " : " gets T = " + number(value) + " N, ") +
          (upper ? "T_max = " : "T_min = ") + number(bound) + " N";
  if (proven) text += " (the nearest distribution gives it " + number(value) + " N)";
  return text;
}

TensionStatus check_tension_bounds(const Eigen::Ref<const VectorXd>& T,
                                   const Eigen::Ref<const VectorXd>& lower,
                                   const Eigen::Ref<const VectorXd>& upper, TensionMethod method,
                                   bool proven) {
  TensionStatus status;
  status.method = method;
  bool is_upper = false;
  const int worst =
      worst_violation(T, lower, upper, nullptr, bound_tolerance(lower, upper), is_upper);
  if (worst >= 0) {
    status.feasible = false;
    status.proven = proven;
    status.cable = worst;
    status.upper = is_upper;
    status.bound = is_upper ? upper[worst] : lower[worst];
    status.value = T[worst];
  }
  return status;
}

TensionDistributor::TensionDistributor(int cables, int coordinates)
    : m_(cables),
      n_(coordinates),
      free_(static_cast<std::size_t>(cables), 1),
      normal_(MatrixXd::Zero(coordinates, coordinates)),
      normal_llt_(coordinates),
      residual_(VectorXd::Zero(coordinates)),
      mid_(VectorXd::Zero(cables)),
      J_(MatrixXd::Zero(cables, cables)),
      R_(MatrixXd::Zero(cables, cables)),
      d_(VectorXd::Zero(cables)),
      z_(VectorXd::Zero(cables)),
      r_(VectorXd::Zero(cables + 1)),
      u_(VectorXd::Zero(cables + 1)),
      np_(VectorXd::Zero(cables)),
      active_(static_cast<std::size_t>(cables) + 1, 0) {
  if (cables < coordinates || coordinates < 1) {
    throw std::invalid_argument(
        "TensionDistributor fails: expected cables >= coordinates >= 1, got " +
        std::to_string(cables) + " cables and " + std::to_string(coordinates) + " coordinates");
  }
}

bool TensionDistributor::nearest_free(const Eigen::Ref<const MatrixXd>& L,
                                      const Eigen::Ref<const VectorXd>& w,
                                      const Eigen::Ref<const VectorXd>& reference,
                                      const Eigen::Ref<const VectorXd>& weights,
                                      Eigen::Ref<VectorXd> T) {
  // Minimum of sum_free W_i (T_i - ref_i)^2 subject to sum_i l_i T_i = w (l_i = row i of L):
  // T_i = ref_i + l_i . y / W_i with (sum_free l_i^T l_i / W_i) y = w - sum_fixed l_i T_i -
  // sum_free l_i ref_i. The normal matrix is n x n and regular while the free rows span R^n.
  normal_.setZero();
  residual_ = w;
  for (int i = 0; i < m_; ++i) {
    if (free_[i]) {
      normal_.noalias() += (L.row(i).transpose() / weights[i]) * L.row(i);
      residual_.noalias() -= L.row(i).transpose() * reference[i];
    } else {
      residual_.noalias() -= L.row(i).transpose() * T[i];
    }
  }
  normal_llt_.compute(normal_);
  if (normal_llt_.info() != Eigen::Success) return false;
  normal_llt_.solveInPlace(residual_);
  for (int i = 0; i < m_; ++i) {
    if (free_[i]) T[i] = reference[i] + L.row(i).dot(residual_) / weights[i];
  }
  return true;
}

TensionStatus TensionDistributor::solve(TensionMethod method, const Eigen::Ref<const MatrixXd>& L,
                                        const Eigen::Ref<const VectorXd>& w,
                                        const Eigen::Ref<const VectorXd>& lower,
                                        const Eigen::Ref<const VectorXd>& upper,
                                        const Eigen::Ref<const VectorXd>& reference,
                                        const Eigen::Ref<const VectorXd>& weights,
                                        Eigen::Ref<VectorXd> T) {
  const char* fn = "distribute_tensions";
  auto size_error = [&](const char* what, Index got, Index expected) {
    throw std::invalid_argument(std::string(fn) + " fails: " + what + " has size " +
                                std::to_string(got) + ", expected " + std::to_string(expected));
  };
  if (L.rows() != m_ || L.cols() != n_) {
    throw std::invalid_argument(std::string(fn) + " fails: L is " + std::to_string(L.rows()) +
                                " x " + std::to_string(L.cols()) + ", expected " +
                                std::to_string(m_) + " x " + std::to_string(n_));
  }
  if (w.size() != n_) size_error("w", w.size(), n_);
  if (lower.size() != m_) size_error("lower", lower.size(), m_);
  if (upper.size() != m_) size_error("upper", upper.size(), m_);
  if (reference.size() != m_) size_error("reference", reference.size(), m_);
  if (weights.size() != m_) size_error("weights", weights.size(), m_);
  if (T.size() != m_) size_error("T", T.size(), m_);
  if (!L.allFinite() || !w.allFinite() || !reference.allFinite()) {
    throw std::invalid_argument(std::string(fn) + " fails: L, w and the reference must be finite");
  }
  for (int i = 0; i < m_; ++i) {
    if (!(std::isfinite(lower[i]) && !std::isnan(upper[i]) && lower[i] <= upper[i])) {
      throw std::invalid_argument(std::string(fn) + " fails: cable " + std::to_string(i) +
                                  ": expected finite T_min <= T_max, got [" + number(lower[i]) +
                                  ", " + number(upper[i]) + "] N");
    }
    if (!(std::isfinite(weights[i]) && weights[i] > 0.0)) {
      throw std::invalid_argument(std::string(fn) + " fails: weights[" + std::to_string(i) +
                                  "] must be a positive number, got " + number(weights[i]));
    }
  }

  TensionStatus status;
  status.method = method;
  if (method == TensionMethod::closed_form) {
    status = closed_form(L, w, lower, upper, weights, T);
  } else if (method == TensionMethod::qp) {
    status = goldfarb_idnani(L, w, lower, upper, reference, weights, T);
  }
  if (method == TensionMethod::nearest || !status.feasible) {
    // The unbounded nearest distribution: what `nearest` returns, and what a failed bounded
    // method leaves for the caller to report.
    std::fill(free_.begin(), free_.end(), 1);
    const Eigen::Ref<const VectorXd> ref =
        method == TensionMethod::closed_form ? Eigen::Ref<const VectorXd>(mid_) : reference;
    if (!nearest_free(L, w, ref, weights, T)) {
      throw std::runtime_error(std::string(fn) +
                               " fails: the cable Jacobian is rank deficient (no tensions "
                               "produce every wrench)");
    }
    const double tol = bound_tolerance(lower, upper);
    if (method == TensionMethod::nearest) {
      bool is_upper = false;
      const int worst = worst_violation(T, lower, upper, nullptr, tol, is_upper);
      if (worst >= 0) {
        status.feasible = false;
        status.proven = (m_ == n_);
        status.cable = worst;
        status.upper = is_upper;
      }
    }
    if (!status.feasible) {
      status.bound = status.upper ? upper[status.cable] : lower[status.cable];
      status.value = T[status.cable];
    }
  }
  return status;
}

TensionStatus TensionDistributor::closed_form(const Eigen::Ref<const MatrixXd>& L,
                                              const Eigen::Ref<const VectorXd>& w,
                                              const Eigen::Ref<const VectorXd>& lower,
                                              const Eigen::Ref<const VectorXd>& upper,
                                              const Eigen::Ref<const VectorXd>& weights,
                                              Eigen::Ref<VectorXd> T) {
  // Pott's improved closed form around the middle of the bounds (T_min + 1 N... where T_max
  // is infinite there is no middle: the reference is then T_min plus the largest finite
  // half-range, or 1 N).
  double half_range = 0.0;
  for (int i = 0; i < m_; ++i) {
    if (std::isfinite(upper[i])) half_range = std::max(half_range, 0.5 * (upper[i] - lower[i]));
  }
  if (half_range == 0.0) half_range = 1.0;
  for (int i = 0; i < m_; ++i) {
    mid_[i] = std::isfinite(upper[i]) ? 0.5 * (lower[i] + upper[i]) : lower[i] + half_range;
  }
  TensionStatus status;
  status.method = TensionMethod::closed_form;
  std::fill(free_.begin(), free_.end(), 1);
  int free_count = m_;
  const double tol = bound_tolerance(lower, upper);
  while (true) {
    if (!nearest_free(L, w, mid_, weights, T)) {
      // The free cables no longer span every wrench direction: the method gives up.
      status.feasible = false;
      break;
    }
    bool is_upper = false;
    const int worst = worst_violation(T, lower, upper, &free_, tol, is_upper);
    if (worst < 0) return status;
    if (free_count == n_) {
      status.feasible = false;
      status.cable = worst;
      status.upper = is_upper;
      status.proven = (m_ == n_);
      return status;
    }
    T[worst] = is_upper ? upper[worst] : lower[worst];
    free_[worst] = 0;
    --free_count;
    status.cable = worst;
    status.upper = is_upper;
  }
  return status;
}

// ---- Goldfarb-Idnani dual active-set method ---------------------------------------------
// min 1/2 T^T G T + g^T T, G = diag(W), g = -W T_ref, subject to the equalities
// L.col(j) . T = w_j (j < n) and the inequalities T_i >= lower_i (constraint i) and
// T_i <= upper_i (constraint m + i). J = L_G^-T is updated with Givens rotations so that
// J^T N = [R; 0] for the matrix N of active constraint normals (Goldfarb and Idnani 1983;
// the structure follows Di Gaspero's QuadProg++).

bool TensionDistributor::add_constraint(double& r_norm) {
  const int iq = active_count_;
  for (int j = m_ - 1; j >= iq + 1; --j) {
    double cc = d_[j - 1], ss = d_[j];
    const double h = std::hypot(cc, ss);
    if (h == 0.0) continue;
    d_[j] = 0.0;
    ss /= h;
    cc /= h;
    if (cc < 0.0) {
      cc = -cc;
      ss = -ss;
      d_[j - 1] = -h;
    } else {
      d_[j - 1] = h;
    }
    const double xny = ss / (1.0 + cc);
    for (int k = 0; k < m_; ++k) {
      const double t1 = J_(k, j - 1), t2 = J_(k, j);
      J_(k, j - 1) = t1 * cc + t2 * ss;
      J_(k, j) = xny * (t1 + J_(k, j - 1)) - t2;
    }
  }
  const int q = iq + 1;
  R_.col(q - 1).head(q) = d_.head(q);
  if (std::abs(d_[q - 1]) <= kEps * r_norm) return false;  // dependent normals
  r_norm = std::max(r_norm, std::abs(d_[q - 1]));
  active_count_ = q;
  return true;
}

void TensionDistributor::delete_constraint(int constraint) {
  int iq = active_count_;
  int qq = -1;
  for (int i = 0; i < iq; ++i) {
    if (active_[i] == constraint) {
      qq = i;
      break;
    }
  }
  if (qq < 0) return;
  for (int i = qq; i < iq - 1; ++i) {
    active_[i] = active_[i + 1];
    u_[i] = u_[i + 1];
    R_.col(i) = R_.col(i + 1);
  }
  active_[iq - 1] = active_[iq];
  u_[iq - 1] = u_[iq];
  active_[iq] = 0;
  u_[iq] = 0.0;
  R_.col(iq - 1).head(iq).setZero();
  --iq;
  active_count_ = iq;
  for (int j = qq; j < iq; ++j) {
    double cc = R_(j, j), ss = R_(j + 1, j);
    const double h = std::hypot(cc, ss);
    if (h == 0.0) continue;
    cc /= h;
    ss /= h;
    R_(j + 1, j) = 0.0;
    if (cc < 0.0) {
      R_(j, j) = -h;
      cc = -cc;
      ss = -ss;
    } else {
      R_(j, j) = h;
    }
    const double xny = ss / (1.0 + cc);
    for (int k = j + 1; k < iq; ++k) {
      const double t1 = R_(j, k), t2 = R_(j + 1, k);
      R_(j, k) = t1 * cc + t2 * ss;
      R_(j + 1, k) = xny * (t1 + R_(j, k)) - t2;
    }
    for (int k = 0; k < m_; ++k) {
      const double t1 = J_(k, j), t2 = J_(k, j + 1);
      J_(k, j) = t1 * cc + t2 * ss;
      J_(k, j + 1) = xny * (J_(k, j) + t1) - t2;
    }
  }
}

TensionStatus TensionDistributor::goldfarb_idnani(const Eigen::Ref<const MatrixXd>& L,
                                                  const Eigen::Ref<const VectorXd>& w,
                                                  const Eigen::Ref<const VectorXd>& lower,
                                                  const Eigen::Ref<const VectorXd>& upper,
                                                  const Eigen::Ref<const VectorXd>& reference,
                                                  const Eigen::Ref<const VectorXd>& weights,
                                                  Eigen::Ref<VectorXd> T) {
  TensionStatus status;
  status.method = TensionMethod::qp;
  const int m = m_;
  J_.setZero();
  for (int i = 0; i < m; ++i) J_(i, i) = 1.0 / std::sqrt(weights[i]);
  R_.setZero();
  u_.setZero();
  active_count_ = 0;
  T = reference;  // the unconstrained minimum
  double r_norm = 1.0;

  // d = J^T np, z = J2 d2 (the step direction in the primal), r = R^-1 d1 (in the dual).
  auto directions = [&]() {
    const int q = active_count_;
    d_.noalias() = J_.transpose() * np_;
    z_.noalias() = J_.rightCols(m - q) * d_.tail(m - q);
    for (int i = q - 1; i >= 0; --i) {
      double sum = d_[i];
      for (int j = i + 1; j < q; ++j) sum -= R_(i, j) * r_[j];
      r_[i] = sum / R_(i, i);
    }
  };

  // Equalities: each moves T onto its hyperplane within the earlier ones.
  for (int j = 0; j < n_; ++j) {
    np_ = L.col(j);
    directions();
    const int q = active_count_;
    const double zn = z_.dot(np_);
    double t2 = 0.0;
    if (d_.tail(m - q).squaredNorm() > 1e-24 * d_.squaredNorm()) t2 = (w[j] - np_.dot(T)) / zn;
    T += t2 * z_;
    u_[q] = t2;
    u_.head(q) -= t2 * r_.head(q);
    active_[q] = -1 - j;
    if (!add_constraint(r_norm)) {
      throw std::runtime_error(
          "distribute_tensions fails: the cable Jacobian is rank deficient (the equality "
          "constraints L^T T = w are linearly dependent)");
    }
  }

  const double tol = bound_tolerance(lower, upper);
  auto slack = [&](int c) { return c < m ? T[c] - lower[c] : upper[c - m] - T[c - m]; };
  const int max_iterations = 20 * (2 * m + n_) + 100;
  for (int iteration = 0; iteration < max_iterations; ++iteration) {
    // The most violated bound.
    int ip = -1;
    double worst = -tol;
    for (int c = 0; c < 2 * m; ++c) {
      if (c >= m && !std::isfinite(upper[c - m])) continue;
      const double s = slack(c);
      if (s < worst) {
        worst = s;
        ip = c;
      }
    }
    if (ip < 0) return status;  // optimal: every bound holds
    np_.setZero();
    np_[ip % m] = ip < m ? 1.0 : -1.0;
    u_[active_count_] = 0.0;
    active_[active_count_] = ip;
    for (int inner = 0;; ++inner) {
      if (inner > max_iterations) {
        throw std::runtime_error("distribute_tensions fails: the QP did not converge");
      }
      directions();
      const int q = active_count_;
      // Partial step: the largest dual step that keeps the active bounds' multipliers >= 0.
      double t1 = kInf;
      int leaving = -1;
      for (int k = 0; k < q; ++k) {
        if (active_[k] >= 0 && r_[k] > 0.0 && u_[k] / r_[k] < t1) {
          t1 = u_[k] / r_[k];
          leaving = active_[k];
        }
      }
      // Full step: onto the bound ip.
      double t2 = kInf;
      if (d_.tail(m - q).squaredNorm() > 1e-24 * d_.squaredNorm()) {
        t2 = -slack(ip) / z_.dot(np_);
      }
      const double t = std::min(t1, t2);
      if (t == kInf) {
        // No step satisfies ip with the active constraints: the QP is infeasible.
        status.feasible = false;
        status.proven = true;
        status.cable = ip % m;
        status.upper = ip >= m;
        return status;
      }
      if (t2 == kInf) {  // dual step only
        u_.head(q) -= t * r_.head(q);
        u_[q] += t;
        delete_constraint(leaving);
        continue;
      }
      T += t * z_;
      u_.head(q) -= t * r_.head(q);
      u_[q] += t;
      if (t == t2) {
        if (!add_constraint(r_norm)) {
          // Dependent active bounds (T_min = T_max for a cable together with others): the
          // bound cannot be added, so no distribution respects it with the active set.
          status.feasible = false;
          status.proven = true;
          status.cable = ip % m;
          status.upper = ip >= m;
          return status;
        }
        break;
      }
      delete_constraint(leaving);
    }
  }
  throw std::runtime_error("distribute_tensions fails: the QP did not converge");
}

}  // namespace cablerobot
