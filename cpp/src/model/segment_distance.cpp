#include "cablerobot/model/segment_distance.hpp"

#include <algorithm>
#include <cmath>

namespace cablerobot {
namespace {

double clamp01(double v) { return std::min(1.0, std::max(0.0, v)); }

}  // namespace

SegmentDistance segment_segment_distance(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                                         const Eigen::Vector3d& q0, const Eigen::Vector3d& q1) {
  const Eigen::Vector3d d1 = p1 - p0;
  const Eigen::Vector3d d2 = q1 - q0;
  const Eigen::Vector3d r = p0 - q0;
  const double a = d1.squaredNorm();
  const double e = d2.squaredNorm();
  const double f = d2.dot(r);
  // A segment counts as a point when its squared length is negligible against the scene.
  const double scale = std::max({a, e, r.squaredNorm(), 1e-300});
  const double tiny = 1e-28 * scale;

  double s = 0.0;
  double u = 0.0;
  if (a <= tiny && e <= tiny) {
    s = u = 0.0;
  } else if (a <= tiny) {
    s = 0.0;
    u = clamp01(f / e);
  } else {
    const double c = d1.dot(r);
    if (e <= tiny) {
      u = 0.0;
      s = clamp01(-c / a);
    } else {
      const double b = d1.dot(d2);
      const double denom = a * e - b * b;  // >= 0; zero for parallel segments
      // Parallel (or nearly): any s gives a closest pair; take s = 0 and let the clamping
      // below find the matching u (and correct s if u had to be clamped).
      s = (denom > 1e-14 * a * e) ? clamp01((b * f - c * e) / denom) : 0.0;
      u = (b * s + f) / e;
      if (u < 0.0) {
        u = 0.0;
        s = clamp01(-c / a);
      } else if (u > 1.0) {
        u = 1.0;
        s = clamp01((b - c) / a);
      }
    }
  }
  SegmentDistance out;
  out.s = s;
  out.u = u;
  out.distance = ((p0 + s * d1) - (q0 + u * d2)).norm();
  return out;
}

}  // namespace cablerobot
