// Distance between two straight segments in 3-D (cable interference).
#pragma once

#include <Eigen/Core>

namespace cablerobot {

/// Closest points of two segments: p(s) = p0 + s (p1 - p0), q(u) = q0 + u (q1 - q0).
struct SegmentDistance {
  double distance = 0.0;  ///< min over s, u in [0, 1] of ||p(s) - q(u)|| [m]
  double s = 0.0;         ///< parameter of the closest point on the first segment
  double u = 0.0;         ///< parameter of the closest point on the second segment
};

/// Minimum distance between the segments [p0, p1] and [q0, q1] (Ericson, Real-Time Collision
/// Detection, 5.1.9): minimises ||p(s) - q(u)||^2 over the unit square, with the parallel
/// and the degenerate (zero-length) cases handled explicitly, so it is exact to rounding for
/// every input, crossing and parallel segments included. Allocates nothing.
SegmentDistance segment_segment_distance(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                                         const Eigen::Vector3d& q0, const Eigen::Vector3d& q1);

}  // namespace cablerobot
