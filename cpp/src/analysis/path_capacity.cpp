// Capacity along a desired trajectory in closed form (path_capacity.hpp, docs/capacity.md).
#include "cablerobot/analysis/path_capacity.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "cablerobot/model/cable_geometry.hpp"

namespace cablerobot {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kTimeTolerance = 1e-9;    // the simulator's rule for the last output sample
constexpr double kMaxSamples = 1e8;        // bound on what a setting may ask for
constexpr double kReferencePayload = 1.0;  // [kg] the second inverse dynamics (affine: exact)

std::string num(double x) {
  std::ostringstream s;
  s.precision(6);
  s << x;
  return s.str();
}

// The tightest payload bound at one sample, and the constraint behind it.
struct SampleBound {
  bool evaluated = false;
  double bound = kInf;  // [kg]; < 0 when a constraint is broken without payload
  bool broken_at_zero = false;
  CapacityBinding binding;  // the constraint behind `bound`
  double clearance = kInf;
  int cable_a = -1, cable_b = -1;
};

class Evaluator {
 public:
  Evaluator(const Robot& robot, const Trajectory& trajectory, const PathCapacitySettings& s,
            double t_min, double d_min)
      : robot_(robot),
        trajectory_(trajectory),
        settings_(s),
        t_min_(t_min),
        d_min_(d_min),
        n_(robot.num_coordinates()),
        m_(robot.num_cables()),
        ev0_(robot.make_workspace()),
        ev1_(robot.make_workspace()),
        X_(n_),
        Xd_(n_),
        Xdd_(n_),
        T0_(m_),
        tau0_(m_),
        T1_(m_),
        tau1_(m_),
        speeds_(m_),
        env_(m_),
        interference_(robot.description()),
        points_(interference_.num_points()) {
    const auto& cables = robot.description().cables;
    free_speed_.resize(m_);
    for (int k = 0; k < m_; ++k) free_speed_[k] = cables[k].motor.free_speed;
  }

  // Evaluates sample time t; fills `out`. Allocates nothing.
  void evaluate(double t, SampleBound& out) {
    trajectory_.evaluate(t, X_, Xd_, Xdd_);
    try {
      robot_.evaluate(X_, Xd_, 0.0, ev0_);
      robot_.inverse_dynamics(ev0_, Xdd_, T0_, tau0_);
      robot_.evaluate(X_, Xd_, kReferencePayload, ev1_);
      robot_.inverse_dynamics(ev1_, Xdd_, T1_, tau1_);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("path_capacity fails: at t = " + num(t) + " s: " + e.what());
    } catch (const std::runtime_error& e) {
      throw std::runtime_error("path_capacity fails: at t = " + num(t) + " s: " + e.what());
    }
    T1_ = (T1_ - T0_) / kReferencePayload;
    tau1_ = (tau1_ - tau0_) / kReferencePayload;
    robot_.motor_speeds(ev0_, speeds_);
    robot_.torque_limits(speeds_, env_);
    if (!T0_.allFinite() || !T1_.allFinite() || !tau0_.allFinite() || !tau1_.allFinite() ||
        !env_.allFinite()) {
      throw std::runtime_error("path_capacity fails: at t = " + num(t) +
                               " s the inverse dynamics is not finite");
    }
    for (int k = 0; k < m_; ++k) {
      max_speed_ratio = std::max(max_speed_ratio, std::abs(speeds_[k]) / free_speed_[k]);
    }
    if (min_lengths.size() == 0) {
      min_lengths = ev0_.lengths;
      max_lengths = ev0_.lengths;
    } else {
      min_lengths = min_lengths.cwiseMin(ev0_.lengths);
      max_lengths = max_lengths.cwiseMax(ev0_.lengths);
    }

    out = SampleBound();
    out.evaluated = true;
    // Broken without payload: the bound is the (negative) slack, normalised by the limit so
    // that the most broken sample is the smallest; the binding is the first broken.
    auto consider = [&](const char* constraint, int index, int side, double value, double slope,
                        double limit, double bound, bool broken) {
      if (broken && !out.broken_at_zero) {
        out.broken_at_zero = true;
        out.bound = -kInf;
        out.binding = {constraint, index, t, side, value, slope, limit};
      } else if (!out.broken_at_zero && bound < out.bound) {
        out.bound = bound;
        out.binding = {constraint, index, t, side, value, slope, limit};
      }
    };
    for (int k = 0; k < m_; ++k) {
      if (settings_.torque) {
        const double env = env_[k], a = tau0_[k], b = tau1_[k];
        // upper side: a + b m <= env; lower side: a + b m >= -env
        consider("torque", k, +1, a, b, env, b > 0.0 ? (env - a) / b : kInf, a > env);
        consider("torque", k, -1, a, b, -env, b < 0.0 ? (env + a) / -b : kInf, a < -env);
      }
      if (settings_.tension) {
        const double a = T0_[k], b = T1_[k];
        consider("tension", k, -1, a, b, t_min_, b < 0.0 ? (a - t_min_) / -b : kInf, a < t_min_);
      }
    }
    waypoint_positions(robot_.description(), X_, points_);
    const CableClearance c = interference_.closest(points_);
    out.clearance = c.distance;
    out.cable_a = c.cable_a;
    out.cable_b = c.cable_b;
  }

  // Last evaluation's coefficients (for recorded margins).
  const Eigen::VectorXd& T0() const { return T0_; }
  const Eigen::VectorXd& T1() const { return T1_; }
  const Eigen::VectorXd& tau0() const { return tau0_; }
  const Eigen::VectorXd& tau1() const { return tau1_; }
  const Eigen::VectorXd& env() const { return env_; }

  double max_speed_ratio = 0.0;
  Eigen::VectorXd min_lengths, max_lengths;

 private:
  const Robot& robot_;
  const Trajectory& trajectory_;
  const PathCapacitySettings& settings_;
  double t_min_, d_min_;
  int n_, m_;
  ModelEvaluation ev0_, ev1_;
  Eigen::VectorXd X_, Xd_, Xdd_, T0_, tau0_, T1_, tau1_, speeds_, env_, free_speed_;
  CableInterference interference_;
  std::vector<Eigen::Vector3d> points_;
};

}  // namespace

Eigen::VectorXd capacity_sample_times(double duration, double dt) {
  if (!(std::isfinite(duration) && duration > 0.0))
    throw std::invalid_argument(
        "path_capacity fails: duration must be a finite number > 0 s, got " + num(duration));
  if (!(std::isfinite(dt) && dt > 0.0))
    throw std::invalid_argument(
        "path_capacity fails: sample_dt must be a finite number > 0 s, got " + num(dt));
  if (duration / dt > kMaxSamples)
    throw std::invalid_argument("path_capacity fails: sample_dt " + num(dt) +
                                " s gives more than " + num(kMaxSamples) + " samples over " +
                                num(duration) + " s");
  // The simulator's output grid: k dt for k = 0..floor(T/dt), and T itself if it is not on it.
  const long last = static_cast<long>(std::floor(duration / dt + 1e-9));
  const double last_time = static_cast<double>(last) * dt;
  const bool add_end = last_time < duration - kTimeTolerance;
  Eigen::VectorXd t(last + 1 + (add_end ? 1 : 0));
  for (long j = 0; j <= last; ++j) t[j] = static_cast<double>(j) * dt;
  if (add_end) t[last + 1] = duration;
  return t;
}

PathCapacity path_capacity(const Robot& robot, const Trajectory& trajectory,
                           const PathCapacitySettings& settings) {
  if (trajectory.num_coordinates() != robot.num_coordinates())
    throw std::invalid_argument(
        "path_capacity fails: the trajectory has " + std::to_string(trajectory.num_coordinates()) +
        " coordinates, the robot " + std::to_string(robot.num_coordinates()));
  if (settings.stride < 1)
    throw std::invalid_argument("path_capacity fails: stride must be >= 1, got " +
                                std::to_string(settings.stride));
  if (!(std::isfinite(settings.binding_tolerance) && settings.binding_tolerance >= 0.0))
    throw std::invalid_argument(
        "path_capacity fails: binding_tolerance must be a finite number >= 0 kg, got " +
        num(settings.binding_tolerance));
  if (!(std::isfinite(settings.refine_fraction) && settings.refine_fraction >= 0.0))
    throw std::invalid_argument(
        "path_capacity fails: refine_fraction must be a finite number >= 0, got " +
        num(settings.refine_fraction));
  const Limits& limits = robot.description().limits;
  const double t_min = std::isnan(settings.min_tension) ? limits.min_tension : settings.min_tension;
  const double d_min = std::isnan(settings.min_cable_distance) ? limits.min_cable_distance
                                                               : settings.min_cable_distance;
  if (!std::isfinite(t_min))
    throw std::invalid_argument("path_capacity fails: min_tension must be finite, got " +
                                num(t_min));
  if (!(std::isfinite(d_min) && d_min >= 0.0))
    throw std::invalid_argument(
        "path_capacity fails: min_cable_distance must be a finite number >= 0 m, got " +
        num(d_min));
  const double duration = settings.duration < 0.0 ? trajectory.duration() : settings.duration;
  if (duration > trajectory.duration() * (1.0 + 1e-12) + kTimeTolerance)
    throw std::invalid_argument("path_capacity fails: duration " + num(duration) +
                                " s is longer than the trajectory (" + num(trajectory.duration()) +
                                " s)");
  const Eigen::VectorXd times = capacity_sample_times(duration, settings.sample_dt);
  const int N = static_cast<int>(times.size());
  const int m = robot.num_cables();

  Evaluator evaluator(robot, trajectory, settings, t_min, d_min);
  std::vector<SampleBound> samples(N);
  PathCapacity result;
  result.samples = N;
  result.min_tension_limit = t_min;
  result.min_cable_distance_limit = d_min;
  auto eval = [&](int k) {
    if (samples[k].evaluated) return;
    evaluator.evaluate(times[k], samples[k]);
    ++result.samples_evaluated;
  };

  const int stride = settings.record_margins ? 1 : settings.stride;
  if (settings.record_margins) {
    result.t = times;
    for (Eigen::MatrixXd* a : {&result.torque0, &result.torque_slope, &result.tension0,
                               &result.tension_slope, &result.envelope})
      a->resize(N, m);
    result.cable_distance.resize(N);
    for (int k = 0; k < N; ++k) {
      eval(k);
      result.torque0.row(k) = evaluator.tau0().transpose();
      result.torque_slope.row(k) = evaluator.tau1().transpose();
      result.tension0.row(k) = evaluator.T0().transpose();
      result.tension_slope.row(k) = evaluator.T1().transpose();
      result.envelope.row(k) = evaluator.env().transpose();
      result.cable_distance[k] = samples[k].clearance;
    }
  } else {
    // Screening grid, the last sample and the samples next to the breakpoints (X'' jumps).
    for (int k = 0; k < N; k += stride) eval(k);
    eval(N - 1);
    for (double b : trajectory.breakpoints()) {
      const int k = static_cast<int>(std::floor(b / settings.sample_dt));
      for (int j = k - 1; j <= k + 1; ++j)
        if (j >= 0 && j < N) eval(j);
    }
    if (stride > 1) {
      std::vector<int> coarse;
      for (int k = 0; k < N; ++k)
        if (samples[k].evaluated) coarse.push_back(k);
      double best = kInf, best_clearance = kInf;
      for (int k : coarse) {
        best = std::min(best, samples[k].bound);
        best_clearance = std::min(best_clearance, samples[k].clearance);
      }
      const double threshold =
          best == -kInf ? -kInf : (best >= 0.0 ? best * (1.0 + settings.refine_fraction) : best);
      const int C = static_cast<int>(coarse.size());
      std::vector<int> refine;
      for (int i = 0; i < C; ++i) {
        const SampleBound& s = samples[coarse[i]];
        const double left = i > 0 ? samples[coarse[i - 1]].bound : kInf;
        const double right = i + 1 < C ? samples[coarse[i + 1]].bound : kInf;
        const bool local_min = s.bound <= left && s.bound <= right;
        // Broken without payload somewhere: refine everything up to the first broken coarse
        // sample, so that the first broken sample in time is found.
        const bool broken_window =
            best == -kInf && s.broken_at_zero && (i == 0 || !samples[coarse[i - 1]].broken_at_zero);
        const bool clearance_min = s.clearance == best_clearance;
        if ((std::isfinite(s.bound) && local_min && s.bound <= threshold) || broken_window ||
            clearance_min)
          refine.push_back(i);
      }
      for (int i : refine) {
        const int lo = i > 0 ? coarse[i - 1] : 0;
        const int hi = i + 1 < C ? coarse[i + 1] : N - 1;
        for (int k = lo; k <= hi; ++k) eval(k);
      }
    }
  }

  // The capacity: the smallest bound; ties and broken samples: the first in time.
  int arg = -1;
  for (int k = 0; k < N; ++k) {
    const SampleBound& s = samples[k];
    if (!s.evaluated) continue;
    if (s.broken_at_zero) {
      arg = k;
      break;
    }
    if (arg < 0 || s.bound < samples[arg].bound) arg = k;
  }
  for (int k = 0; k < N; ++k) {
    const SampleBound& s = samples[k];
    if (s.evaluated && s.clearance < result.min_cable_distance) {
      result.min_cable_distance = s.clearance;
      result.min_cable_distance_time = times[k];
      result.cable_a = s.cable_a;
      result.cable_b = s.cable_b;
    }
  }
  result.interference_ok = result.min_cable_distance >= d_min;
  result.max_speed_ratio = evaluator.max_speed_ratio;
  result.min_lengths = evaluator.min_lengths;
  result.max_lengths = evaluator.max_lengths;
  const SampleBound& s = samples[arg];
  if (s.broken_at_zero) {
    result.status = "infeasible_at_zero";
    result.payload = 0.0;
    result.binding = s.binding;
    result.binding_bound = 0.0;
  } else if (std::isinf(s.bound)) {
    result.status = "unbounded";
    result.payload = kInf;
  } else {
    result.status = "bounded";
    result.payload = std::max(0.0, s.bound);
    // The first sample in time that breaks at capacity + binding_tolerance; screened grids
    // evaluate the samples before the first screened one that breaks, until it is exact.
    const double threshold = s.bound + settings.binding_tolerance;
    auto first_breaking = [&]() {
      for (int k = 0; k < N; ++k)
        if (samples[k].evaluated && samples[k].bound <= threshold) return k;
      return arg;
    };
    int first = first_breaking();
    while (first > 0 && !samples[first - 1].evaluated) {
      int lo = first - 1;
      while (lo > 0 && !samples[lo].evaluated) --lo;
      for (int k = lo; k < first; ++k) eval(k);
      first = first_breaking();
    }
    result.binding = samples[first].binding;
    result.binding_bound = samples[first].bound;
  }
  if (settings.record_margins) {
    const double p = std::isfinite(result.payload) ? result.payload : 0.0;
    result.torque_margin = result.envelope - (result.torque0 + p * result.torque_slope).cwiseAbs();
    result.tension_margin = (result.tension0 + p * result.tension_slope).array() - t_min;
  }
  return result;
}

}  // namespace cablerobot
