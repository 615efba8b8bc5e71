// Orientation of a moving body by roll-pitch-yaw angles (docs/model.md).
//
// Angles a = [psi, theta, phi] (roll about x, pitch about y, yaw about z, rad) with
//   R(a) = Rz(phi) Ry(theta) Rx(psi)          (body frame -> world frame),
// and the body-frame angular velocity omega = P(a) a' (paper Eq. 2) with
//   P = [[1, 0, -s(theta)], [0, c(psi), s(psi) c(theta)], [0, -s(psi), c(psi) c(theta)]].
// P is singular at gimbal lock, cos(theta) = 0.
#pragma once

#include <Eigen/Core>
#include <cmath>

namespace cablerobot {

/// Cross-product matrix [v]x, with [v]x w = v x w.
inline Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return s;
}

/// Rotation matrix R = Rz(phi) Ry(theta) Rx(psi) of angles [psi, theta, phi] (3 x 3).
inline Eigen::Matrix3d rotation_matrix(const Eigen::Vector3d& angles) {
  const double cps = std::cos(angles.x()), sps = std::sin(angles.x());
  const double cth = std::cos(angles.y()), sth = std::sin(angles.y());
  const double cph = std::cos(angles.z()), sph = std::sin(angles.z());
  Eigen::Matrix3d r;
  r << cph * cth, cph * sth * sps - sph * cps, cph * sth * cps + sph * sps, sph * cth,
      sph * sth * sps + cph * cps, sph * sth * cps - cph * sps, -sth, cth * sps, cth * cps;
  return r;
}

/// P(psi, theta) with body-frame angular velocity omega = P [psi', theta', phi'] (3 x 3).
inline Eigen::Matrix3d angular_velocity_matrix(const Eigen::Vector3d& angles) {
  const double cps = std::cos(angles.x()), sps = std::sin(angles.x());
  const double cth = std::cos(angles.y()), sth = std::sin(angles.y());
  Eigen::Matrix3d p;
  p << 1.0, 0.0, -sth, 0.0, cps, sps * cth, 0.0, -sps, cps * cth;
  return p;
}

/// dP/dt along the angle rates [psi', theta', phi'] (3 x 3).
inline Eigen::Matrix3d angular_velocity_matrix_rate(const Eigen::Vector3d& angles,
                                                    const Eigen::Vector3d& rates) {
  const double cps = std::cos(angles.x()), sps = std::sin(angles.x());
  const double cth = std::cos(angles.y()), sth = std::sin(angles.y());
  const double dps = rates.x(), dth = rates.y();
  Eigen::Matrix3d pd;
  pd << 0.0, 0.0, -cth * dth, 0.0, -sps * dps, cps * cth * dps - sps * sth * dth, 0.0, -cps * dps,
      -sps * cth * dps - cps * sth * dth;
  return pd;
}

}  // namespace cablerobot
