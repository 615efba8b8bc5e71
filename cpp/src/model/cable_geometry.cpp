#include "cablerobot/model/cable_geometry.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "cablerobot/model/route_pulley.hpp"
#include "cablerobot/model/segment_distance.hpp"

namespace cablerobot {

void waypoint_positions(const RobotDescription& description,
                        const Eigen::Ref<const Eigen::VectorXd>& X,
                        std::vector<Eigen::Vector3d>& points) {
  std::size_t k = 0;
  // Waypoints come cable by cable; consecutive ones are often on the same body, so the
  // rotation is computed once per run of waypoints on one body.
  int rotated_body = kGround;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  for (const Cable& cable : description.cables) {
    for (const Waypoint& waypoint : cable.route) {
      if (k >= points.size())
        throw std::invalid_argument("waypoint_positions fails: points has too few entries");
      if (waypoint.body == kGround) {
        points[k++] = waypoint.position;
        continue;
      }
      const auto pose = X.segment<6>(6 * waypoint.body);
      if (waypoint.body != rotated_body) {
        R = (Eigen::AngleAxisd(pose(5), Eigen::Vector3d::UnitZ()) *
             Eigen::AngleAxisd(pose(4), Eigen::Vector3d::UnitY()) *
             Eigen::AngleAxisd(pose(3), Eigen::Vector3d::UnitX()))
                .toRotationMatrix();
        rotated_body = waypoint.body;
      }
      points[k++] = pose.head<3>() + R * waypoint.position;
    }
  }
  // After the waypoints, the points where pulleys with a radius hand the cable to its free
  // parts (model/route_pulley.hpp), so the segments compared are the real free ones.
  std::size_t first = 0;
  for (const Cable& cable : description.cables) {
    const auto touch = static_cast<std::size_t>(cable_touch_point_count(cable));
    if (touch > 0) {
      if (k + touch > points.size())
        throw std::invalid_argument("waypoint_positions fails: points has too few entries");
      cable_touch_points(cable, &points[first], &points[k]);
      k += touch;
    }
    first += cable.route.size();
  }
}

namespace {

bool same_waypoint(const Waypoint& a, const Waypoint& b) {
  return a.body == b.body && (a.position - b.position).norm() <= 1e-12;
}

}  // namespace

CableInterference::CableInterference(const RobotDescription& description) {
  struct Segment {
    int p0, p1, cable, index;
    const Waypoint* w0;
    const Waypoint* w1;
  };
  std::vector<Segment> segments;
  int point = 0, touch = 0;
  for (const Cable& cable : description.cables) point += static_cast<int>(cable.route.size());
  touch = point;  // the pulleys' touch points follow the waypoints (waypoint_positions)
  point = 0;
  for (int c = 0; c < static_cast<int>(description.cables.size()); ++c) {
    const Cable& cable = description.cables[c];
    const auto& route = cable.route;
    // A segment starts at the out point of a pulley at its first waypoint and ends at the in
    // point of a pulley at its second (cable_touch_points' order: winch first, then inner).
    std::vector<int> in_slot(route.size(), -1), out_slot(route.size(), -1);
    if (cable.pulley && cable.pulley->radius > 0.0) {
      out_slot[0] = touch + 1;
      touch += 2;
    }
    for (const RoutePulley& p : cable.route_pulleys) {
      if (!(p.radius > 0.0)) continue;
      in_slot[p.waypoint] = touch;
      out_slot[p.waypoint] = touch + 1;
      touch += 2;
    }
    for (int s = 0; s + 1 < static_cast<int>(route.size()); ++s) {
      const int p0 = out_slot[s] >= 0 ? out_slot[s] : point + s;
      const int p1 = in_slot[s + 1] >= 0 ? in_slot[s + 1] : point + s + 1;
      segments.push_back({p0, p1, c, s, &route[s], &route[s + 1]});
    }
    point += static_cast<int>(route.size());
  }
  num_points_ = touch;
  for (std::size_t i = 0; i < segments.size(); ++i) {
    for (std::size_t j = i + 1; j < segments.size(); ++j) {
      const Segment& a = segments[i];
      const Segment& b = segments[j];
      if (same_waypoint(*a.w0, *b.w0) || same_waypoint(*a.w0, *b.w1) ||
          same_waypoint(*a.w1, *b.w0) || same_waypoint(*a.w1, *b.w1))
        continue;
      pairs_.push_back({a.p0, a.p1, b.p0, b.p1, a.cable, b.cable, a.index, b.index});
    }
  }
}

CableClearance CableInterference::closest(const std::vector<Eigen::Vector3d>& points) const {
  if (static_cast<int>(points.size()) != num_points_)
    throw std::invalid_argument(
        "CableInterference::closest fails: " + std::to_string(points.size()) +
        " points, expected " + std::to_string(num_points_));
  CableClearance best;
  for (const Pair& pair : pairs_) {
    const double d =
        segment_segment_distance(points[pair.a0], points[pair.a1], points[pair.b0], points[pair.b1])
            .distance;
    if (d < best.distance) {
      best.distance = d;
      best.cable_a = pair.cable_a;
      best.cable_b = pair.cable_b;
      best.segment_a = pair.segment_a;
      best.segment_b = pair.segment_b;
    }
  }
  return best;
}

std::vector<CableContact> CableInterference::contacts(const std::vector<Eigen::Vector3d>& points,
                                                      double max_distance) const {
  if (static_cast<int>(points.size()) != num_points_)
    throw std::invalid_argument(
        "CableInterference::contacts fails: " + std::to_string(points.size()) +
        " points, expected " + std::to_string(num_points_));
  if (std::isnan(max_distance))
    throw std::invalid_argument("CableInterference::contacts fails: max_distance is NaN");
  std::vector<CableContact> found;
  for (const Pair& pair : pairs_) {
    const Eigen::Vector3d& p0 = points[pair.a0];
    const Eigen::Vector3d& p1 = points[pair.a1];
    const Eigen::Vector3d& q0 = points[pair.b0];
    const Eigen::Vector3d& q1 = points[pair.b1];
    const SegmentDistance d = segment_segment_distance(p0, p1, q0, q1);
    if (!(d.distance < max_distance)) continue;
    CableContact c;
    c.distance = d.distance;
    c.cable_a = pair.cable_a;
    c.cable_b = pair.cable_b;
    c.segment_a = pair.segment_a;
    c.segment_b = pair.segment_b;
    c.point_a = p0 + d.s * (p1 - p0);
    c.point_b = q0 + d.u * (q1 - q0);
    found.push_back(c);
  }
  std::stable_sort(found.begin(), found.end(), [](const CableContact& a, const CableContact& b) {
    return a.distance < b.distance;
  });
  return found;
}

}  // namespace cablerobot
