// Desired motions X_d(t) with their first and second time derivatives.
//
// Every trajectory is immutable once built and evaluates without allocating, so one
// instance can be shared by concurrent runs. Derivatives are analytic (closed form or the
// exact derivatives of the interpolating spline), never finite differences.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

namespace cablerobot {

class Robot;

/// X_d(t), X_d'(t), X_d''(t) for t in [0, duration()].
class Trajectory {
 public:
  virtual ~Trajectory() = default;
  /// Number of coordinates of X_d.
  virtual int num_coordinates() const = 0;
  /// End of the defined motion [s].
  virtual double duration() const = 0;
  /// Writes X_d(t), X_d'(t), X_d''(t) (each num_coordinates()). Allocates nothing.
  /// @throws std::invalid_argument if an output has the wrong size.
  virtual void evaluate(double t, Eigen::Ref<Eigen::VectorXd> X, Eigen::Ref<Eigen::VectorXd> Xd,
                        Eigen::Ref<Eigen::VectorXd> Xdd) const = 0;
  /// Times in (0, duration()) where X_d'' jumps (the paper's path switches from
  /// acceleration to deceleration); the simulator stops and restarts the integrator there.
  virtual std::vector<double> breakpoints() const { return {}; }
};

using TrajectoryPtr = std::shared_ptr<const Trajectory>;

/// The paper's path of the end-effector (Eqs. 29-30), for one body (6 coordinates):
/// with T = duration, theta(t) = 4 pi t^2 / T^2 for t <= T/2 and 4 pi (t - T)^2 / T^2 after,
///   x = cx + radius cos(theta),  y = cy +- radius sin(theta)  (+ before T/2, - after),
///   z = cz,  psi = rotation_amplitude sin(10 pi t / T),  theta = phi = 0.
/// With T = 20 s this is exactly Eqs. 29-30: one turn from rest to rest with constant angular
/// acceleration pi/50 rad/s^2 and then the same deceleration (X'' jumps at T/2), and
/// psi_C = 0.03 sin(pi t / 2) for the rotational variant.
struct CirclePathSettings {
  double radius = 0.05;                                       ///< [m]
  Eigen::Vector3d center = Eigen::Vector3d(0.0, 0.0, -0.45);  ///< [m]
  double duration = 20.0;                                     ///< T [s]
  double rotation_amplitude = 0.0;  ///< psi amplitude [rad] (0.03: Eq. 29)
  /// theta = 2 pi t / T instead (constant speed, X' never zero): the circle as a regular
  /// geometric path X(s), s in [0, T], for time-optimal retiming (docs/retime.md).
  bool uniform = false;
};

class CirclePath final : public Trajectory {
 public:
  /// @throws std::invalid_argument for a non-positive duration, negative radius or NaN.
  explicit CirclePath(const CirclePathSettings& settings);
  int num_coordinates() const override { return 6; }
  double duration() const override { return settings_.duration; }
  void evaluate(double t, Eigen::Ref<Eigen::VectorXd> X, Eigen::Ref<Eigen::VectorXd> Xd,
                Eigen::Ref<Eigen::VectorXd> Xdd) const override;
  std::vector<double> breakpoints() const override {
    if (settings_.uniform) return {};
    return {0.5 * settings_.duration};
  }

 private:
  CirclePathSettings settings_;
};

/// One body held at a fixed pose (6 coordinates; X' = X'' = 0).
class FixedPose final : public Trajectory {
 public:
  FixedPose(const Eigen::Matrix<double, 6, 1>& pose, double duration);
  int num_coordinates() const override { return 6; }
  double duration() const override { return duration_; }
  void evaluate(double t, Eigen::Ref<Eigen::VectorXd> X, Eigen::Ref<Eigen::VectorXd> Xd,
                Eigen::Ref<Eigen::VectorXd> Xdd) const override;

 private:
  Eigen::Matrix<double, 6, 1> pose_;
  double duration_;
};

/// One body that follows another body's horizontal motion (the paper's Figs. 13-14):
/// x = scale x_leader + offset_x, y = scale y_leader + offset_y, z = offset_z, zero angles.
class FollowHorizontal final : public Trajectory {
 public:
  /// @throws std::invalid_argument if the leader does not have 6 coordinates.
  FollowHorizontal(TrajectoryPtr leader, double scale, const Eigen::Vector3d& offset);
  int num_coordinates() const override { return 6; }
  double duration() const override { return leader_->duration(); }
  void evaluate(double t, Eigen::Ref<Eigen::VectorXd> X, Eigen::Ref<Eigen::VectorXd> Xd,
                Eigen::Ref<Eigen::VectorXd> Xdd) const override;
  std::vector<double> breakpoints() const override { return leader_->breakpoints(); }

 private:
  TrajectoryPtr leader_;
  double scale_;
  Eigen::Vector3d offset_;
};

/// The coordinates of several trajectories one after the other (e.g. one per body, in the
/// order of the robot's bodies). Duration: the shortest part's; breakpoints: all parts'.
class StackedTrajectory final : public Trajectory {
 public:
  /// @throws std::invalid_argument for an empty list or a null part.
  explicit StackedTrajectory(std::vector<TrajectoryPtr> parts);
  int num_coordinates() const override { return num_coordinates_; }
  double duration() const override;
  void evaluate(double t, Eigen::Ref<Eigen::VectorXd> X, Eigen::Ref<Eigen::VectorXd> Xd,
                Eigen::Ref<Eigen::VectorXd> Xdd) const override;
  std::vector<double> breakpoints() const override;

 private:
  std::vector<TrajectoryPtr> parts_;
  int num_coordinates_ = 0;
};

/// Boundary condition of an interpolating cubic spline.
enum class SplineBoundary {
  kNatural,  ///< X'' = 0 at both ends
  kClamped,  ///< X' = 0 at both ends (the motion starts and ends at rest)
};

/// "natural" / "clamped". @throws std::invalid_argument for anything else.
SplineBoundary parse_spline_boundary(const std::string& name);

/// A trajectory given by samples X(t_k): per coordinate the interpolating cubic spline
/// (C^2, so X'' is continuous and the feedforward torques have no jumps). Outside
/// [t_0, t_N] the end polynomials are extended.
class SplineTrajectory final : public Trajectory {
 public:
  /// t: N >= 2 strictly increasing finite times with t_0 = 0; X: N x n samples.
  /// @throws std::invalid_argument (message names what is wrong and where).
  SplineTrajectory(const Eigen::Ref<const Eigen::VectorXd>& t,
                   const Eigen::Ref<const Eigen::MatrixXd>& X,
                   SplineBoundary boundary = SplineBoundary::kNatural);
  int num_coordinates() const override { return static_cast<int>(values_.cols()); }
  double duration() const override { return times_(times_.size() - 1); }
  void evaluate(double t, Eigen::Ref<Eigen::VectorXd> X, Eigen::Ref<Eigen::VectorXd> Xd,
                Eigen::Ref<Eigen::VectorXd> Xdd) const override;

 private:
  Eigen::VectorXd times_;
  Eigen::MatrixXd values_;        // N x n
  Eigen::MatrixXd second_diffs_;  // N x n: the spline's X'' at the knots
};

/// Reads samples for a SplineTrajectory from a CSV file: one row per sample, "t, X_1, ...,
/// X_n"; blank lines and lines starting with '#' are skipped; a first row that is not
/// numeric is a header and skipped. @throws std::invalid_argument "read_trajectory_csv
/// fails: <file>:<line>: ..." for unreadable files, ragged rows or non-numbers.
std::shared_ptr<SplineTrajectory> read_trajectory_csv(const std::string& path,
                                                      SplineBoundary boundary);

/// How the middle platform moves on the paper's path of a dual-stage robot.
enum class MiddleMotion {
  kFixed,   ///< held at `middle_offset` with zero angles (the paper's section 7)
  kFollow,  ///< x, y = middle_scale * (C's x, y) + offset x, y; z = offset z (Figs. 13-14)
  kUser,    ///< given by `middle_trajectory` (6 coordinates)
};

/// The paper's path for a robot (Python: cablerobot.paper_path).
struct PaperPathSettings {
  bool rotation = false;  ///< add psi_C = 0.03 sin(pi t / 2) (Eqs. 29-30)
  MiddleMotion middle = MiddleMotion::kFixed;
  Eigen::Vector3d middle_offset = Eigen::Vector3d(0.0, 0.0, -0.20);
  double middle_scale = 1.0;
  TrajectoryPtr middle_trajectory;  ///< for MiddleMotion::kUser
  double duration = 20.0;
  double radius = 0.05;
  Eigen::Vector3d center = Eigen::Vector3d(0.0, 0.0, -0.45);
  /// The circle at constant speed (CirclePathSettings::uniform): a geometric path to retime.
  bool uniform = false;
};

/// "fixed" / "follow" / "user". @throws std::invalid_argument for anything else.
MiddleMotion parse_middle_motion(const std::string& name);

/// The paper's path on `robot`: its end-effector body follows CirclePath; with two bodies
/// the other one (the middle platform) moves as `settings.middle` says.
/// @throws std::invalid_argument for robots with more than two bodies, or a user middle
///         trajectory that is missing or does not have 6 coordinates.
TrajectoryPtr make_paper_path(const Robot& robot, const PaperPathSettings& settings);

}  // namespace cablerobot
