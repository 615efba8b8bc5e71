#include "cablerobot/trajectory/retimed_trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "cablerobot/base/format.hpp"

namespace cablerobot {

RetimedTrajectory::RetimedTrajectory(TrajectoryPtr path, const Eigen::Ref<const Eigen::VectorXd>& s,
                                     const Eigen::Ref<const Eigen::VectorXd>& speed)
    : path_(std::move(path)), s_(s), speed_(speed) {
  const char* what = "retimed_trajectory fails: ";
  if (!path_) throw std::invalid_argument(std::string(what) + "the path is null");
  const Eigen::Index n = s_.size();
  if (n < 2 || speed_.size() != n)
    throw std::invalid_argument(std::string(what) + "s and s' need the same length >= 2, got " +
                                std::to_string(n) + " and " + std::to_string(speed_.size()));
  const double end = path_->duration();
  if (!std::isfinite(s_(0)) || s_(0) < 0.0 || !std::isfinite(s_(n - 1)) ||
      s_(n - 1) > end * (1.0 + 1e-12))
    throw std::invalid_argument(std::string(what) + "the grid [" + format_number(s_(0)) + ", " +
                                format_number(s_(n - 1)) + "] leaves the path's [0, " +
                                format_number(end) + "]");
  accel_.resize(n - 1);
  times_.resize(n);
  times_(0) = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!std::isfinite(speed_(i)) || speed_(i) < 0.0)
      throw std::invalid_argument(std::string(what) + "s' must be finite and >= 0, got " +
                                  format_number(speed_(i)) + " at grid point " + std::to_string(i));
    if (i == 0) continue;
    const double ds = s_(i) - s_(i - 1);
    if (!(ds > 0.0))
      throw std::invalid_argument(std::string(what) + "s must be strictly increasing, got " +
                                  format_number(s_(i - 1)) + " then " + format_number(s_(i)) +
                                  " at grid point " + std::to_string(i));
    const double vsum = speed_(i - 1) + speed_(i);
    if (!(vsum > 0.0))
      throw std::invalid_argument(std::string(what) + "s' is zero at grid points " +
                                  std::to_string(i - 1) + " and " + std::to_string(i) +
                                  ": the interval is never left");
    accel_(i - 1) = (speed_(i) * speed_(i) - speed_(i - 1) * speed_(i - 1)) / (2.0 * ds);
    times_(i) = times_(i - 1) + 2.0 * ds / vsum;
  }
}

void RetimedTrajectory::parameter(double t, double& s, double& sd, double& sdd) const {
  const Eigen::Index n = times_.size();
  t = std::clamp(t, 0.0, times_(n - 1));
  // The interval [t_i, t_{i+1}) holding t (the last one holds the end).
  const double* begin = times_.data();
  Eigen::Index i = std::upper_bound(begin, begin + n, t) - begin - 1;
  i = std::clamp<Eigen::Index>(i, 0, n - 2);
  const double tau = t - times_(i);
  sdd = accel_(i);
  sd = std::max(0.0, speed_(i) + sdd * tau);
  s = std::clamp(s_(i) + speed_(i) * tau + 0.5 * sdd * tau * tau, s_(i), s_(i + 1));
}

void RetimedTrajectory::evaluate(double t, Eigen::Ref<Eigen::VectorXd> X,
                                 Eigen::Ref<Eigen::VectorXd> Xd,
                                 Eigen::Ref<Eigen::VectorXd> Xdd) const {
  double s = 0.0, sd = 0.0, sdd = 0.0;
  parameter(t, s, sd, sdd);
  path_->evaluate(s, X, Xd, Xdd);  // X(s), X'(s), X''(s)
  Xdd = Xdd * (sd * sd) + Xd * sdd;
  Xd *= sd;
}

std::vector<double> RetimedTrajectory::breakpoints() const {
  std::vector<double> out;
  for (Eigen::Index i = 1; i + 1 < times_.size(); ++i)
    if (accel_(i) != accel_(i - 1)) out.push_back(times_(i));
  return out;
}

}  // namespace cablerobot
