// Cables with weight in statics (docs/sag.md): Irvine's elastic catenary (model/catenary.hpp)
// over a cable's free span, from the route's last ground point A to its last waypoint B on a
// body (Cable::mass_per_length > 0 requires that route shape), in the vertical plane through
// A and B.
//
// The plane: up e_z = -g / |g|, d = B - A, h = d . e_z, the horizontal part d - h e_z of
// length l along e_x, e_y = e_z x e_x. The weight per unit unstrained length is w = mu |g|
// [N/m]. The body feels -(H e_x + V_b e_z) = -T_b t_b at B, t_b the unit tangent at B
// (pointing from A to B along the cable), not -T u along the chord u = d / |d|.
//
// Given the horizontal force H > 0 the catenary through A and B is unique (inextensible: the
// catenary z = (H/w) cosh(w (x - x0) / H) + c through two points; with EA the spans grow
// monotonically in V_a and L0). sagging_cable solves for (V_a, L0) by Newton with
// d(l, h)/dV_a the kernel's Jacobian column and d(l, h)/dL0 = (H, V_b) (1/EA + 1/T_b) (the
// integrand of the Lagrangian form at s = L0), from the parabola's length
// c + w^2 l^6 / (24 H^2 c^3) shortened by T / EA and V_a = H h / l - w L0 / 2.
//
// Statics (sagging_distribute_tensions): the unknowns are the tensions at the winch end,
// T_a (the tension the motor holds, tau = r T_a; the bounds T_min, T_max apply to it). With
// the catenaries of the current iterate, the rows of the statics matrix L_s are t_b^T J_B
// (J_B = dB/dX; a cable without weight keeps its row of L) and the offsets are c = T_b - T_a,
// so the equilibrium L_s^T T_b = wrench is the linear distribution
// L_s^T T_a = wrench - L_s^T c, solved by the robot's own method
// (Robot::distribute_tensions_along). Fixed point: the distribution's body-end force
// T_b' = T_a' + c gives the next H = T_b' (t_b . e_x); it stops when T_a' equals the
// catenaries' T_a(H) to 1e-10 relative (the step to the next H halved, down to 1/64, while
// the change grows). It starts from the straight cables' distribution with H = T l / c. If it
// has not converged after 200 iterations with the last distribution out of bounds, that
// infeasible status is returned; in bounds, CatenaryError. Without weight (every mu = 0, or zero
// gravity) nothing here runs: the statics are the straight cables' bit for bit.
//
// Stiffness: at fixed L0 (a locked winch) K2 = d(H, V)/d(l, h) (the kernel's `stiffness`)
// maps to the 3D stiffness of the body end, -d f_B / dB = E K2 E^T + (H / l) e_y e_y^T with
// E = [e_x e_z] (3 x 2); for w -> 0 it is (EA/L0 - T/c) u u^T + (T/c) I, the straight
// cable's axial plus geometric stiffness.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "cablerobot/model/catenary.hpp"
#include "cablerobot/model/tension_distribution.hpp"

namespace cablerobot {

class Robot;
struct ModelEvaluation;
struct RobotDescription;

/// A free span in its vertical plane (start A, end B).
struct CableSpan {
  Eigen::Vector3d horizontal = Eigen::Vector3d::UnitX();  ///< e_x, unit, from A towards B
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();          ///< e_z = -g / |g|
  double horizontal_span = 0.0;                           ///< l [m] (> 0)
  double vertical_span = 0.0;                             ///< h [m], B above A if > 0
  double chord = 0.0;                                     ///< |B - A| [m]
};

/// The plane of the span A -> B under gravity g (non-zero).
/// @throws CatenaryError if B is (within 1e-9 of the chord) straight above or below A: a
///         vertical cable has no plane (the kernel needs l > 0).
CableSpan cable_span(const Eigen::Vector3d& start, const Eigen::Vector3d& end,
                     const Eigen::Vector3d& gravity);

/// One sagging cable over a span with a given horizontal force.
struct SaggingCable {
  double H = 0.0;                  ///< horizontal force [N]
  double V_start = 0.0;            ///< V_a, vertical force at A [N] (tension's, see catenary.hpp)
  double V_end = 0.0;              ///< V_b = V_a + w L0 [N]
  double T_start = 0.0;            ///< tension at A (the winch end) [N]
  double T_end = 0.0;              ///< tension at B (the body end) [N]
  double unstrained_length = 0.0;  ///< L0 [m]
  Eigen::Vector3d start_tangent = Eigen::Vector3d::Zero();  ///< unit tangent at A, world
  Eigen::Vector3d end_tangent = Eigen::Vector3d::Zero();    ///< t_b, unit tangent at B, world
  double sag = 0.0;          ///< the largest distance of the cable from its chord [m]
  double start_angle = 0.0;  ///< angle between the tangent at A and the chord [rad]
  double end_angle = 0.0;    ///< angle between the tangent at B and the chord [rad]
  /// d(H, V)/d(l, h) at fixed L0 [N/m] (the kernel's exact stiffness).
  Eigen::Matrix2d plane_stiffness = Eigen::Matrix2d::Zero();
  /// -d f_B / dB at fixed L0 [N/m]: the body end's 3D stiffness (symmetric).
  Eigen::Matrix3d stiffness = Eigen::Matrix3d::Zero();
  int iterations = 0;  ///< Newton's
};

/// The catenary over `span` with horizontal force H > 0, axial stiffness EA > 0 (+inf: an
/// inextensible cable) and weight w >= 0 per unit unstrained length [N/m]. `guess` (V_a, L0),
/// if given, starts Newton (the previous solution of a nearby H).
/// @throws std::invalid_argument for a bad argument, CatenaryError if Newton fails.
SaggingCable sagging_cable(const CableSpan& span, double H, double EA, double w,
                           const Eigen::Vector2d* guess = nullptr);

/// The catenary over `span` whose tension at the start (the winch end) is T_start > 0: H by
/// a secant iteration on T_start(H) from the straight cable's H = T_start l / c (the taut
/// branch; a tension too low to span the gap has no catenary).
/// @throws CatenaryError if it does not converge (the message gives T_start and the span).
SaggingCable sagging_cable_from_tension(const CableSpan& span, double T_start, double EA, double w);

/// Scratch space of the sagging statics, sized by Robot::make_workspace (allocation-free use).
struct SagScratch {
  Eigen::MatrixXd L_static;          ///< L_s (m x n)
  Eigen::VectorXd wrench;            ///< the wrench asked for (n)
  Eigen::VectorXd shifted;           ///< wrench - L_s^T c (n)
  Eigen::VectorXd offset;            ///< c = T_b - T_a (m)
  Eigen::VectorXd horizontal;        ///< H of the iterate (m)
  std::vector<CableSpan> spans;      ///< per cable (weighted ones)
  std::vector<SaggingCable> cables;  ///< the catenaries of the last statics (weighted ones)
  int iterations = 0;                ///< of the last fixed point
  void resize(int cables, int coordinates);
};

/// True if some cable has weight (mass_per_length > 0) and gravity is non-zero.
bool has_cable_weight(const RobotDescription& description);

/// The robot-level checks of Cable::mass_per_length (finite, >= 0; > 0 only for a route of
/// ground points ending on a body, without a pulley). @throws std::invalid_argument naming
/// the description's source, the cable and the field.
void validate_cable_weight(const RobotDescription& description);

/// Tensions at the winch ends T_a (m) whose catenaries hold `wrench` at the evaluated X
/// (module comment), by `method`. The status is the last linear distribution's; a tension
/// that leaves no catenary (T_b <= 0) returns an infeasible status naming that cable's lower
/// bound. The catenaries are left in ev.sag.cables. Allocates nothing.
/// @throws CatenaryError if the fixed point or a catenary does not converge,
///         std::runtime_error as Robot::distribute_tensions.
TensionStatus sagging_distribute_tensions(const Robot& robot, ModelEvaluation& ev,
                                          const Eigen::Ref<const Eigen::VectorXd>& wrench,
                                          TensionMethod method,
                                          Eigen::Ref<Eigen::VectorXd> tensions);

/// Per cable at a pose, the indicator of whether sag matters (docs/sag.md), from the static
/// tensions at X with `payload` kg. Cables without weight: zeros (sag, angles) and their
/// straight tension at both ends.
struct SagReport {
  Eigen::VectorXd tensions;           ///< T_a, the static tensions at the winch ends [N]
  Eigen::VectorXd end_tensions;       ///< T_b at the body ends [N]
  Eigen::VectorXd horizontal_forces;  ///< H [N] (straight cables: T l / c)
  Eigen::VectorXd sag;                ///< largest distance from the chord [m]
  Eigen::VectorXd sag_ratio;          ///< sag / chord
  Eigen::VectorXd end_angle;          ///< tangent at the body end to the chord [rad]
  Eigen::VectorXd start_angle;        ///< tangent at the ground end to the chord [rad]
  Eigen::VectorXd unstrained_length;  ///< L0 [m] (NaN for a straight rigid cable)
  Eigen::VectorXd chord;              ///< |B - A| of the free span [m]
  Eigen::VectorXd straight_tensions;  ///< the static tensions with every mu = 0 [N]
  TensionStatus status;               ///< of the static distribution
  int iterations = 0;                 ///< of the fixed point (0: no cable has weight)
};

/// The sag report at X (n) with `payload` kg, by the robot's tension method.
/// @throws as Robot::static_tensions.
SagReport sag_report(const Robot& robot, const Eigen::Ref<const Eigen::VectorXd>& X,
                     double payload = 0.0);

}  // namespace cablerobot
