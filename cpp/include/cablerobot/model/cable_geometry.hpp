// The cable geometry of a pose: waypoint positions and the interference of cable segments.
#pragma once

#include <Eigen/Core>
#include <array>
#include <limits>
#include <vector>

#include "cablerobot/model/robot_description.hpp"

namespace cablerobot {

/// World positions of every waypoint at X, cable by cable (route order), for a body pose
/// [x, y, z, psi, theta, phi] with R = Rz(phi) Ry(theta) Rx(psi): p = x_body + R p_local;
/// ground points as given; then, cable by cable, the points where its pulleys with a radius
/// hand it to its free parts (model/route_pulley.hpp cable_touch_points, docs/pulleys.md).
/// `points` must have CableInterference::num_points() entries. Allocates nothing.
void waypoint_positions(const RobotDescription& description,
                        const Eigen::Ref<const Eigen::VectorXd>& X,
                        std::vector<Eigen::Vector3d>& points);

/// The closest pair of cable segments that share no waypoint.
struct CableClearance {
  double distance = std::numeric_limits<double>::infinity();  ///< [m]; inf if no pair exists
  int cable_a = -1, cable_b = -1;      ///< cables of the closest pair (cable_a <= cable_b)
  int segment_a = -1, segment_b = -1;  ///< segment index within each cable's route
};

/// One compared segment pair with its distance and closest points (for reports and plots).
struct CableContact {
  double distance = std::numeric_limits<double>::infinity();  ///< [m]
  int cable_a = -1, cable_b = -1;                     ///< cables of the pair (cable_a <= cable_b)
  int segment_a = -1, segment_b = -1;                 ///< segment index within each cable's route
  Eigen::Vector3d point_a = Eigen::Vector3d::Zero();  ///< closest point on segment a [m]
  Eigen::Vector3d point_b = Eigen::Vector3d::Zero();  ///< closest point on segment b [m]
};

/// Minimum distance between cable segments. Two segments are compared unless they share a
/// waypoint: the same body (or the ground) and the same point on it, so that cables meeting
/// at a common anchor or pulley are not reported as touching there. Non-adjacent segments
/// of one cable are compared too.
class CableInterference {
 public:
  explicit CableInterference(const RobotDescription& description);
  /// Number of segment pairs compared.
  int num_pairs() const { return static_cast<int>(pairs_.size()); }
  /// Number of waypoints plus the pulleys' touch points (the size of the `points` argument):
  /// a segment at a pulley with a radius ends at its touch point, not at the waypoint.
  int num_points() const { return num_points_; }
  /// The closest pair at the given waypoint positions (waypoint_positions). Allocates nothing.
  CableClearance closest(const std::vector<Eigen::Vector3d>& points) const;
  /// Every compared pair closer than `max_distance` [m] (all of them for +inf), nearest
  /// first: the same pairs and distances as closest() compares, with the closest points.
  /// Allocates (for reports and figures, not for the control loop).
  std::vector<CableContact> contacts(const std::vector<Eigen::Vector3d>& points,
                                     double max_distance) const;

 private:
  struct Pair {
    int a0, a1, b0, b1;  // point indices of the two segments
    int cable_a, cable_b, segment_a, segment_b;
  };
  std::vector<Pair> pairs_;
  int num_points_ = 0;
};

}  // namespace cablerobot
