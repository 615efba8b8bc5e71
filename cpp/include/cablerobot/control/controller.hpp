// Motor-torque controllers of a cable robot, behind one interface.
//
// State x = [X; X'] (2n), inputs tau (m motor torques). Every controller works with its own
// model of the robot: the same Robot, but with the payload it assumes (model_payload), which
// may differ from the plant's (load uncertainty, the paper's Figs. 7 and 12).
//   SDRE:             tau = tau_ff(t) - K(x) (x - x_d),  K re-solved at each gain update
//   LQR:              the same law, K computed once at the home pose [X_home; 0]
//   open loop:        tau = tau_ff(t)
//   computed torque:  tau = inverse dynamics of X''_d + Kd (X'_d - X') + Kp (X_d - X)
//                     at the current (X, X')
// tau_ff = inverse dynamics of the desired (X_d, X'_d, X''_d) with the controller's model.
// See docs/controllers.md.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "cablerobot/control/control_error.hpp"
#include "cablerobot/model/robot.hpp"

namespace cablerobot {

/// The desired motion at one time t (each vector n).
struct DesiredMotion {
  double t = 0.0;
  Eigen::VectorXd X, Xd, Xdd;
  DesiredMotion() = default;
  explicit DesiredMotion(int n)
      : X(Eigen::VectorXd::Zero(n)), Xd(Eigen::VectorXd::Zero(n)), Xdd(Eigen::VectorXd::Zero(n)) {}
};

/// What the plant received over the interval that ended at a measurement, as the caller (the
/// simulator) knows it; the controller itself knows only what it commanded. Sampled timing
/// holds one torque over the interval: with a computation delay the one computed a sample
/// earlier, and with a measurement delay the measured interval lies d samples back, so neither
/// is the controller's present command; saturating motors clip it (at each end's speeds).
struct AppliedTorques {
  /// false: no interval of the plant ends at this measurement (a measurement delay still
  /// repeats the first state): the payload estimate is not updated from it.
  bool known = false;
  Eigen::VectorXd start;  ///< just after the previous measurement (m) [N m]
  Eigen::VectorXd end;    ///< just before this measurement (m) [N m]
  AppliedTorques() = default;
  explicit AppliedTorques(int m) : start(Eigen::VectorXd::Zero(m)), end(Eigen::VectorXd::Zero(m)) {}
};

/// Counters a controller keeps over a run.
struct ControllerDiagnostics {
  long gain_updates = 0;           ///< CARE solves (SDRE)
  long care_fallbacks = 0;         ///< warm solves that fell back to the Schur method
  long care_iterations = 0;        ///< Newton corrections, summed
  double max_care_residual = 0.0;  ///< largest relative CARE residual
  long gravity_terms_dropped = 0;  ///< gravity factors left out near z = 0 (see sdre.hpp)
  long state_advances = 0;         ///< advance() calls that moved an internal state
  long integral_frozen = 0;        ///< advances with the integral held (anti-windup)
  long estimator_skipped = 0;      ///< advances without an estimator update (saturated)
  long estimate_clamped = 0;       ///< advances whose payload estimate was < 0 (model uses 0)
  /// Gain updates that kept the previous CARE solution (GainUpdatePolicy::reuse_tolerance):
  /// not counted in gain_updates, which counts the solves.
  long gain_solves_skipped = 0;
  /// The largest estimated relative gain error of a kept solution (0 if none; see
  /// GainUpdatePolicy::reuse_tolerance).
  double max_skip_error_estimate = 0.0;
  double model_payload = 0.0;  ///< the model's payload now (the estimate, with one) [kg]
};

/// How a controller with a state-dependent gain (SDRE) updates it between and at updates;
/// the simulator sets it for each run (SimulationSettings::gain_hold, gain_tolerance). The
/// defaults are the plain law: the gain held between updates, every update solves.
struct GainUpdatePolicy {
  /// First-order hold: between two updates at t_{k-1} < t_k the gain is extrapolated in time,
  /// K(t) = K_k + (t - t_k) (K_k - K_{k-1}) / (t_k - t_{k-1}) for t - t_k up to t_k - t_{k-1}
  /// (held beyond: the extrapolation never reaches further than the last interval); at the
  /// first update, held. false: held (zero-order).
  bool first_order_hold = false;
  /// Skip the CARE solve of an update when the gain of the previous solution P,
  /// R^-1 B(x)^T P, is estimated within this relative error (Frobenius) of the new gain:
  /// estimate = ratio * r, r = P's relative CARE residual for the new (A(x), B(x)) (as
  /// CareInfo::relative_residual), ratio = the gain error per unit residual measured at the
  /// last solve (the error of P is the closed-loop Lyapunov operator's inverse applied to the
  /// residual, linear to first order). At most 16 updates in a row are kept. 0: every update
  /// solves. (The solver's rigorous bound, condition estimate x residual, overestimates the
  /// gain error by about 1e6 on the paper's path and would never allow a skip:
  /// docs/simulation.md "Skipping CARE solves".)
  double reuse_tolerance = 0.0;
};

/// One controller. Not thread-safe (it keeps workspaces and warm starts): one per run.
class Controller {
 public:
  /// @throws std::invalid_argument for a negative or non-finite model payload.
  Controller(const Robot& robot, double model_payload);
  virtual ~Controller() = default;
  Controller(const Controller&) = delete;
  Controller& operator=(const Controller&) = delete;

  /// "sdre", "lqr", "open_loop", "computed_torque".
  virtual std::string name() const = 0;
  /// Whether update_gain() does any work (only the SDRE re-solves its gain).
  virtual bool has_state_dependent_gain() const { return false; }
  /// Whether tau depends on the state at all (false for open loop).
  virtual bool has_feedback() const { return true; }
  /// Whether the controller keeps a state of its own (an integral, a payload estimate) that
  /// advance() moves on: the simulator then calls advance() once per gain update
  /// (continuous timing) or control sample (sampled timing).
  virtual bool has_internal_state() const { return false; }
  /// Advances the internal state from the previous call to time t (dt = t - previous t, 0 at
  /// the first call) with the measured state x_measured (2n) and the desired motion at t.
  /// A no-op for controllers without internal state. Allocates nothing.
  /// The controller's own commands stand for the torque the plant received (continuous
  /// timing: the feedback is applied as it is computed; the controller process).
  virtual void advance(double t, const DesiredMotion& desired,
                       const Eigen::Ref<const Eigen::VectorXd>& x_measured, double dt);
  /// The same, with the torques the plant received over the interval that ended at
  /// x_measured (sampled timing, delays, saturation: see AppliedTorques); the payload
  /// estimator's regressor uses them. The default ignores them (no estimator).
  virtual void advance(double t, const DesiredMotion& desired,
                       const Eigen::Ref<const Eigen::VectorXd>& x_measured, double dt,
                       const AppliedTorques& applied);
  /// Integral states the linearised loop must carry (the sampled-loop stability check): k
  /// states that every advance() moves by z += dt S (x - x_d) before the torques are computed,
  /// acting on the torques through dtau/dz. 0 (the default): none.
  virtual int num_integral_states() const { return 0; }
  /// S (k x 2n, the integrated coordinates' rows of the identity) and dtau/dz (m x k) for
  /// num_integral_states() = k. @throws std::invalid_argument for outputs of the wrong size.
  virtual void integral_linearisation(Eigen::Ref<Eigen::MatrixXd> selection,
                                      Eigen::Ref<Eigen::MatrixXd> torque_per_integral) const;
  /// Forgets warm starts, cached values and counters: the next run starts afresh.
  virtual void reset();
  /// Re-computes the gain from the state x at time t (SDRE: state-dependent matrices and a
  /// warm-started CARE); a no-op for the others. The gain is then held until the next call.
  /// @throws ControlError if no stabilising gain exists at x.
  virtual void update_gain(double t, const Eigen::Ref<const Eigen::VectorXd>& x);
  /// How update_gain() and the torques treat the gain (see GainUpdatePolicy); kept across
  /// reset(). @throws std::invalid_argument for a negative or non-finite tolerance.
  void set_gain_update_policy(const GainUpdatePolicy& policy);
  const GainUpdatePolicy& gain_update_policy() const { return gain_policy_; }
  /// Motor torques tau (m) at state x for the desired motion at desired.t. Allocates nothing.
  virtual void torques(const DesiredMotion& desired, const Eigen::Ref<const Eigen::VectorXd>& x,
                       Eigen::Ref<Eigen::VectorXd> tau) = 0;
  virtual ControllerDiagnostics diagnostics() const {
    ControllerDiagnostics d = diagnostics_;
    d.model_payload = model_payload_;
    return d;
  }

  const Robot& robot() const { return robot_; }
  /// The payload the controller's model assumes now [kg] (the estimate, with an estimator).
  double model_payload() const { return model_payload_; }
  int num_states() const { return 2 * robot_.num_coordinates(); }
  int num_inputs() const { return robot_.num_cables(); }

 protected:
  /// tau_ff at desired.t: inverse dynamics of (X_d, X'_d, X''_d) with the controller's model
  /// (cached: the many right-hand-side evaluations at one time share it).
  const Eigen::VectorXd& feedforward(const DesiredMotion& desired);
  /// Replaces the model's payload (an estimate) and drops the cached feedforward.
  void set_model_payload(double payload) {
    model_payload_ = payload;
    feedforward_valid_ = false;
  }

  const Robot& robot_;
  double model_payload_;
  ModelEvaluation model_;  // the controller's model, for the feedforward and others
  ControllerDiagnostics diagnostics_;
  GainUpdatePolicy gain_policy_;

 private:
  Eigen::VectorXd feedforward_torques_;
  Eigen::VectorXd feedforward_tensions_;
  double feedforward_time_;
  bool feedforward_valid_ = false;
};

/// Which controller.
enum class ControllerType { kSdre, kLqr, kOpenLoop, kComputedTorque };

/// "sdre" / "lqr" / "open_loop" / "computed_torque". @throws std::invalid_argument.
ControllerType parse_controller_type(const std::string& name);
std::string to_string(ControllerType type);

/// Default of ControllerSettings::gravity_factor_min_height [m] (the one place; Python binds
/// it as _core.DEFAULT_GRAVITY_FACTOR_MIN_HEIGHT).
inline constexpr double kDefaultGravityFactorMinHeight = 0.01;

/// Default weight of each integral state [per (m s)^2], see IntegralActionSettings.
inline constexpr double kDefaultIntegralWeight = 2.0e4;
/// Default forgetting time of the payload estimator [s], see PayloadEstimatorSettings.
inline constexpr double kDefaultEstimatorForgettingTime = 0.1;

/// How the integral is protected against wind-up while a motor's command is beyond the
/// torque-speed envelope (Robot::torque_limits at the measured motor speeds).
enum class AntiWindup {
  kConditional,  ///< conditional integration: the integral is held while any motor is beyond
  kNone,         ///< always integrate (for comparison)
};
/// "conditional" / "none". @throws std::invalid_argument naming the field.
AntiWindup parse_anti_windup(const std::string& name);
std::string to_string(AntiWindup mode);

/// Integral action of the SDRE/LQR (docs/controllers.md, "Integral action"): the state is
/// augmented with z' = X_i - X_d,i for the chosen coordinates i and the gain computed for the
/// augmented pair (2n + k states).
struct IntegralActionSettings {
  bool enabled = false;
  /// Coordinates "<body>.<x|y|z|psi|theta|phi>" (body names of the robot description); empty:
  /// the end-effector's x, y, z.
  std::vector<std::string> coordinates;
  /// Weight of each integral state in the augmented Q (k, > 0: a zero weight leaves the
  /// integral out of the cost and the augmented CARE without a stabilising solution); empty:
  /// kDefaultIntegralWeight.
  Eigen::VectorXd weights;
  AntiWindup anti_windup = AntiWindup::kConditional;
};

/// Online estimate of the payload mass (docs/controllers.md, "Payload estimation"): recursive
/// least squares with exponential forgetting on the residual of the equations of motion, the
/// estimate fed to the controller's model (feedforward and SDRE matrices).
struct PayloadEstimatorSettings {
  bool enabled = false;
  /// Forgetting time [s] (> 0): the information is weighted exp(-age / forgetting_time).
  double forgetting_time = kDefaultEstimatorForgettingTime;
  /// Information of the initial estimate (model_payload), >= 0, in the units of the summed
  /// squared regressor [(m/s^2)^2]: one update at rest adds about |g|^2 = 96 per payload
  /// coordinate row, so the default 1 makes the first updates decide.
  double prior_weight = 1.0;
};

/// Everything that defines a controller; empty matrices/vectors mean the defaults.
struct ControllerSettings {
  ControllerType type = ControllerType::kSdre;
  double model_payload = 0.0;  ///< the payload the controller's model assumes [kg]
  Eigen::MatrixXd Q;           ///< SDRE/LQR state weight (2n x 2n); default 100 I
  Eigen::MatrixXd R;           ///< SDRE/LQR input weight (m x m); default 0.1 I
  Eigen::VectorXd kp;          ///< computed torque, diagonal of Kp (n) [1/s^2]; default 2500
  Eigen::VectorXd kd;          ///< computed torque, diagonal of Kd (n) [1/s]; default 100
  /// SDRE gravity factor G_ii = D_i / X_i is left out where |X_i| is below this [m].
  double gravity_factor_min_height = kDefaultGravityFactorMinHeight;
  IntegralActionSettings integral;     ///< SDRE/LQR only; off by default
  PayloadEstimatorSettings estimator;  ///< SDRE/LQR only; off by default
};

/// Default weights and gains (the paper's Table 1; computed torque: omega_n = 50 rad/s,
/// critically damped).
inline constexpr double kDefaultStateWeight = 100.0;
inline constexpr double kDefaultInputWeight = 0.1;
inline constexpr double kDefaultComputedTorqueFrequency = 50.0;  // rad/s

/// A fresh controller for `robot` (which must outlive it).
/// @throws std::invalid_argument for weights/gains of the wrong size or invalid values.
std::unique_ptr<Controller> make_controller(const Robot& robot, const ControllerSettings& settings);

}  // namespace cablerobot
