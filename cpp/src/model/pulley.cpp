// The swivelling pulley's kinematics (equations in cablerobot/model/pulley.hpp).
#include "cablerobot/model/pulley.hpp"

#include <Eigen/Geometry>
#include <cmath>

#include "cablerobot/base/format.hpp"

namespace cablerobot {
namespace {

constexpr double kUnitTolerance = 1e-9;
constexpr double kTwoPi = 6.283185307179586476925286766559;

void require_finite(const Eigen::Vector3d& v, const char* name) {
  if (!v.allFinite()) {
    throw std::invalid_argument(std::string("SwivelPulley: ") + name + " must be finite, got [" +
                                format_number(v.x()) + ", " + format_number(v.y()) + ", " +
                                format_number(v.z()) + "]");
  }
}

void require_unit(const Eigen::Vector3d& v, const char* name) {
  require_finite(v, name);
  const double norm = v.norm();
  if (!(std::abs(norm - 1.0) <= kUnitTolerance)) {
    throw std::invalid_argument(std::string("SwivelPulley: ") + name +
                                " must be a unit vector (norm 1 within 1e-9), got norm " +
                                format_number(norm, 12));
  }
}

}  // namespace

SwivelPulley::SwivelPulley(const Eigen::Vector3d& entry_point, const Eigen::Vector3d& axis,
                           const Eigen::Vector3d& entry_tangent, const Eigen::Vector3d& reference,
                           double radius)
    : entry_point_(entry_point),
      axis_(axis),
      entry_tangent_(entry_tangent),
      reference_(reference),
      radius_(radius) {
  require_finite(entry_point, "entry_point");
  require_unit(axis, "axis");
  require_unit(entry_tangent, "entry_tangent");
  require_unit(reference, "reference");
  const double along = entry_tangent.dot(axis);
  if (!(std::abs(std::abs(along) - 1.0) <= kUnitTolerance)) {
    throw std::invalid_argument(
        "SwivelPulley: entry_tangent must be +axis or -axis (the cable enters along the swivel "
        "axis), got entry_tangent . axis = " +
        format_number(along, 12));
  }
  const double normal = reference.dot(axis);
  if (!(std::abs(normal) <= kUnitTolerance)) {
    throw std::invalid_argument(
        "SwivelPulley: reference must be normal to the axis (within 1e-9), got reference . "
        "axis = " +
        format_number(normal, 12));
  }
  if (!std::isfinite(radius) || radius < 0.0) {
    throw std::invalid_argument("SwivelPulley: radius must be finite and >= 0 m, got " +
                                format_number(radius));
  }
  reference_normal_ = axis_.cross(reference_);
}

PulleyKinematics SwivelPulley::evaluate(const Eigen::Vector3d& p) const {
  if (!p.allFinite()) {
    throw std::invalid_argument("SwivelPulley::evaluate: p must be finite, got [" +
                                format_number(p.x()) + ", " + format_number(p.y()) + ", " +
                                format_number(p.z()) + "]");
  }
  const double r = radius_;
  const Eigen::Vector3d q = p - entry_point_;
  const double z = q.dot(axis_);
  const Eigen::Vector3d q_perp = q - z * axis_;
  const double rho = q_perp.norm();
  const double axis_limit = 1e-12 * (q.norm() + r);
  if (!(rho > axis_limit)) {
    throw PulleyPoseError("swivel pulley: the cable point is " + format_number(rho) +
                          " m from the swivel axis (limit > " + format_number(axis_limit) +
                          " m): the swivel angle is undefined");
  }
  const Eigen::Vector3d u = q_perp / rho;
  const Eigen::Vector3d& s = entry_tangent_;
  const double x = rho - r;
  const double y = s.dot(q);
  const double d2 = x * x + y * y;
  const double d = std::sqrt(d2);

  PulleyKinematics k;
  k.swivel = std::atan2(q.dot(reference_normal_), q.dot(reference_));
  k.dswivel_dp = axis_.cross(u) / rho;
  if (r == 0.0) {
    // The point model, bit for bit: the cable runs straight from A to p.
    k.centre = entry_point_;
    k.leave_point = entry_point_;
    k.free_length = q.norm();
    k.direction = q / k.free_length;
    k.wrap = std::atan2(x, y);  // in [0, pi] since x = rho > 0
  } else {
    if (!(d > r)) {
      throw PulleyPoseError("swivel pulley: the cable point is " + format_number(d) +
                            " m from the pulley centre, inside or on the pulley circle (limit > " +
                            format_number(r) + " m, the radius): the cable has no tangent");
    }
    const double f = std::sqrt((d - r) * (d + r));
    // beta = atan2(x, y) + atan2(r, f) = arg((y + i x)(f + i r)), as (y + i x) =
    // (f - i r) exp(i beta) with |y + i x| = |f - i r| = d: one atan2, no cos or sin.
    const double cb = (y * f - x * r) / d2, sb = (x * f + y * r) / d2;
    double beta = std::atan2(sb, cb);
    if (beta < 0.0) beta += kTwoPi;
    k.wrap = beta;
    k.centre = entry_point_ + r * u;
    k.leave_point = k.centre + r * (-cb * u + sb * s);
    k.free_length = f;
    k.direction = sb * u + cb * s;
  }
  k.length = r * k.wrap + k.free_length;
  k.dlength_dp = k.direction;
  const double rf = r == 0.0 ? 0.0 : r / k.free_length;
  k.dwrap_dp = (y * u - x * s - rf * (x * u + y * s)) / d2;
  const Eigen::Vector3d n = axis_.cross(u);
  const double cos_wrap = r == 0.0 ? 1.0 : s.dot(k.direction);  // e . s = cos(beta)
  k.ddirection_dp =
      (Eigen::Matrix3d::Identity() - k.direction * k.direction.transpose()) / k.free_length -
      (r * (1.0 - cos_wrap) / (k.free_length * rho)) * n * n.transpose();
  return k;
}

}  // namespace cablerobot
