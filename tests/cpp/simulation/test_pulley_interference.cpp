// Cable interference on the real free segments (docs/pulleys.md): with pulleys of a radius the
// monitor compares the straight parts between the pulleys' touch points, which are the model's
// Robot::free_segments; its distances against a dense search over those segments made here.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "cablerobot/model/cable_geometry.hpp"
#include "cablerobot/model/robot_file.hpp"

namespace cablerobot {
namespace {

using Eigen::Vector3d;
using Eigen::VectorXd;

// dual_stage with 25 mm winch pulleys on cables 1-6 and pulleys on C at cables 7-12.
Robot with_pulleys(double radius) {
  RobotDescription d = load_robot("dual_stage").description();
  for (std::size_t k = 0; k < d.cables.size(); ++k) {
    if (d.cables[k].route.size() > 2) {
      d.cables[k].route_pulleys.push_back(RoutePulley{1, radius});
    } else {
      d.cables[k].pulley = CablePulley{radius, Vector3d(0.0, 0.0, k % 2 ? 1.0 : -1.0)};
    }
  }
  return Robot(d);
}

// min |a(s) - b(u)| over a 400 x 400 grid of the two segments' parameters.
double grid_distance(const Vector3d& a0, const Vector3d& a1, const Vector3d& b0,
                     const Vector3d& b1) {
  double best = std::numeric_limits<double>::infinity();
  const int n = 400;
  for (int i = 0; i <= n; ++i) {
    const Vector3d a = a0 + (a1 - a0) * (static_cast<double>(i) / n);
    for (int j = 0; j <= n; ++j)
      best = std::min(best, (a - b0 - (b1 - b0) * (double(j) / n)).norm());
  }
  return best;
}

TEST(PulleyInterference, TheMonitorComparesTheFreeSegments) {
  const Robot robot = with_pulleys(0.025);
  const CableInterference interference(robot.description());
  int waypoints = 0;
  for (const Cable& c : robot.description().cables) waypoints += static_cast<int>(c.route.size());
  EXPECT_EQ(interference.num_points(), waypoints + 2 * 12);
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 3; ++trial) {
    VectorXd X = robot.home();
    for (int i = 0; i < X.size(); ++i) X(i) += (i % 6 < 3 ? 0.03 : 0.2) * u(rng);
    std::vector<Vector3d> points(static_cast<std::size_t>(interference.num_points()));
    waypoint_positions(robot.description(), X, points);
    const auto segments = robot.free_segments(X);
    const auto contacts = interference.contacts(points, std::numeric_limits<double>::infinity());
    ASSERT_FALSE(contacts.empty());
    double largest_shift = 0.0;
    for (const CableContact& c : contacts) {
      const auto& sa = segments[c.cable_a];
      const auto& sb = segments[c.cable_b];
      const Vector3d a0 = sa.col(2 * c.segment_a), a1 = sa.col(2 * c.segment_a + 1);
      const Vector3d b0 = sb.col(2 * c.segment_b), b1 = sb.col(2 * c.segment_b + 1);
      // the contact points lie on the model's free segments
      EXPECT_LT((c.point_a - a0).cross(a1 - a0).norm() / (a1 - a0).norm(), 1e-12);
      EXPECT_LT((c.point_b - b0).cross(b1 - b0).norm() / (b1 - b0).norm(), 1e-12);
      const double grid = grid_distance(a0, a1, b0, b1);
      EXPECT_LE(c.distance, grid + 1e-12);
      EXPECT_GT(c.distance, grid - 0.01 * std::max((a1 - a0).norm(), (b1 - b0).norm()));
      largest_shift =
          std::max(largest_shift, (a0 - robot.cable_points(X)[c.cable_a].col(c.segment_a)).norm());
    }
    EXPECT_GT(largest_shift, 0.01);  // the free segments are not the waypoints' segments
    EXPECT_EQ(interference.closest(points).distance, contacts.front().distance);
  }
}

TEST(PulleyInterference, WithoutPulleysTheWaypointsAsBefore) {
  const Robot robot = load_robot("dual_stage");
  const CableInterference interference(robot.description());
  int waypoints = 0;
  for (const Cable& c : robot.description().cables) waypoints += static_cast<int>(c.route.size());
  EXPECT_EQ(interference.num_points(), waypoints);
}

}  // namespace
}  // namespace cablerobot
