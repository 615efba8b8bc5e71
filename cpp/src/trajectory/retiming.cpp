// Coefficients of the retiming rows and the dense re-check's samples (retiming.hpp).
#include "cablerobot/trajectory/retiming.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "cablerobot/base/format.hpp"

namespace cablerobot {
namespace {

void check_common(const char* what, const Robot& robot, const Trajectory& path, double payload) {
  if (path.num_coordinates() != robot.num_coordinates())
    throw std::invalid_argument(
        std::string(what) + "the path has " + std::to_string(path.num_coordinates()) +
        " coordinates, the robot " + std::to_string(robot.num_coordinates()));
  if (!std::isfinite(payload) || payload < 0.0)
    throw std::invalid_argument(std::string(what) + "payload must be finite and >= 0 kg, got " +
                                format_number(payload));
}

}  // namespace

RetimeCoefficients retime_coefficients(const Robot& robot, const Trajectory& path,
                                       const Eigen::Ref<const Eigen::VectorXd>& s, double payload) {
  const char* what = "retime_coefficients fails: ";
  check_common(what, robot, path, payload);
  const int n = robot.num_coordinates();
  const int m = robot.num_cables();
  const Eigen::Index P = s.size();
  RetimeCoefficients out;
  for (Eigen::MatrixXd* M : {&out.tau_a, &out.tau_b, &out.tau_d, &out.tau_c, &out.T_a, &out.T_b,
                             &out.T_d, &out.T_c, &out.motor_rate, &out.envelope_slope})
    M->resize(P, m);
  out.form_error.resize(P);
  ModelEvaluation ev = robot.make_workspace();
  Eigen::VectorXd X(n), P1(n), P2(n), zero = Eigen::VectorXd::Zero(n), Xd(n), Xdd(n);
  // tensions and torques of the five inverse dynamics: 00, 10, plus, minus, probe
  Eigen::MatrixXd T(m, 5), tau(m, 5);
  Eigen::VectorXd rate(m), env(m), env0(m);
  robot.torque_limits(Eigen::VectorXd::Zero(m), env0);
  for (Eigen::Index i = 0; i < P; ++i) {
    if (!std::isfinite(s(i)) || s(i) < 0.0 || s(i) > path.duration() * (1.0 + 1e-12))
      throw std::invalid_argument(std::string(what) + "s = " + format_number(s(i)) +
                                  " leaves the path's [0, " + format_number(path.duration()) + "]");
    path.evaluate(s(i), X, P1, P2);
    try {
      robot.evaluate(X, zero, payload, ev);
      robot.inverse_dynamics(ev, zero, T.col(0), tau.col(0));
      robot.inverse_dynamics(ev, P1, T.col(1), tau.col(1));
      robot.evaluate(X, P1, payload, ev);
      robot.inverse_dynamics(ev, P2, T.col(2), tau.col(2));
      robot.motor_speeds(ev, rate);
      Xd = -P1;
      robot.evaluate(X, Xd, payload, ev);
      robot.inverse_dynamics(ev, P2, T.col(3), tau.col(3));
      Xd = 0.6 * P1;
      Xdd = 0.7 * P1 + 0.36 * P2;
      robot.evaluate(X, Xd, payload, ev);
      robot.inverse_dynamics(ev, Xdd, T.col(4), tau.col(4));
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string(what) + "at s = " + format_number(s(i)) + ": " +
                                  e.what());
    } catch (const std::runtime_error& e) {
      throw std::runtime_error(std::string(what) + "at s = " + format_number(s(i)) + ": " +
                               e.what());
    }
    double err = 0.0;
    const auto fill = [&](const Eigen::MatrixXd& F, Eigen::MatrixXd& a, Eigen::MatrixXd& b,
                          Eigen::MatrixXd& d, Eigen::MatrixXd& c) {
      for (int k = 0; k < m; ++k) {
        const double c0 = F(k, 0);
        const double ak = F(k, 1) - c0;
        const double bk = 0.5 * (F(k, 2) + F(k, 3)) - c0;
        const double dk = 0.5 * (F(k, 2) - F(k, 3));
        a(i, k) = ak;
        b(i, k) = bk;
        d(i, k) = dk;
        c(i, k) = c0;
        const double pred = 0.7 * ak + 0.36 * bk + 0.6 * dk + c0;
        err = std::max(err, std::abs(pred - F(k, 4)) / (1.0 + F.col(4).cwiseAbs().maxCoeff()));
      }
    };
    fill(tau, out.tau_a, out.tau_b, out.tau_d, out.tau_c);
    fill(T, out.T_a, out.T_b, out.T_d, out.T_c);
    out.form_error(i) = err;
    out.motor_rate.row(i) = rate.transpose();
    robot.torque_limits(rate, env);
    out.envelope_slope.row(i) = (env0 - env).transpose();
  }
  return out;
}

TrajectorySamples sample_inverse_dynamics(const Robot& robot, const Trajectory& trajectory,
                                          const Eigen::Ref<const Eigen::VectorXd>& t,
                                          double payload) {
  const char* what = "sample_inverse_dynamics fails: ";
  check_common(what, robot, trajectory, payload);
  const int n = robot.num_coordinates();
  const int m = robot.num_cables();
  const Eigen::Index K = t.size();
  TrajectorySamples out;
  out.torques.resize(K, m);
  out.tensions.resize(K, m);
  out.envelopes.resize(K, m);
  ModelEvaluation ev = robot.make_workspace();
  Eigen::VectorXd X(n), Xd(n), Xdd(n), T(m), tau(m), speeds(m), env(m);
  for (Eigen::Index k = 0; k < K; ++k) {
    if (!std::isfinite(t(k)))
      throw std::invalid_argument(std::string(what) + "a time is not finite");
    trajectory.evaluate(t(k), X, Xd, Xdd);
    try {
      robot.evaluate(X, Xd, payload, ev);
      robot.inverse_dynamics(ev, Xdd, T, tau);
      robot.motor_speeds(ev, speeds);
      robot.torque_limits(speeds, env);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string(what) + "at t = " + format_number(t(k)) +
                                  " s: " + e.what());
    } catch (const std::runtime_error& e) {
      throw std::runtime_error(std::string(what) + "at t = " + format_number(t(k)) +
                               " s: " + e.what());
    }
    out.torques.row(k) = tau.transpose();
    out.tensions.row(k) = T.transpose();
    out.envelopes.row(k) = env.transpose();
  }
  return out;
}

namespace {

constexpr double kBig = 1e300;

// The rows of one grid point split by the sign of their u coefficient, divided by -A once:
// u <= (or >=) b x + g sqrt(x) + c.
class PassPoint {
 public:
  PassPoint(const RetimeRows& rows, Eigen::Index i) {
    const auto A = rows.A.row(i);
    const double tiny = 1e-13 * std::max(1.0, A.cwiseAbs().maxCoeff());
    for (Eigen::Index r = 0; r < A.size(); ++r) {
      const double a = A(r);
      const double b = rows.B(i, r), g = rows.G(i, r), c = rows.C(i, r);
      if (a > tiny)
        up_.push_back({b / -a, g / -a, c / -a, 0.0});
      else if (a < -tiny)
        lo_.push_back({b / -a, g / -a, c / -a, 0.0});
      else
        flat_.push_back({b, g, c, 1e-12 * rows.scale(i, r)});
      all_.push_back({a, b, g, c, rows.scale(i, r)});
    }
  }
  // umin(x), umax(x); false when a row without u is broken.
  bool bounds(double x, double& umin, double& umax) const {
    const double v = std::sqrt(x);
    umax = kBig;
    umin = -kBig;
    for (const Row& r : up_) umax = std::min(umax, r.b * x + r.g * v + r.c);
    for (const Row& r : lo_) umin = std::max(umin, r.b * x + r.g * v + r.c);
    for (const Row& r : flat_)
      if (r.b * x + r.g * v + r.c > r.tol) return false;
    return true;
  }
  bool feasible(double x, double delta, double lo, double hi) const {
    double umin = 0.0, umax = 0.0;
    if (!bounds(x, umin, umax)) return false;
    if (delta > 0.0) {
      umin = std::max(umin, (lo - x) / (2.0 * delta));
      umax = std::min(umax, (hi - x) / (2.0 * delta));
    }
    const double eps = 1e-12 * (1.0 + std::abs(umax) + std::abs(umin));
    if (!(umin <= umax + eps)) return false;
    if (next_ == nullptr || delta <= 0.0) return true;
    // the interval's end: some u of [umin, umax] keeps the next point's rows at
    // x + 2 delta u (tried from the top, at five u)
    if (umax < umin) umax = umin;
    for (int k = 0; k <= 4; ++k) {
      const double u = umax - (umax - umin) * (k / 4.0);
      if (next_->worst(u, std::max(x + 2.0 * delta * u, 0.0)) <= end_tol_) return true;
    }
    return false;
  }
  // Also require the next point's rows at the end of the interval (within tol).
  void set_next(const PassPoint* next, double tol) {
    next_ = next;
    end_tol_ = tol;
  }
  // The largest relative row value at (u, x).
  double worst(double u, double x) const {
    const double v = std::sqrt(std::max(x, 0.0));
    double w = -std::numeric_limits<double>::infinity();
    for (const Full& r : all_) w = std::max(w, (r.a * u + r.b * x + r.g * v + r.c) / r.scale);
    return w;
  }

 private:
  struct Row {
    double b, g, c, tol;
  };
  struct Full {
    double a, b, g, c, scale;
  };
  std::vector<Row> up_, lo_, flat_;
  std::vector<Full> all_;
  const PassPoint* next_ = nullptr;
  double end_tol_ = 0.0;
};

// The boundary between a feasible `good` and an infeasible `bad` x: a feasible x within
// (bad - good) / 64^rounds of it.
double refine(const PassPoint& pt, double good, double bad, double delta, double lo, double hi,
              int rounds) {
  for (int k = 0; k < rounds; ++k) {
    double new_good = good, new_bad = bad;
    for (int j = 1; j < 64; ++j) {
      const double x = good + (bad - good) * (j / 64.0);
      if (!pt.feasible(x, delta, lo, hi)) {
        new_bad = x;
        break;
      }
      new_good = x;
    }
    good = new_good;
    bad = new_bad;
  }
  return good;
}

// {x: some admissible u leads into [lo, hi]} as an interval (the run of feasible candidates
// with the smallest x), or nothing when no candidate is feasible.
std::optional<std::pair<double, double>> interval(const PassPoint& pt, double cap, double delta,
                                                  double lo, double hi, int candidates, int rounds,
                                                  std::vector<double>& xs, std::vector<char>& ok) {
  xs.clear();
  for (int k = 0; k <= candidates; ++k) {
    const double f = static_cast<double>(k) / candidates;
    xs.push_back(cap * f * f);
  }
  const auto evaluate = [&]() {
    ok.resize(xs.size());
    bool any = false;
    for (std::size_t k = 0; k < xs.size(); ++k) {
      ok[k] = pt.feasible(xs[k], delta, lo, hi) ? 1 : 0;
      any = any || ok[k];
    }
    return any;
  };
  if (!evaluate()) {
    // a narrow set between candidates: the target interval's neighbourhood
    const double a = std::max(lo, 0.0), b = std::min(hi, cap);
    bool any = pt.feasible(0.0, delta, lo, hi);
    std::vector<double> extra{0.0};
    for (int k = 0; k <= 32; ++k) {
      const double x = a + (b - a) * (k / 32.0);
      extra.push_back(x);
      any = any || pt.feasible(x, delta, lo, hi);
    }
    if (!any) return std::nullopt;
    xs.insert(xs.end(), extra.begin(), extra.end());
    std::sort(xs.begin(), xs.end());
    evaluate();
  }
  std::size_t first = 0;
  while (!ok[first]) ++first;
  std::size_t last = first;
  while (last + 1 < xs.size() && ok[last + 1]) ++last;
  const double x_lo =
      first == 0 ? xs[first] : refine(pt, xs[first], xs[first - 1], delta, lo, hi, rounds);
  const double x_hi =
      last == xs.size() - 1 ? xs[last] : refine(pt, xs[last], xs[last + 1], delta, lo, hi, rounds);
  return std::make_pair(x_lo, x_hi);
}

// The largest u in [ulow, u] whose end of interval (x + 2 delta u, the next point's rows)
// keeps every row within tol, found from u downwards (64 steps, then multisection); when
// none does, the u of the 64 with the smallest excess (the dense re-check reports it).
double end_of_interval(const PassPoint& next, double x, double u, double ulow, double delta,
                       double tol, int rounds) {
  const auto worst = [&](double uu) { return next.worst(uu, std::max(x + 2.0 * delta * uu, 0.0)); };
  double w = worst(u);
  if (w <= tol || !(ulow < u)) return u;
  double best = u, best_w = w, bad = u;
  for (int j = 1; j <= 64; ++j) {
    const double uu = u - (u - ulow) * (j / 64.0);
    w = worst(uu);
    if (w <= tol) {
      double good = uu;
      for (int k = 0; k < rounds; ++k) {
        double new_good = good, new_bad = bad;
        for (int i = 63; i >= 1; --i) {  // from bad towards good: the first that holds
          const double v = good + (bad - good) * (i / 64.0);
          if (worst(v) <= tol) {
            new_good = v;
            break;
          }
          new_bad = v;
        }
        good = new_good;
        bad = new_bad;
      }
      return good;
    }
    if (w < best_w) {
      best = uu;
      best_w = w;
    }
    bad = uu;
  }
  return best;
}

}  // namespace

Eigen::VectorXd retime_speed_caps(const RetimeRows& rows) {
  const Eigen::Index P = rows.A.rows();
  Eigen::VectorXd caps(P);
  for (Eigen::Index i = 0; i < P; ++i) {
    const PassPoint pt(rows, i);
    constexpr int kNone = -1000;
    int last = kNone;
    for (int k = -30; k <= 60; ++k) {
      double umin = 0.0, umax = 0.0;
      if (pt.bounds(std::ldexp(1.0, k), umin, umax) && umin <= umax) last = k;
    }
    if (last == kNone)
      caps(i) = std::ldexp(1.0, -30);
    else if (last < 60)
      caps(i) = std::ldexp(1.0, last + 1);
    else
      caps(i) = std::numeric_limits<double>::infinity();
  }
  return caps;
}

RetimePassResult retime_passes(const RetimeRows& rows, const Eigen::VectorXd& caps,
                               const RetimePassSettings& st) {
  const char* what = "retime_passes fails: ";
  const Eigen::Index P = rows.A.rows(), R = rows.A.cols();
  for (const Eigen::MatrixXd* M : {&rows.B, &rows.G, &rows.C, &rows.scale})
    if (M->rows() != P || M->cols() != R)
      throw std::invalid_argument(std::string(what) + "the row matrices differ in size");
  if (P < 2 || caps.size() != P)
    throw std::invalid_argument(std::string(what) + "need >= 2 grid points and one cap each");
  if (!(st.delta > 0.0) || st.candidates < 2 || st.refine_rounds < 1 || !(st.x_start >= 0.0) ||
      !(st.x_end >= 0.0))
    throw std::invalid_argument(std::string(what) + "bad settings");
  const Eigen::Index N = P - 1;
  std::vector<PassPoint> points;
  points.reserve(P);
  for (Eigen::Index i = 0; i < P; ++i) points.emplace_back(rows, i);
  if (std::isfinite(st.end_tolerance))
    for (Eigen::Index i = 0; i < N; ++i) points[i].set_next(&points[i + 1], st.end_tolerance);
  RetimePassResult out;
  out.lo = Eigen::VectorXd::Zero(P);
  out.hi = Eigen::VectorXd::Zero(P);
  std::vector<double> xs;
  std::vector<char> ok;
  const auto fail = [&](const char* reason, Eigen::Index i) {
    out.failure = reason;
    out.failure_index = static_cast<int>(i);
    for (Eigen::Index k = 0; k < P; ++k)
      if (!interval(points[k], caps(k), 0.0, -kBig, kBig, st.candidates, st.refine_rounds, xs,
                    ok)) {
        out.first_inadmissible = static_cast<int>(k);
        break;
      }
    return out;
  };
  const double delta = st.delta;
  if (!points[N].feasible(st.x_end, 0.0, 0.0, 0.0)) return fail("end_speed", N);
  out.lo(N) = out.hi(N) = st.x_end;
  for (Eigen::Index i = N - 1; i >= 0; --i) {
    const auto got = interval(points[i], caps(i), delta, out.lo(i + 1), out.hi(i + 1),
                              st.candidates, st.refine_rounds, xs, ok);
    if (!got) return fail("not_controllable", i);
    out.lo(i) = got->first;
    out.hi(i) = got->second;
  }
  if (!(out.lo(0) - 1e-12 * (1.0 + out.hi(0)) <= st.x_start &&
        st.x_start <= out.hi(0) * (1.0 + 1e-12) + 1e-300))
    return fail("start_speed", 0);
  Eigen::VectorXd& x = out.x;
  Eigen::VectorXd& u = out.u;
  x.resize(P);
  u.resize(P);
  x(0) = st.x_start;
  for (Eigen::Index i = 0; i < N; ++i) {
    double umin = 0.0, umax = 0.0;
    points[i].bounds(x(i), umin, umax);
    const double ride = (out.hi(i + 1) - x(i)) / (2.0 * delta);
    double ui = std::min(umax, ride);
    const bool at_constraint = umax <= ride;  // not riding the next set's upper end
    const double ulow = std::max(umin, (out.lo(i + 1) - x(i)) / (2.0 * delta));
    if (ui < ulow) ui = ulow;  // rounding at the edge of the set: its verified lower end
    if (i == N - 1)
      ui = (st.x_end - x(i)) / (2.0 * delta);
    else if (at_constraint || std::isfinite(st.end_tolerance))
      ui =
          end_of_interval(points[i + 1], x(i), ui, ulow, delta, st.end_tolerance, st.refine_rounds);
    u(i) = ui;
    x(i + 1) = std::max(0.0, x(i) + 2.0 * delta * ui);
  }
  u(N) = u(N - 1);
  return out;
}

}  // namespace cablerobot
