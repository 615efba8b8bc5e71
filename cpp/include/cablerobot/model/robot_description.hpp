// Plain data that describes a multi-stage cable robot, as read from a robot file.
//
// Conventions (docs/model.md): SI units; world frame = frame of the fixed platform A,
// z up; each moving body has 6 generalised coordinates [x, y, z, psi, theta, phi] with
// R = Rz(phi) Ry(theta) Rx(psi); a body's centre of mass sits at `com` in its frame (default
// the origin).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "cablerobot/model/tension_distribution.hpp"

namespace cablerobot {

/// Index used in Waypoint::body for the fixed platform A (the ground).
inline constexpr int kGround = -1;

/// A moving rigid body: mass [kg] and inertia tensor [kg m^2] about its centre of mass,
/// in its own frame's axes; the centre of mass at `com` in its frame [m].
struct Body {
  std::string name;
  double mass = 0.0;
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();
  Eigen::Vector3d com = Eigen::Vector3d::Zero();
  /// Which of [x, y, z, psi, theta, phi] the cables must hold (all by default). A coordinate
  /// left out is held by the structure or by symmetry (a point mass's orientation, the
  /// out-of-plane coordinates of a planar robot): tension distributions and workspace
  /// analyses leave its equation out (docs/model.md, "Point-mass and planar robots").
  std::array<bool, 6> dofs = {true, true, true, true, true, true};
  /// Home pose of this body [x, y, z, psi, theta, phi] (m, rad).
  Eigen::Matrix<double, 6, 1> home = Eigen::Matrix<double, 6, 1>::Zero();
};

/// A point that a cable passes: fixed on the ground (body == kGround) or on a moving body,
/// given in that body's frame [m].
struct Waypoint {
  int body = kGround;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  std::string label;  ///< name of the point in the robot file (for messages and plots)
};

/// One motor-driven winch. The motor angle beta changes the cable length l = l0 - r beta;
/// j beta'' + c beta' = tau - r T.
struct Motor {
  double drum_radius = 0.0;    ///< r [m]
  double rotor_inertia = 0.0;  ///< j [kg m^2], rotor plus drum
  double damping = 0.0;        ///< c [N m s/rad], viscous
  double stall_torque = 0.0;   ///< tau_s [N m]
  double free_speed = 0.0;     ///< omega_0 [rad/s], no-load speed

  /// The torque-speed envelope of a DC motor, the one definition of the project
  /// (docs/model.md): the largest |tau| [N m] the motor gives at speed beta' [rad/s],
  /// tau_s (1 - |beta'| / omega_0). Negative beyond the free speed (no torque is available).
  /// Defined in robot_description.cpp, not inline: an inline definition here would make any
  /// change of it (scripts/mutants.txt's envelope mutant) a recompile of nearly everything.
  double torque_limit(double speed) const;
};

/// A swivelling pulley of radius > 0 at a cable's first waypoint (on the ground; docs/pulleys.md,
/// the kernel in model/pulley.hpp): the cable comes from the winch along `axis` into the
/// route's first point A (the entry point, on the swivel axis), wraps the pulley, which swivels
/// about the axis towards the next waypoint, and leaves it tangentially. radius 0 is the point
/// model (the robot file requires > 0: leave the pulley out instead).
struct CablePulley {
  double radius = 0.0;                             ///< r_p [m], to the cable's centre line
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();  ///< the cable's direction into A (normalised)
};

/// A pulley at an inner waypoint of a route, on the ground or on a moving body (docs/pulleys.md,
/// the kernel in model/route_pulley.hpp): the waypoint is the pulley's centre (in the frame of
/// its body); the cable wraps it in the plane of the centre and its two neighbours. The
/// neighbours must be points (no pulley at the waypoint before or after). radius 0 is the
/// point model exactly.
struct RoutePulley {
  int waypoint = 1;     ///< index into the route, 1 .. route.size() - 2
  double radius = 0.0;  ///< r_p [m], to the cable's centre line
};

/// A cable: an ordered route of waypoints, the first one the winch on the ground. One
/// tension acts along the whole route (ideal pulleys at the inner waypoints).
struct Cable {
  std::string name;
  std::vector<Waypoint> route;
  /// A pulley at route[0] (unset: the point model, the cable leaves route[0] straight).
  std::optional<CablePulley> pulley;
  /// Pulleys at inner waypoints, in route order (empty: ideal point pulleys there).
  std::vector<RoutePulley> route_pulleys;
  /// Whether the cable runs over any pulley with a radius (its first waypoint or an inner one).
  bool has_pulleys() const { return pulley.has_value() || !route_pulleys.empty(); }
  Motor motor;
  /// Per-cable tension bounds [N]; unset takes Limits::min_tension / Limits::max_tension
  /// (Robot::tension_lower / tension_upper give the bounds in force).
  std::optional<double> min_tension;
  std::optional<double> max_tension;
  // Elasticity (docs/elastic.md): unset `axial_stiffness` is a rigid cable.
  /// EA [N], the axial stiffness of the cable's cross-section: T = EA (l - l0) / l0.
  std::optional<double> axial_stiffness;
  /// The Kelvin-Voigt damping of the cross-section [N s]: T += axial_damping (dl/dt) / l0.
  double axial_damping = 0.0;
  /// mu [kg/m], the cable's mass per unit unstrained length (docs/sag.md): 0 is the straight
  /// cable; > 0 makes the statics use Irvine's elastic catenary over the free span from the
  /// route's last ground point to its last waypoint (on a body; model/sagging_cable.hpp).
  double mass_per_length = 0.0;
};

/// Limits that a run must respect (docs/simulation.md).
struct Limits {
  double min_tension = 0.0;  ///< T_min [N]
  /// T_max [N] of every cable; unset: each cable's static motor limit tau_s / r.
  std::optional<double> max_tension;
  double min_cable_distance = 0.002;  ///< d_min [m], between segments sharing no waypoint
  double max_tracking_error = 0.001;  ///< e_w [m], end-effector position error
};

/// Where a payload attaches: a point mass m_p with inertia m_p * inertia_per_kg (about its
/// own centre) at `position` in the frame of `body` (default the body's origin).
struct PayloadAttachment {
  int body = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();        ///< [m], body frame
  Eigen::Matrix3d inertia_per_kg = Eigen::Matrix3d::Zero();  ///< [m^2], symmetric PSD
};

/// Everything a robot file says.
struct RobotDescription {
  std::string name;
  std::string source;       ///< the file (or built-in name) it came from, for messages
  std::string description;  ///< free text from the robot file
  /// The robot file's TOML text (empty for a description built in code); kept so that a
  /// robot can be re-created from it (pickling in Python).
  std::string toml;
  std::vector<Body> bodies;
  std::vector<Cable> cables;
  Eigen::Vector3d gravity = Eigen::Vector3d(0.0, 0.0, -9.81);
  Limits limits;
  PayloadAttachment payload;
  /// How inverse dynamics and static tensions distribute tensions when m > n
  /// (docs/tension-distribution.md); irrelevant for m = n (the solution is unique).
  TensionMethod tension_method = TensionMethod::qp;
  /// Index of the end-effector body (whose position error is monitored): the payload body.
  int end_effector = 0;
};

}  // namespace cablerobot
