// Elastic cables: the stiffness matrix of a robot at a pose and its natural modes
// (docs/elastic.md).
//
// A cable with axial stiffness EA [N] (Cable::axial_stiffness) and unstretched length l0
// carries T = EA (l - l0) / l0 (tension only). At a pose X with tensions T (>= 0) its
// unstretched length is l0 = l EA / (EA + T), its axial stiffness k = dT/dl = EA / l0 =
// (EA + T) / l [N/m], and the generalised force of the cables on the coordinates is
// w(X) = -L(X)^T T(X). The stiffness matrix is K = -dw/dX plus the gravity term, the Hessian
// of the potential energy (elastic + gravity), symmetric:
//   K = L^T diag(k) L                 elastic: the tensions change with the lengths
//     + sum_k T_k d2 l_k / dX2        geometric: the cables turn at fixed tensions
//     + d D / dX                      gravity: a centre of mass off the body's origin turns
// where d2 l_k / dX2 sums over the segments s = p_{i+1} - p_i (d = |s|, u = s / d,
// J = dp/dX): J_s^T (I - u u^T) J_s / d + u . d2 s / dX2 (the second derivatives of the
// rotations R = Rz(phi) Ry(theta) Rx(psi) in the angles of each body).
//
// A cable with weight (Cable::mass_per_length > 0, docs/sag.md) is its elastic catenary
// instead: T is its tension at the winch end, its part of K is J_B^T K3 J_B (in `elastic`; K3
// the catenary's exact 3D stiffness at fixed L0, model/sagging_cable.hpp) + T_b t_b . d2B/dX2
// (in `geometric`; B its body point, t_b the tangent there), cable_stiffness its chord's
// axial part u^T K3 u and unstretched_length its L0.
//
// Modes: K v = omega^2 M v with the rigid-body mass matrix M(X) (payload included) over the
// free coordinates (Robot::free_coordinates; the others are held by the structure). With the
// motors locked (a position-controlled winch: beta fixed) these are the only coordinates;
// with the motors free (constant torque) every motor angle beta_k is one more coordinate of
// inertia j_k coupled to the cable by the stretch l - (l0_ref - r beta):
//   K = [[K_XX, L^T diag(k r)], [diag(k r) L, diag(k r^2)]],  M = diag(M_ff, diag(j)).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "cablerobot/model/robot.hpp"

namespace cablerobot {

/// The parts of the stiffness matrix at (X, T) (n x n each, n = Robot::num_coordinates).
struct StiffnessMatrices {
  MatrixXd elastic;             ///< L^T diag(k) L [N/m, N, N m/rad]
  MatrixXd geometric;           ///< sum_k T_k d2 l_k / dX2
  MatrixXd gravity;             ///< dD/dX (orientation blocks only)
  MatrixXd total;               ///< elastic + geometric + gravity
  VectorXd cable_stiffness;     ///< k = (EA + T) / l [N/m] (m)
  VectorXd unstretched_length;  ///< l0 = l EA / (EA + T) [m] (m)
  VectorXd lengths;             ///< l at X [m] (m)
};

/// How the motors enter the modes.
enum class MotorCoupling {
  locked,  ///< beta fixed (a stiff position loop): the bodies' coordinates only
  free,    ///< constant torque: each motor angle is a coordinate with inertia j
};

/// Natural modes at (X, T), lowest first.
struct NaturalModes {
  VectorXd eigenvalues;  ///< omega^2 [rad^2/s^2]; negative: an unstable (divergent) direction
  /// f = sqrt(omega^2) / (2 pi) [Hz]; for a negative eigenvalue -sqrt(-omega^2) / (2 pi)
  /// (the negative sign marks the mode unstable; its magnitude is the growth rate / 2 pi).
  VectorXd frequencies;
  /// Mode shapes, one per column, v^T M v = 1: n rows of body coordinates (zero in the held
  /// ones), then, with MotorCoupling::free, m rows of motor angles [rad].
  MatrixXd shapes;
  MotorCoupling motors = MotorCoupling::locked;
};

/// Per-cable EA from the robot file [N] (m); +inf for a rigid cable (no `ea`).
VectorXd cable_axial_stiffness(const Robot& robot);
/// Per-cable Kelvin-Voigt damping CA from the robot file [N s] (m); 0 for a rigid cable.
VectorXd cable_axial_damping(const Robot& robot);

/// Second derivatives of the cable lengths: one n x n Hessian d2 l_k / dX2 per cable.
/// @throws std::runtime_error for a zero-length segment.
std::vector<MatrixXd> cable_length_hessians(const Robot& robot, const RefVec& X);

/// The stiffness matrix at X with tensions T (m, >= 0) and axial stiffnesses EA (m, > 0,
/// finite), `payload` kg on the payload body (its weight enters the gravity term).
/// @throws std::invalid_argument for bad sizes, a non-finite or negative tension, an EA
///         that is not positive and finite (the message names the cable: a rigid cable has
///         no finite stiffness), a negative payload.
StiffnessMatrices stiffness_matrices(const Robot& robot, const RefVec& X, const RefVec& T,
                                     const RefVec& EA, double payload = 0.0);

/// Natural modes at X with tensions T from the generalised eigenproblem K v = omega^2 M v
/// (Eigen::GeneralizedSelfAdjointEigenSolver on the symmetric part of K). Arguments as
/// stiffness_matrices. @throws std::runtime_error at gimbal lock (M singular) or if the
/// eigensolver fails.
NaturalModes natural_modes(const Robot& robot, const RefVec& X, const RefVec& T, const RefVec& EA,
                           double payload = 0.0, MotorCoupling motors = MotorCoupling::locked);

}  // namespace cablerobot
