// Kinematics and dynamics of a multi-stage cable robot (DESIGN sections 2 and 3).
//
// Generalised coordinates X (n = 6 * bodies): per body [x, y, z, psi, theta, phi], in the
// order of the robot file. Cables m. Every function validates the sizes of its arguments
// and throws std::invalid_argument "<function> fails: <argument> has size a, expected b".
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/LU>
#include <vector>

#include "cablerobot/model/robot_description.hpp"

namespace cablerobot {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using RefVec = Eigen::Ref<const Eigen::VectorXd>;
using RefMat = Eigen::Ref<const Eigen::MatrixXd>;

/// Tensions and motor torques from inverse dynamics.
struct InverseDynamicsResult {
  VectorXd tensions;  ///< T [N], m
  VectorXd torques;   ///< tau [N m], m
};

/// Every state-dependent quantity of the model at one (X, X', payload), computed together
/// because they share the waypoint positions and segment directions. Sized once for a
/// robot (Robot::make_workspace) so that evaluating it in a loop allocates nothing.
struct ModelEvaluation {
  VectorXd lengths;     ///< l (m)
  MatrixXd L;           ///< dl/dX (m x n)
  MatrixXd Ldot;        ///< d/dt (dl/dX) (m x n)
  MatrixXd M;           ///< rigid-body mass matrix M(X) (n x n)
  VectorXd h;           ///< Coriolis/centrifugal h(X, X') (n)
  VectorXd D;           ///< gravity term D (n), on the left-hand side: M X'' + h + D = -L^T T
  MatrixXd Mt;          ///< motor-augmented mass matrix M + L^T diag(j/r^2) L (n x n)
  MatrixXd Nt;          ///< motor term L^T diag(j/r^2) L' + L^T diag(c/r^2) L (n x n)
  MatrixXd coriolis;    ///< C(X, X') with h = C X' (n x n), a factorisation for SDRE
  Eigen::LLT<MatrixXd> Mt_llt;  ///< Cholesky factor of Mt
  // Scratch space for internal use.
  std::vector<Eigen::Vector3d> points;   ///< world waypoint positions, cable by cable
  MatrixXd scratch_nm;
  VectorXd scratch_n;
  VectorXd scratch_m;
};

/// A validated cable robot. Immutable after construction, so one instance can be shared
/// by concurrent simulations (each with its own ModelEvaluation).
class Robot {
 public:
  /// @throws std::invalid_argument if the description is inconsistent (the message names
  ///         the source, the field and what is wrong).
  explicit Robot(RobotDescription description);

  const RobotDescription& description() const { return description_; }
  int num_bodies() const { return static_cast<int>(description_.bodies.size()); }
  int num_coordinates() const { return 6 * num_bodies(); }
  int num_cables() const { return static_cast<int>(description_.cables.size()); }
  /// Home pose X_home (n).
  VectorXd home() const;

  ModelEvaluation make_workspace() const;

  /// Fills `out` with lengths, L, L', M, h, D, Mt, Nt, C and the Cholesky factor of Mt at
  /// (X, X'), with `payload` kg added to the payload body. Allocates nothing.
  void evaluate(const RefVec& X, const RefVec& Xd, double payload, ModelEvaluation& out) const;

  // ---- kinematics -------------------------------------------------------------------
  /// Cable lengths l(X) = sum of segment lengths (m).
  VectorXd cable_lengths(const RefVec& X) const;
  /// Cable Jacobian L = dl/dX (m x n), analytic.
  MatrixXd cable_jacobian(const RefVec& X) const;
  /// Time derivative of the cable Jacobian along X' (m x n).
  MatrixXd cable_jacobian_rate(const RefVec& X, const RefVec& Xd) const;
  /// World positions of the waypoints: one 3 x k matrix per cable (k waypoints).
  std::vector<Eigen::Matrix3Xd> cable_points(const RefVec& X) const;
  /// Motor speeds beta' = -diag(1/r) L X' (rad/s).
  VectorXd motor_speeds(const RefVec& X, const RefVec& Xd) const;

  // ---- dynamics ----------------------------------------------------------------------
  /// Rigid-body mass matrix M(X) (n x n), payload included.
  MatrixXd mass_matrix(const RefVec& X, double payload = 0.0) const;
  /// X'' from motor torques: Mt X'' + Nt X' + h + D = -L^T diag(1/r) tau.
  VectorXd forward_dynamics(const RefVec& X, const RefVec& Xd, const RefVec& tau,
                            double payload = 0.0) const;
  /// X'' from given cable tensions (no motors): M X'' + h + D = -L^T T.
  VectorXd forward_dynamics_tensions(const RefVec& X, const RefVec& Xd, const RefVec& T,
                                     double payload = 0.0) const;
  /// Tensions and torques that produce X'' at (X, X'). Unique when L is square and
  /// regular; with more cables than coordinates the tension distribution closest (2-norm)
  /// to T_min + 1 N that produces the motion. Tensions below T_min are returned, not fixed.
  /// @throws std::runtime_error "inverse_dynamics fails: ..." if L^T is rank deficient.
  InverseDynamicsResult inverse_dynamics(const RefVec& X, const RefVec& Xd, const RefVec& Xdd,
                                         double payload = 0.0) const;
  /// Tensions that hold the robot still at X: L^T T = -D.
  VectorXd static_tensions(const RefVec& X, double payload = 0.0) const;
  /// Tensions recovered from the motor equation: T = diag(1/r) (tau - j beta'' - c beta').
  VectorXd tensions_from_torques(const RefVec& X, const RefVec& Xd, const RefVec& Xdd,
                                 const RefVec& tau) const;
  /// 2-norm condition number of the cable wrench matrix -L^T at X.
  double wrench_condition_number(const RefVec& X) const;

 private:
  RobotDescription description_;
};

}  // namespace cablerobot
