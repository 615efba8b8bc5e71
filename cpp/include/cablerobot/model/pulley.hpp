// The swivelling pulley (Pott, "Cable-Driven Parallel Robots", 2018, sec. 7.4): exact
// kinematics of one cable that runs from the winch side into a pulley along its swivel axis,
// wraps the pulley and leaves it towards the next point p of the cable (docs/model.md,
// "Pulley kinematics (kernels)"). A geometric kernel: not yet used by Robot, routes or dynamics.
//
// Inputs (world coordinates, m; a caller on a moving body transforms them first):
//   A  entry point: where the cable enters the pulley, on the swivel axis (fixed in the frame or
//      body the pulley is mounted on). With r_p = 0 it is the point pulley of the point model.
//   a  unit swivel axis through A; the pulley swivels about it.
//   s  the entry tangent, +a or -a: the direction the cable runs in at A, coming from the
//      winch side into the pulley. It fixes the wrap sense.
//   e0 unit reference direction normal to a: the zero of the swivel angle.
//   r_p >= 0 the pulley radius (to the cable's centre line).
// Geometry, with q = p - A:
//   z = q . a,  q_perp = q - z a,  rho = |q_perp|  (distance of p from the swivel axis),
//   u = q_perp / rho  (the pulley plane is spanned by a and u and contains p),
//   swivel gamma = atan2(q . (a x e0), q . e0) in (-pi, pi]  (rad, positive about a),
//   centre M = A + r_p u  (the pulley swivels towards p),
//   in-plane coordinates of p relative to M along u and s:  x = rho - r_p,  y = s . q,
//   d = sqrt(x^2 + y^2) = |p - M| > r_p,  free length f = sqrt(d^2 - r_p^2),
//   wrap beta = atan2(x, y) + atan2(r_p, f), taken in [0, 2 pi)  (rad; the angle the cable
//      turns on the pulley from A, beta = 0 when p lies on the axis ahead of A),
//   leave point L = M + r_p (-cos(beta) u + sin(beta) s)  (the cable is tangent there),
//   unit free direction e = sin(beta) u + cos(beta) s = (p - L) / f,
//   length l = r_p beta + f  (m, from A to p; the winch-side part up to A is the caller's).
// Derivatives with respect to p (1/m for the angles, dimensionless for the length):
//   dl/dp = e  (the leave point slides along the circle, so only the free end counts),
//   dgamma/dp = (a x u) / rho,
//   dbeta/dp = [y u - x s - (r_p / f)(x u + y s)] / d^2,
//   de/dp = (I - e e^T) / f - r_p (1 - cos(beta)) / (f rho) n n^T,  n = a x u  (1/m; the leave
//      point moves along e with the wrap and along n with the swivel), for the Jacobian's rate
//      d/dt (dl/dp) = (de/dp) p'.
// Rates along a motion p(t) are the derivatives times p', e.g. l' = e . p'; Jacobians follow by
// the chain rule dp/dX.
// r_p = 0 is the point model exactly: M = L = A, l = f = |p - A|, e = (p - A) / |p - A|
// (computed so, bit for bit); beta is then the angle between s and e.
#pragma once

#include <Eigen/Core>
#include <stdexcept>
#include <string>

namespace cablerobot {

/// A pose where the pulley model has no solution: p on the swivel axis (the swivel angle is
/// undefined) or p inside or on the pulley circle (the cable has no tangent). A runtime_error,
/// not invalid_argument: the arguments are valid, the pose is one a motion reaches (like an
/// infeasible tension distribution). The message names the distance and its limit.
class PulleyPoseError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The kinematics of one cable over a swivelling pulley at one point p (see the header).
struct PulleyKinematics {
  double swivel = 0.0;            ///< gamma, rad in (-pi, pi]
  double wrap = 0.0;              ///< beta, rad in [0, 2 pi)
  Eigen::Vector3d centre;         ///< M, m (moves with the swivel)
  Eigen::Vector3d leave_point;    ///< L, m
  double free_length = 0.0;       ///< f = |p - L|, m
  double length = 0.0;            ///< l = r_p beta + f, m
  Eigen::Vector3d direction;      ///< e, unit, from L towards p
  Eigen::Vector3d dlength_dp;     ///< dl/dp (= e), dimensionless
  Eigen::Vector3d dswivel_dp;     ///< dgamma/dp, rad/m
  Eigen::Vector3d dwrap_dp;       ///< dbeta/dp, rad/m
  Eigen::Matrix3d ddirection_dp;  ///< de/dp, 1/m (symmetric: the Hessian of l)
};

/// A swivelling pulley; the constructor checks the arguments once, `evaluate` allocates nothing.
class SwivelPulley {
 public:
  /// std::invalid_argument naming the argument: a non-finite entry; axis, entry tangent or
  /// reference not unit (1e-9); entry tangent not +-axis or reference not normal to the axis
  /// (1e-9); radius negative or non-finite.
  SwivelPulley(const Eigen::Vector3d& entry_point, const Eigen::Vector3d& axis,
               const Eigen::Vector3d& entry_tangent, const Eigen::Vector3d& reference,
               double radius);

  /// The kinematics at the next cable point p. std::invalid_argument if p is not finite;
  /// PulleyPoseError if rho <= 1e-12 (|q| + r_p) (on the axis) or d <= r_p (no tangent).
  PulleyKinematics evaluate(const Eigen::Vector3d& p) const;

  const Eigen::Vector3d& entry_point() const { return entry_point_; }
  const Eigen::Vector3d& axis() const { return axis_; }
  const Eigen::Vector3d& entry_tangent() const { return entry_tangent_; }
  const Eigen::Vector3d& reference() const { return reference_; }
  double radius() const { return radius_; }

 private:
  Eigen::Vector3d entry_point_, axis_, entry_tangent_, reference_, reference_normal_;
  double radius_;
};

}  // namespace cablerobot
