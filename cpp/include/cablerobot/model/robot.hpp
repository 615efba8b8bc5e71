// Kinematics and dynamics of a multi-stage cable robot (docs/model.md and 3).
//
// Generalised coordinates X (n = 6 * bodies): per body [x, y, z, psi, theta, phi], in the
// order of the robot file. Cables m. Every function validates the sizes and finiteness of
// its arguments and throws std::invalid_argument "<function> fails: <argument> has size a,
// expected b" (or "... <argument>[i] is not finite (nan)").
//
// Equations (docs/model.md):
//   rigid bodies       M X'' + h + D = -L^T T
//   with motors        Mt X'' + Nt X' + h + D = -L^T diag(1/r) tau
//                      Mt = M + L^T diag(j/r^2) L,  Nt = L^T diag(j/r^2) L' + L^T diag(c/r^2) L
//   motor angles       l = l0 - r beta:  beta' = -(L X')/r,  beta'' = -(L X'' + L' X')/r
//   motor torques      tau = r T + j beta'' + c beta'
//
// Two ways to call the model:
//  * convenience functions (cable_jacobian, forward_dynamics, inverse_dynamics, ...) that
//    allocate their results;
//  * the hot-loop path: `ModelEvaluation ws = robot.make_workspace();` once, then
//    `robot.evaluate(X, Xd, payload, ws)` and the workspace overloads of forward_dynamics,
//    forward_dynamics_tensions, inverse_dynamics, static_tensions, tensions_from_torques
//    and motor_speeds, which write into caller-provided outputs and allocate nothing.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/LU>
#include <Eigen/QR>
#include <optional>
#include <vector>

#include "cablerobot/model/pulley.hpp"
#include "cablerobot/model/robot_description.hpp"
#include "cablerobot/model/route_pulley.hpp"
#include "cablerobot/model/sagging_cable.hpp"
#include "cablerobot/model/tension_distribution.hpp"

namespace cablerobot {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using RefVec = Eigen::Ref<const Eigen::VectorXd>;
using RefMat = Eigen::Ref<const Eigen::MatrixXd>;
using OutVec = Eigen::Ref<Eigen::VectorXd>;

/// Tensions and motor torques from inverse dynamics.
struct InverseDynamicsResult {
  VectorXd torques;      ///< tau [N m], m
  VectorXd tensions;     ///< T [N], m
  TensionStatus status;  ///< whether T respects the bounds; if not, which bound it breaks
};

/// Orientation quantities of one moving body at (X, X').
struct BodyKinematics {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  ///< body -> world rotation
  Eigen::Matrix3d P = Eigen::Matrix3d::Identity();  ///< omega = P Theta'
  Eigen::Matrix3d Pdot = Eigen::Matrix3d::Zero();   ///< dP/dt
  Eigen::Vector3d omega = Eigen::Vector3d::Zero();  ///< body-frame angular velocity [rad/s]
};

/// Every state-dependent quantity of the model at one (X, X', payload), computed together
/// because they share the waypoint positions and segment directions. Sized once for a
/// robot (Robot::make_workspace) so that evaluating it in a loop allocates nothing.
struct ModelEvaluation {
  VectorXd X;            ///< the coordinates it was evaluated at (n)
  VectorXd Xd;           ///< the velocities it was evaluated at (n)
  double payload = 0.0;  ///< the payload mass it was evaluated with [kg]
  VectorXd lengths;      ///< l (m)
  MatrixXd L;            ///< dl/dX (m x n)
  MatrixXd Ldot;         ///< d/dt (dl/dX) (m x n)
  MatrixXd M;            ///< rigid-body mass matrix M(X) (n x n), payload included
  VectorXd h;            ///< Coriolis/centrifugal h(X, X') (n)
  VectorXd D;            ///< gravity term D (n), on the left-hand side: M X'' + h + D = -L^T T
  MatrixXd Mt;           ///< motor-augmented mass matrix M + L^T diag(j/r^2) L (n x n)
  MatrixXd Nt;           ///< motor term L^T diag(j/r^2) L' + L^T diag(c/r^2) L (n x n)
  /// C(X, X') with h = C X' (n x n), block diagonal: per body C_b = P^T (I P' + [omega]x I P)
  /// in the rotational block, zero translational part. A factorisation for the SDRE.
  MatrixXd coriolis;
  Eigen::LLT<MatrixXd> Mt_llt;  ///< Cholesky factor of Mt
  /// Index of the first body at or too near gimbal lock (|cos theta| < 1e-5: M singular or
  /// so ill-conditioned, about 1/cos^2 theta > 1e10, that M^-1 is meaningless), or -1.
  int gimbal_lock_body = -1;
  std::vector<BodyKinematics> bodies;  ///< per moving body
  // Scratch space for internal use.
  std::vector<Eigen::Vector3d> points;            ///< world waypoint positions, cable by cable
  std::vector<Eigen::Vector3d> point_velocities;  ///< their world velocities
  MatrixXd scratch_nm;
  MatrixXd scratch_mn;
  VectorXd scratch_n;
  VectorXd scratch_m;
  VectorXd scratch_n2;
  VectorXd scratch_n3;
  VectorXd scratch_n4;
  Eigen::ColPivHouseholderQR<MatrixXd> jacobian_qr;  ///< QR of L for inverse dynamics
  TensionDistributor tension_solver;                 ///< bounded tension distributions (m > n)
  MatrixXd L_free;       ///< the columns of L of the free coordinates (m x n_f)
  VectorXd wrench_free;  ///< the wrench on the free coordinates (n_f)
  VectorXd scratch_f2, scratch_f3, scratch_f4;  ///< (n_f)
  SagScratch sag;  ///< the sagging statics' (cables with weight; model/sagging_cable.hpp)
};

/// A validated cable robot. Immutable after construction, so one instance can be shared
/// by concurrent simulations (each with its own ModelEvaluation).
/// The state of one pulley with a radius at a pose (Robot::pulley_states, docs/pulleys.md).
struct PulleyState {
  int cable = 0;
  int waypoint = 0;     ///< its index in the cable's route (0: the swivel pulley at the winch)
  double radius = 0.0;  ///< m
  /// Swivel angle gamma (rad, about the axis from the reference direction; NaN at an inner
  /// waypoint, whose pulley turns in the plane of its neighbours) and its rate (rad/s).
  double swivel = 0.0, swivel_rate = 0.0;
  double wrap = 0.0, wrap_rate = 0.0;  ///< the wrap angle beta (rad) and its rate (rad/s)
  /// Where the cable touches the pulley first and last along the route (m, world): the entry
  /// point A and the leave point at the winch's pulley, the tangent points T1, T2 inside a route.
  Eigen::Vector3d in_point = Eigen::Vector3d::Zero(), out_point = Eigen::Vector3d::Zero();
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  ///< m, world
};

class Robot {
 public:
  /// @throws std::invalid_argument if the description is inconsistent (the message names
  ///         the source, the field and what is wrong).
  explicit Robot(RobotDescription description);

  const RobotDescription& description() const { return description_; }
  int num_bodies() const { return static_cast<int>(description_.bodies.size()); }
  int num_coordinates() const { return 6 * num_bodies(); }
  int num_cables() const { return static_cast<int>(description_.cables.size()); }
  /// Indices in X of the coordinates the cables must hold (Body::dofs; all by default).
  const std::vector<int>& free_coordinates() const { return free_coordinates_; }
  int num_free_coordinates() const { return static_cast<int>(free_coordinates_.size()); }
  /// Home pose X_home (n).
  VectorXd home() const;
  /// Drum radii r of the motors (m) [m].
  const VectorXd& drum_radii() const { return drum_radius_; }

  /// Tension bounds in force [N] (m each): per cable, the cable's own value, else the
  /// robot's limits.min_tension / limits.max_tension, else (T_max) the motor's static limit
  /// tau_s / r (docs/tension-distribution.md).
  const VectorXd& tension_lower() const { return tension_lower_; }
  const VectorXd& tension_upper() const { return tension_upper_; }
  /// The distribution used by inverse dynamics and static tensions unless a call says
  /// otherwise (robot file [tensions] method, default qp).
  TensionMethod tension_method() const { return description_.tension_method; }
  /// The reference T_ref of the qp and nearest distributions: T_min + 1 N per cable.
  const VectorXd& tension_reference() const { return tension_reference_; }

  /// A workspace sized for this robot (the only allocation of the hot-loop path).
  ModelEvaluation make_workspace() const;

  /// Fills `out` with lengths, L, L', M, h, D, Mt, Nt, C and the Cholesky factor of Mt at
  /// (X, X'), with `payload` kg added to the payload body. Allocates nothing.
  /// @throws std::invalid_argument for bad sizes, non-finite values, a negative payload or
  ///         a workspace made for another robot.
  /// @throws std::runtime_error if a cable segment has zero length (its direction, and so
  ///         L, is undefined).
  void evaluate(const RefVec& X, const RefVec& Xd, double payload, ModelEvaluation& out) const;

  // ---- kinematics -------------------------------------------------------------------
  /// Cable lengths l(X) = sum of segment lengths (m); over a pulley (Cable::pulley) the first
  /// segment's is r_p beta + the free length from the leave point (docs/pulleys.md). Every
  /// length, direction, L and L' of the model (evaluate, cable_lengths, motor_speeds) goes
  /// through the same segment geometry; a pose where a pulley has no solution throws
  /// PulleyPoseError (a std::runtime_error) naming the cable and the pose.
  VectorXd cable_lengths(const RefVec& X) const;
  /// Cable Jacobian L = dl/dX (m x n), analytic.
  MatrixXd cable_jacobian(const RefVec& X) const;
  /// Time derivative of the cable Jacobian along X' (m x n).
  MatrixXd cable_jacobian_rate(const RefVec& X, const RefVec& Xd) const;
  /// World positions of the waypoints: one 3 x k matrix per cable (k waypoints).
  std::vector<Eigen::Matrix3Xd> cable_points(const RefVec& X) const;
  /// The straight free parts of every cable (docs/pulleys.md): one 3 x 2s matrix per cable of
  /// s segments, columns 2j and 2j + 1 the start and end of segment j. At a point they are the
  /// waypoints (as cable_points); over a pulley with a radius, its leave or tangent points.
  std::vector<Eigen::Matrix3Xd> free_segments(const RefVec& X) const;
  /// Every pulley with a radius > 0 at (X, X'), cable by cable in route order: swivel and wrap
  /// angles, their rates, the touching points (PulleyPoseError where a pulley has no solution).
  std::vector<PulleyState> pulley_states(const RefVec& X, const RefVec& Xd) const;
  /// Motor speeds beta' = -diag(1/r) L X' (rad/s).
  VectorXd motor_speeds(const RefVec& X, const RefVec& Xd) const;
  /// Workspace variant: beta' at the evaluated (X, X') into `speeds` (m).
  void motor_speeds(const ModelEvaluation& ev, OutVec speeds) const;
  /// Kinematics-only variant: beta' at (X, X') from the waypoints alone (no dynamics, a
  /// fraction of evaluate()'s cost), into `speeds` (m); uses `ws`'s waypoint scratch (its
  /// other members are left as they were). Allocates nothing.
  /// @throws std::invalid_argument for bad sizes or non-finite values, std::runtime_error for
  ///         a zero-length segment (as evaluate()).
  void motor_speeds(const RefVec& X, const RefVec& Xd, ModelEvaluation& ws, OutVec speeds) const;
  /// The box [lower, upper] [m] that bounds where a body's origin can be (the controller
  /// process refuses a measured state outside it, docs/embedded.md): the bounding box of the
  /// ground waypoints and of every waypoint at the home pose, enlarged on every side by its
  /// largest side length (a suspended robot's anchors span a plane: the margin is the depth
  /// it can hang at, one robot size).
  void reach_box(Eigen::Vector3d& lower, Eigen::Vector3d& upper) const;
  /// Torque-speed envelope of every motor at motor speeds beta' (m) [rad/s]:
  /// Motor::torque_limit, tau_s (1 - |beta'| / omega_0) [N m] (m).
  VectorXd torque_limits(const RefVec& speeds) const;
  /// Allocation-free variant: writes the envelope at `speeds` into `limits` (m each).
  void torque_limits(const RefVec& speeds, OutVec limits) const;

  // ---- dynamics ----------------------------------------------------------------------
  /// Rigid-body mass matrix M(X) (n x n), payload included.
  MatrixXd mass_matrix(const RefVec& X, double payload = 0.0) const;
  /// X'' from motor torques: Mt X'' + Nt X' + h + D = -L^T diag(1/r) tau.
  /// @throws std::runtime_error at gimbal lock (Mt singular).
  VectorXd forward_dynamics(const RefVec& X, const RefVec& Xd, const RefVec& tau,
                            double payload = 0.0) const;
  /// Workspace variant at the evaluated (X, X', payload); writes X'' (n). Uses the
  /// workspace's scratch space, allocates nothing.
  void forward_dynamics(ModelEvaluation& ev, const RefVec& tau, OutVec Xdd) const;
  /// X'' from given cable tensions (no motors): M X'' + h + D = -L^T T.
  /// @throws std::runtime_error at gimbal lock (M singular).
  VectorXd forward_dynamics_tensions(const RefVec& X, const RefVec& Xd, const RefVec& T,
                                     double payload = 0.0) const;
  /// Workspace variant at the evaluated (X, X', payload); writes X'' (n).
  void forward_dynamics_tensions(ModelEvaluation& ev, const RefVec& T, OutVec Xdd) const;
  /// Tensions and torques that produce X'' at (X, X'). Unique when L is square and
  /// regular; with more cables than coordinates the tension distribution closest (2-norm)
  /// to T_min + 1 N that produces the motion. Tensions below T_min are returned, not fixed.
  /// @throws std::runtime_error "inverse_dynamics fails: ..." if L^T is rank deficient
  ///         (estimated condition number of L above 1e12, or fewer cables than coordinates).
  InverseDynamicsResult inverse_dynamics(const RefVec& X, const RefVec& Xd, const RefVec& Xdd,
                                         double payload = 0.0) const;
  /// With a method other than the robot's.
  InverseDynamicsResult inverse_dynamics(const RefVec& X, const RefVec& Xd, const RefVec& Xdd,
                                         double payload, TensionMethod method) const;
  /// Workspace variant at the evaluated (X, X', payload); writes T and tau (m each). The
  /// status says whether T is within [T_min, T_max]; if no distribution is, T is the
  /// `nearest` one (a tension out of bounds, for the caller to report) and the status names
  /// the bound. Allocates nothing.
  TensionStatus inverse_dynamics(ModelEvaluation& ev, const RefVec& Xdd, OutVec tensions,
                                 OutVec torques) const;
  TensionStatus inverse_dynamics(ModelEvaluation& ev, const RefVec& Xdd, TensionMethod method,
                                 OutVec tensions, OutVec torques) const;
  /// Tensions that hold the robot still at X: L^T T = -D (inverse dynamics, X' = X'' = 0).
  /// With cables with weight (Cable::mass_per_length > 0) the catenaries' statics
  /// (sagging_distribute_tensions, docs/sag.md): T are the tensions at the winch ends and the
  /// bodies feel them along the catenaries' tangents; ev.sag holds the catenaries.
  VectorXd static_tensions(const RefVec& X, double payload = 0.0) const;
  /// Workspace variant: tensions that would hold the robot still at the evaluated X (the
  /// evaluated X' is ignored).
  TensionStatus static_tensions(ModelEvaluation& ev, OutVec tensions) const;
  TensionStatus static_tensions(ModelEvaluation& ev, TensionMethod method, OutVec tensions) const;
  /// Tensions T with L^T T = wrench at the evaluated X by `method` (the generalised wrench
  /// the cables must produce, n); with cables with weight the catenaries' statics, as
  /// static_tensions. @throws std::runtime_error as inverse_dynamics.
  TensionStatus distribute_tensions(ModelEvaluation& ev, const RefVec& wrench, TensionMethod method,
                                    OutVec tensions) const;
  /// The linear distribution L_static^T T = wrench with a given matrix (m x n) in place of
  /// ev.L (the sagging statics' tangent rows), by `method`; the straight cables' always.
  TensionStatus distribute_tensions_along(ModelEvaluation& ev, const RefMat& L_static,
                                          const RefVec& wrench, TensionMethod method,
                                          OutVec tensions) const;
  /// Tensions recovered from the motor equation: T = diag(1/r) (tau - j beta'' - c beta').
  VectorXd tensions_from_torques(const RefVec& X, const RefVec& Xd, const RefVec& Xdd,
                                 const RefVec& tau) const;
  /// Workspace variant at the evaluated (X, X'); writes T (m).
  void tensions_from_torques(const ModelEvaluation& ev, const RefVec& Xdd, const RefVec& tau,
                             OutVec tensions) const;
  /// 2-norm condition number of the cable wrench matrix -L^T at X (by SVD); +inf when the
  /// robot has fewer cables than coordinates or L is rank deficient.
  double wrench_condition_number(const RefVec& X) const;

 private:
  struct PointRef {
    int body;
    Eigen::Vector3d position;
  };
  void check_workspace(const char* function, const ModelEvaluation& ev) const;
  /// The kinematics of cable k's first segment over its pulley (pulleys_[k] set), with the
  /// next waypoint at `next`; a PulleyPoseError from the kernel is re-thrown naming `function`,
  /// the cable, its pulley point and the pose X.
  PulleyKinematics pulley_segment(const char* function, int k, const Eigen::Vector3d& next,
                                  const RefVec& X) const;
  /// The kinematics of cable k over its pulley at the inner point i (route_radius_[i] > 0),
  /// from the positions and velocities in ev; a PulleyPoseError is re-thrown naming `function`,
  /// the cable, the pulley's waypoint and the pose X.
  RoutePulleyKinematics route_segment(const char* function, int k, int i, const ModelEvaluation& ev,
                                      const RefVec& X) const;
  void compute_points(const RefVec& X, const RefVec& Xd, ModelEvaluation& ev) const;
  TensionStatus solve_tensions(const char* function, ModelEvaluation& ev, const RefMat& L,
                               TensionMethod method, OutVec tensions) const;
  void torques_from_tensions(const ModelEvaluation& ev, const RefVec& Xdd, const RefVec& tensions,
                             OutVec torques) const;

  RobotDescription description_;
  std::vector<PointRef> points_;    ///< every cable's waypoints, cable by cable
  std::vector<int> cable_offsets_;  ///< cable k owns points_[offsets[k] .. offsets[k+1])
  /// Per cable: the swivel pulley at its first waypoint, or none (the point model).
  std::vector<std::optional<SwivelPulley>> pulleys_;
  /// Per point of points_: the radius of the pulley at that inner waypoint (0: a point).
  std::vector<double> route_radius_;
  std::vector<int> free_coordinates_;
  VectorXd drum_radius_, rotor_inertia_, damping_;  ///< per cable motor (m)
  VectorXd inertia_weight_, damping_weight_;        ///< j/r^2 and c/r^2 (m)
  VectorXd tension_lower_, tension_upper_, tension_reference_, tension_weights_;  ///< (m)
};

}  // namespace cablerobot
