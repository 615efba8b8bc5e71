// A geometric path X(s) traversed with a time law s(t) (docs/retime.md): the trajectory that
// a time-optimal parameterisation hands to the closed loop and that its dense re-check checks.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "cablerobot/trajectory/trajectory.hpp"

namespace cablerobot {

/// X_d(t) = X(s(t)), X_d' = X'(s) s', X_d'' = X'(s) s'' + X''(s) s'^2, where the path
/// X(s) is any Trajectory read with its time as the path parameter s, and s(t) is given on a
/// grid s_0 < ... < s_N with speeds s'_i >= 0: between two grid points s'' is constant,
/// u_i = (s'_{i+1}^2 - s'_i^2) / (2 (s_{i+1} - s_i)) (s'^2 linear in s, the reachability
/// analysis' discretisation), so s(t) is quadratic in t on each interval, which takes
/// 2 (s_{i+1} - s_i) / (s'_i + s'_{i+1}). X_d'' jumps at the grid times where u changes:
/// they are the breakpoints. Allocates nothing in evaluate().
class RetimedTrajectory final : public Trajectory {
 public:
  /// @throws std::invalid_argument for a null path, fewer than 2 grid points, a grid that
  ///         is not strictly increasing or leaves the path's [0, duration], a negative or
  ///         non-finite speed, or two consecutive zero speeds (the interval is never left).
  RetimedTrajectory(TrajectoryPtr path, const Eigen::Ref<const Eigen::VectorXd>& s,
                    const Eigen::Ref<const Eigen::VectorXd>& speed);
  int num_coordinates() const override { return path_->num_coordinates(); }
  double duration() const override { return times_(times_.size() - 1); }
  void evaluate(double t, Eigen::Ref<Eigen::VectorXd> X, Eigen::Ref<Eigen::VectorXd> Xd,
                Eigen::Ref<Eigen::VectorXd> Xdd) const override;
  std::vector<double> breakpoints() const override;
  /// The grid times t_i [s] (N + 1).
  const Eigen::VectorXd& times() const { return times_; }
  /// s'' on each interval (N).
  const Eigen::VectorXd& accelerations() const { return accel_; }
  /// s, s', s'' at time t (clamped to [0, duration()]).
  void parameter(double t, double& s, double& sd, double& sdd) const;

 private:
  TrajectoryPtr path_;
  Eigen::VectorXd s_, speed_, accel_, times_;
};

}  // namespace cablerobot
