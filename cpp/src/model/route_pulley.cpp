// A pulley at an inner waypoint (equations in cablerobot/model/route_pulley.hpp).
#include "cablerobot/model/route_pulley.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <string>

#include "cablerobot/base/format.hpp"

namespace cablerobot {
namespace {

constexpr double kTwoPi = 6.283185307179586476925286766559;
constexpr double kMinSine = 1e-12;

// The unit in-plane direction -g / |g| and its rate, from g and g'.
void away(const Eigen::Vector3d& g, const Eigen::Vector3d& gd, Eigen::Vector3d& w,
          Eigen::Vector3d& wd) {
  const double n = g.norm();
  const Eigen::Vector3d gh = g / n;
  w = -gh;
  wd = -(gd - gh * gh.dot(gd)) / n;
}

}  // namespace

RoutePulleyKinematics route_pulley(const Eigen::Vector3d& P, const Eigen::Vector3d& C,
                                   const Eigen::Vector3d& N, const Eigen::Vector3d& Pd,
                                   const Eigen::Vector3d& Cd, const Eigen::Vector3d& Nd,
                                   double radius) {
  const double r = radius;
  const Eigen::Vector3d q1 = P - C, q2 = N - C;
  const double d1 = q1.norm(), d2 = q2.norm();
  if (!(d1 > r) || !(d2 > r) || !(d1 > 0.0) || !(d2 > 0.0)) {
    throw PulleyPoseError("route pulley: the " + std::string(d1 > r ? "next" : "previous") +
                          " point is " + format_number(d1 > r ? d2 : d1) +
                          " m from the pulley centre, inside or on the pulley circle (limit > " +
                          format_number(r) + " m, the radius): the cable has no tangent");
  }
  const Eigen::Vector3d a = q1 / d1, b = q2 / d2;
  const Eigen::Vector3d axb = a.cross(b);
  const double s = axb.norm();
  if (!(s > kMinSine)) {
    throw PulleyPoseError(
        "route pulley: the previous point, the centre and the next point are on one line (sine "
        "of their angle " +
        format_number(s) + ", limit > 1e-12): the plane of the wrap is undefined");
  }
  const double c = a.dot(b);
  const Eigen::Vector3d q1d = Pd - Cd, q2d = Nd - Cd;
  const double d1d = a.dot(q1d), d2d = b.dot(q2d);
  const Eigen::Vector3d ad = (q1d - a * d1d) / d1, bd = (q2d - b * d2d) / d2;
  const double cd = ad.dot(b) + a.dot(bd);
  Eigen::Vector3d w1, w1d, w2, w2d;
  away(b - c * a, bd - cd * a - c * ad, w1, w1d);
  away(a - c * b, ad - cd * b - c * bd, w2, w2d);
  const double t1 = std::sqrt((d1 - r) * (d1 + r)), t2 = std::sqrt((d2 - r) * (d2 + r));
  const double phi = std::atan2(s, c);
  const double alpha1 = std::atan2(t1, r), alpha2 = std::atan2(t2, r);

  RoutePulleyKinematics k;
  k.normal = axb / s;
  k.wrap = kTwoPi - phi - alpha1 - alpha2;
  k.in_length = t1;
  k.out_length = t2;
  k.length = t1 + r * k.wrap + t2;
  k.in_point = C + r * ((r / d1) * a + (t1 / d1) * w1);
  k.out_point = C + r * ((r / d2) * b + (t2 / d2) * w2);
  k.in_direction = -(t1 / d1) * a + (r / d1) * w1;
  k.out_direction = (t2 / d2) * b - (r / d2) * w2;
  // (t/d)' = d' r^2 / (t d^2), (r/d)' = -r d' / d^2, phi' = -c'/s, alpha' = r d' / (t d).
  const double ratio1d = d1d * r * r / (t1 * d1 * d1), ratio2d = d2d * r * r / (t2 * d2 * d2);
  k.in_direction_rate = -ratio1d * a - (t1 / d1) * ad - (r * d1d / (d1 * d1)) * w1 + (r / d1) * w1d;
  k.out_direction_rate = ratio2d * b + (t2 / d2) * bd + (r * d2d / (d2 * d2)) * w2 - (r / d2) * w2d;
  k.wrap_rate = cd / s - r * d1d / (t1 * d1) - r * d2d / (t2 * d2);
  return k;
}

int cable_touch_point_count(const Cable& cable) {
  int count = cable.pulley && cable.pulley->radius > 0.0 ? 2 : 0;
  for (const RoutePulley& p : cable.route_pulleys) count += p.radius > 0.0 ? 2 : 0;
  return count;
}

void cable_touch_points(const Cable& cable, const Eigen::Vector3d* route_points,
                        Eigen::Vector3d* out) {
  int j = 0;
  if (cable.pulley && cable.pulley->radius > 0.0) {
    // The leave point does not depend on the swivel's reference direction: any normal will do.
    const Eigen::Vector3d a = cable.pulley->axis.normalized();
    Eigen::Index least = 0;
    a.cwiseAbs().minCoeff(&least);
    const Eigen::Vector3d e = Eigen::Vector3d::Unit(least);
    const SwivelPulley pulley(route_points[0], a, a, (e - e.dot(a) * a).normalized(),
                              cable.pulley->radius);
    out[j++] = route_points[0];
    out[j++] = pulley.evaluate(route_points[1]).leave_point;
  }
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  for (const RoutePulley& p : cable.route_pulleys) {
    if (!(p.radius > 0.0)) continue;
    const int w = p.waypoint;
    const RoutePulleyKinematics k = route_pulley(route_points[w - 1], route_points[w],
                                                 route_points[w + 1], zero, zero, zero, p.radius);
    out[j++] = k.in_point;
    out[j++] = k.out_point;
  }
}

}  // namespace cablerobot
