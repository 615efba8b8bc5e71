// A pulley at an inner waypoint of a cable's route (docs/pulleys.md, "Pulleys at inner
// waypoints"): the cable comes from the previous point P, wraps the pulley of centre C and
// radius r_p and runs on to the next point N, on the ground or on a moving body (the dual
// stage's pulleys on C, where cables 7-12 turn). The pulley wraps in the plane of C and its two
// neighbours (it turns freely about the normal of that plane), on the side away from them, so
// the cable is tangent to the circle at an in point T1 and an out point T2.
//
// With q1 = P - C, d1 = |q1|, a = q1 / d1 and q2 = N - C, d2 = |q2|, b = q2 / d2:
//   c = a . b = cos(phi), s = |a x b| = sin(phi)  (phi in (0, pi), the angle P C N),
//   w1 = -(b - c a) / |b - c a|, w2 = -(a - c b) / |a - c b|  (in the plane, away from the other),
//   t1 = sqrt(d1^2 - r^2), t2 = sqrt(d2^2 - r^2)  (the free lengths),
//   alpha_i = atan2(t_i, r) = acos(r / d_i)  (the angle at C from the neighbour to its tangent),
//   T1 = C + r ((r / d1) a + (t1 / d1) w1),  T2 = C + r ((r / d2) b + (t2 / d2) w2),
//   wrap beta = 2 pi - phi - alpha_1 - alpha_2  (rad, in (0, 2 pi)),
//   length l = t1 + r beta + t2  (m, from P to N),
//   u1 = (T1 - P) / t1 = -(t1 / d1) a + (r / d1) w1  (the unit direction of the free part in),
//   u2 = (N - T2) / t2 = (t2 / d2) b - (r / d2) w2  (the unit direction of the free part out).
// Derivatives: dl/dP = -u1, dl/dN = u2, dl/dC = u1 - u2: the cable pulls the pulley's body
// with T (u2 - u1) through C (the moments of the two free parts about C cancel: the pulley turns
// freely), so the Jacobian is that of the point model with u1 and u2 for the two segments'
// directions; the body's rotation enters only through C's position. The rates u1', u2' and
// beta' follow from P', C', N' (d1' = a . q1', a' = (q1' - a d1') / d1, and so on; in the
// source). r_p = 0 gives u1 = (C - P) / |C - P|, u2 = (N - C) / |N - C| and l = d1 + d2, the
// point model (Robot keeps its point code for r_p = 0, so that is exact bit for bit).
#pragma once

#include <Eigen/Core>

#include "cablerobot/model/pulley.hpp"
#include "cablerobot/model/robot_description.hpp"

namespace cablerobot {

/// The kinematics of a cable over a pulley at an inner waypoint (see the header).
struct RoutePulleyKinematics {
  double wrap = 0.0;                   ///< beta, rad in (0, 2 pi)
  double wrap_rate = 0.0;              ///< beta', rad/s
  double in_length = 0.0;              ///< t1 = |T1 - P|, m
  double out_length = 0.0;             ///< t2 = |N - T2|, m
  double length = 0.0;                 ///< t1 + r beta + t2, m (P to N)
  Eigen::Vector3d in_point;            ///< T1, m
  Eigen::Vector3d out_point;           ///< T2, m
  Eigen::Vector3d in_direction;        ///< u1, unit, from P towards T1
  Eigen::Vector3d out_direction;       ///< u2, unit, from T2 towards N
  Eigen::Vector3d in_direction_rate;   ///< u1', 1/s
  Eigen::Vector3d out_direction_rate;  ///< u2', 1/s
  Eigen::Vector3d normal;              ///< unit normal a x b / |a x b| of the wrap plane
};

/// The kinematics at the neighbours P, N of the pulley of centre C and radius r >= 0, with
/// their velocities (world coordinates). Allocates nothing. PulleyPoseError if a neighbour is
/// inside or on the pulley circle (d_i <= r) or on the line through C and the other neighbour
/// (sin(phi) <= 1e-12: the plane of the wrap is undefined), or a neighbour at C.
RoutePulleyKinematics route_pulley(const Eigen::Vector3d& P, const Eigen::Vector3d& C,
                                   const Eigen::Vector3d& N, const Eigen::Vector3d& Pd,
                                   const Eigen::Vector3d& Cd, const Eigen::Vector3d& Nd,
                                   double radius);

/// The number of points where `cable`'s pulleys with a radius > 0 hand the cable over to its
/// free parts: 2 per such pulley (the winch's and the inner ones).
int cable_touch_point_count(const Cable& cable);

/// Those points at the world positions `route_points` of the cable's waypoints (route order),
/// two per pulley in route order into `out`: for the winch's swivel pulley its entry point and
/// leave point, for an inner pulley its in and out points T1, T2. With them the free parts of
/// the cable are the straight segments between consecutive points of the route where each
/// pulley is replaced by its two points (the interference monitor, docs/pulleys.md).
/// Allocates nothing; PulleyPoseError where a pulley has no solution.
void cable_touch_points(const Cable& cable, const Eigen::Vector3d* route_points,
                        Eigen::Vector3d* out);

}  // namespace cablerobot
