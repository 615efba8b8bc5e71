// The elastic-cable plant (docs/elastic.md): the bodies and the motors are separate bodies
// joined by stretchable cables, integrated by CVODE (BDF) with the slack and re-tension
// instants located by root finding.
//
// State y = [X (n), X' (n), beta (m), beta' (m)]. Cable k (axial stiffness EA_k, Kelvin-Voigt
// damping CA_k) has the unstretched length l0_k = l0ref_k - r_k beta_k, the stretch
// e_k = l_k(X) - l0_k and the stretch rate e_k' = L_k X' + r_k beta_k'; with k_k = EA_k / l0_k
// and c_k = CA_k / l0_k its tension is
//   T_k = 0                              when the cable is slack (e_k <= 0),
//   T_k = max(k_k e_k + c_k e_k', 0)     when it is taut;
//   M X'' + h + D = -L^T T,   j beta'' + c_m beta' = tau - r T.
// Each cable is taut or slack over an integration segment (so the right-hand side is smooth
// within it); CVODE's root finding (CVodeRootInit on g_k = e_k) stops at the instant a cable
// goes slack (e_k falls through 0) or re-tensions (rises through 0), the event is recorded,
// the cable's mode flips and the integration restarts there.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "cablerobot/control/controller.hpp"
#include "cablerobot/model/robot.hpp"
#include "cablerobot/simulation/cvode_integrator.hpp"
#include "cablerobot/simulation/interrupt.hpp"
#include "cablerobot/trajectory/trajectory.hpp"

namespace cablerobot {

/// A cable going slack or re-tensioning.
struct CableEvent {
  double time = 0.0;  ///< [s]
  int cable = -1;
  bool slack = true;  ///< true: went slack (stretch fell to 0); false: re-tensioned
  friend bool operator==(const CableEvent& a, const CableEvent& b) {
    return a.time == b.time && a.cable == b.cable && a.slack == b.slack;
  }
};

/// The motor torques at time t and state y (see the layout above), written into tau (m).
/// Called at every right-hand-side evaluation: it must not allocate.
using ElasticTorqueLaw = std::function<void(double t, const Eigen::Ref<const Eigen::VectorXd>& y,
                                            Eigen::Ref<Eigen::VectorXd> tau)>;

/// What the closed loop's controller sees (docs/elastic.md, "What the controller measures").
enum class ElasticMeasurement {
  state,     ///< the bodies' true state [X, X']
  encoders,  ///< the motor angles and rates only: the pose from the wound lengths
};

/// Settings of an elastic-plant run.
struct ElasticSettings {
  double duration = 1.0;    ///< [s], > 0
  double output_dt = 1e-3;  ///< sample interval [s], > 0
  double payload = 0.0;     ///< [kg] on the payload body
  double rtol = 1e-8;
  double atol = 1e-10;          ///< absolute tolerance of X and beta [m, rad]
  double atol_velocity = 1e-7;  ///< of X' and beta' [m/s, rad/s]
  /// EA per cable [N] (m); empty: the robot file's (every cable must then have `ea`).
  Eigen::VectorXd axial_stiffness;
  /// CA per cable [N s] (m); empty: the robot file's (0 where absent).
  Eigen::VectorXd axial_damping;
  long max_steps = 500000;
  /// Closed loop only: gain updates per second [Hz] (continuous timing: the gain is held
  /// between updates, the torque follows the state).
  double gain_rate = 1000.0;
  /// Closed loop only: what the controller measures.
  ElasticMeasurement measurement = ElasticMeasurement::state;
  /// Closed loop with encoders: add the expected stretch T / k (the controller's model's
  /// inverse-dynamics tensions at the desired motion, with `model_axial_stiffness`) to the
  /// wound lengths before the forward kinematics. false: the rigid estimate.
  bool stretch_compensation = false;
  /// The EA [N] the controller's model assumes (m); empty: the plant's.
  Eigen::VectorXd model_axial_stiffness;
  /// Encoders only: standard deviations of the Gaussian noise on the motor angles [rad] and
  /// rates [rad/s] the controller reads, drawn per gain update and held in between (as the
  /// rigid simulator's continuous timing does); 0: none.
  double measurement_noise_angle = 0.0;
  double measurement_noise_rate = 0.0;
  std::uint64_t noise_seed = 0;  ///< of the run's noise (equal seeds, equal runs)
  InterruptCheck interrupt;
};

/// What an elastic-plant run records: N samples every output_dt (and at the end).
struct ElasticResult {
  Eigen::VectorXd t;               ///< (N) [s]
  Eigen::MatrixXd X, Xd;           ///< (N x n)
  Eigen::MatrixXd beta, beta_dot;  ///< (N x m) motor angles [rad] and speeds [rad/s]
  Eigen::MatrixXd tensions;        ///< (N x m) [N]; exactly 0 while a cable is slack
  Eigen::MatrixXd stretch;         ///< (N x m) e = l - l0 [m]
  Eigen::MatrixXd torques;         ///< (N x m) [N m]
  Eigen::MatrixXd X_desired;       ///< (N x n) closed loop: the trajectory; else empty
  /// (N x 2n) closed loop: the state the controller saw ([X, X'] or the encoders' estimate)
  Eigen::MatrixXd x_measured;
  Eigen::VectorXd unstretched_reference;  ///< l0ref (m): l0 at beta = 0 [m]
  std::vector<CableEvent> events;         ///< slack / re-tension events in time order
  CvodeStatistics integrator;
  long root_evaluations = 0;
};

/// Runs the elastic plant from X0, X0' (motor angles 0 and at rest) with the cables' unstretched
/// lengths set so that they carry `T0` at X0 (l0ref = l EA / (EA + T0); T0 >= 0, m), under
/// `torques`.
/// @throws std::invalid_argument for bad sizes, a cable without EA, a motor without inertia
///         (j = 0 makes its equation algebraic), bad settings.
/// @throws SimulationError if CVODE fails; Interrupted when settings.interrupt says so.
ElasticResult simulate_elastic(const Robot& robot, const Eigen::VectorXd& X0,
                               const Eigen::VectorXd& Xd0, const Eigen::VectorXd& T0,
                               const ElasticTorqueLaw& torques, const ElasticSettings& settings);

/// Tested with damped cables (docs/elastic.md); with CA = 0 computed torque and LQR on
/// dual_stage diverge (the undamped cable-motor modes under feedback of the bodies only).
/// Closed loop: `controller` (reset here; built on its own model of the robot) drives the
/// elastic plant `plant` along `trajectory` for settings.duration (<= 0: the trajectory's),
/// seeing the bodies' state [X, X'] (or, with settings.measurement = encoders, the estimate
/// of cablerobot/model/encoder_estimate.hpp from the motor angles and rates, calibrated with
/// the plant's unstretched lengths at beta = 0) and re-solving its gain every 1 / gain_rate s. The
/// run starts on the trajectory at t = 0 with the cables carrying the plant's (rigid) inverse-
/// dynamics tensions there. Controllers with an internal state (integral action, payload
/// estimation) are not supported yet (std::invalid_argument).
/// @throws std::invalid_argument as above or if those tensions are not all >= 0.
ElasticResult simulate_elastic(const Robot& plant, const Trajectory& trajectory,
                               Controller& controller, const ElasticSettings& settings);

}  // namespace cablerobot
