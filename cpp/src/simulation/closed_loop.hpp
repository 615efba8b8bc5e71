// The closed loop as an ODE for CVODE, the motors' saturation and the stability check of the
// sampled loop (closed_loop.cpp). Internal to the simulation layer.
#pragma once

#include <Eigen/Core>

#include "cablerobot/control/controller.hpp"
#include "cablerobot/model/robot.hpp"
#include "cablerobot/simulation/cvode_integrator.hpp"
#include "cablerobot/simulation/duration_recorder.hpp"
#include "cablerobot/simulation/simulator.hpp"
#include "cablerobot/trajectory/trajectory.hpp"
#include "measurement.hpp"

namespace cablerobot::simulator_detail {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// ---- plant options (docs/simulation.md "Plant options") ----------------------------------

// What the motors deliver for the command `commanded` with saturate_motors: clipped to the
// torque-speed envelope at the plant's motor speeds (`plant` evaluated at the state; the
// envelope is Robot::torque_limits, its one definition). Beyond the free speed the envelope
// is empty (a negative limit) and the motor delivers nothing. `speeds` and `limits` are
// scratch (m).
void saturate(const Robot& robot, const ModelEvaluation& plant,
              const Eigen::Ref<const VectorXd>& commanded, Eigen::Ref<VectorXd> applied,
              VectorXd& speeds, VectorXd& limits);

// The closed loop as an ODE: x' = [X'; X''], X'' from the plant's motor-augmented dynamics
// under the controller's torques.
class ClosedLoop final : public OdeSystem {
 public:
  ClosedLoop(const Robot& robot, const Trajectory& trajectory, Controller& controller,
             const SimulationSettings& settings);

  int size() const override { return 2 * n_; }

  void rhs(double t, const Eigen::Ref<const VectorXd>& y, Eigen::Ref<VectorXd> ydot) override;

  // The desired motion at t (cached: many evaluations share one time).
  const DesiredMotion& desired(double t);

  // Controller torques at (t, y), timed.
  void feedback(double t, const Eigen::Ref<const VectorXd>& y, Eigen::Ref<VectorXd> tau);

  void update_gain(double t, const Eigen::Ref<const VectorXd>& y);

  // A gain update (continuous timing) or control sample (sampled timing) at t: the
  // controller's internal state (integral, payload estimate) advanced to t, then the gain
  // re-solved if `gain_due`; timed together as one gain update.
  // `applied`: the torques the plant received over the interval that ended at the
  // measurement y (sampled timing, close_interval), or null (the controller's own commands).
  void control_update(double t, const Eigen::Ref<const VectorXd>& y, bool gain_due,
                      const AppliedTorques* applied = nullptr);

  // X'' of the plant (with its payload) at state y under torques tau; leaves the plant's
  // model evaluated at y in plant().
  void plant_acceleration(const Eigen::Ref<const VectorXd>& y,
                          const Eigen::Ref<const VectorXd>& tau, Eigen::Ref<VectorXd> Xdd);

  // ---- the torques the plant received, per control interval (sampled timing) -------------
  // For a controller with internal state (the payload estimator's regressor): each interval
  // [t_k, t_k+1) holds one torque; what the plant received at its two ends (clipped at the
  // speeds there with saturate_motors) is kept for the last delay + 1 intervals, since the
  // controller's measurement at sample k ends the interval of sample k - delay - 1.

  // At control sample k, in state x, before the controller runs: closes the interval of
  // sample k - 1 and returns the torques of the interval that ended at what the controller
  // sees now (known = false before the first), or null when not tracked.
  const AppliedTorques* close_interval(const VectorXd& x);

  // At control sample k, in state x, once the torques of the sample are held: opens its
  // interval with what the plant receives from now on.
  void open_interval(const VectorXd& x);

  void set_held_torques(const Eigen::Ref<const VectorXd>& tau) { held_tau_ = tau; }
  // Sampled timing, at control sample k with the torques `tau` computed there: holds them,
  // or, with computation_delay, the ones computed at sample k - 1 (at k = 0: `tau`).
  void hold_computed_torques(const VectorXd& tau);
  // At an output sample: the torques applied for the command `commanded` at the plant's
  // state (plant() evaluated there) into `applied`, the clipping into `clipping`.
  void apply(const VectorXd& commanded, VectorXd& applied, VectorXd& clipping);
  Measurement& measurement() { return measurement_; }
  const VectorXd& held_torques() const { return held_tau_; }
  const VectorXd& last_torques() const { return tau_; }
  ModelEvaluation& plant() { return plant_; }

  DurationRecorder feedback_times;
  DurationRecorder gain_times;

 private:
  // What the plant receives for the command `commanded` at state x, into delivered_.
  void deliver(const VectorXd& commanded, const VectorXd& x);

  const Robot& robot_;
  const Trajectory& trajectory_;
  Controller& controller_;
  const SimulationSettings& settings_;
  int n_, m_;
  ModelEvaluation plant_;
  DesiredMotion desired_;
  bool desired_valid_ = false;
  bool advanced_ = false;
  double last_advance_ = 0.0;
  bool computed_any_ = false;  // a control sample has computed torques (computation_delay)
  Measurement measurement_;
  VectorXd tau_, held_tau_, pending_tau_, applied_, speeds_, limits_, acceleration_;
  // The applied torques per control interval (close_interval, open_interval).
  bool track_applied_;
  int interval_delay_;
  MatrixXd interval_start_, interval_end_;  // (m x delay + 1), interval k in column k mod
  VectorXd open_start_, delivered_;
  long intervals_ = 0;  // closed intervals
  bool interval_open_ = false;
  AppliedTorques applied_interval_;
};

// Spectral radius of the zero-order-hold closed loop linearised at (t, x): the plant's
// Jacobians (A_p, B_p) and the controller's dtau/dx (gain frozen) by central differences,
// [Phi Gamma] = the top of exp([[A_p, B_p], [0, 0]] h), closed loop Phi + Gamma dtau/dx.
// A loop delay of D >= 1 samples (measurement + computation) applies u_k = K x_{k-D}: the
// loop is augmented with the D torques in flight, z = [x_k; K x_{k-1}; ...; K x_{k-D}],
// z_{k+1} = [[Phi, 0 ... 0, Gamma], [K, 0 ... 0], [0, I, 0 ...], ...] z_k (s + m D states).
// Integral action (k states, Controller::integral_linearisation): at each sample the
// controller first integrates, z += h S x_seen, then computes tau = K x_seen + K_z z. With
// zeta_j the integral before the sample that sees measurement j, the torque from it is
// u_j = (K + h K_z S) x_j + K_z zeta_j and zeta_{j+1} = zeta_j + h S x_j: the plant's state is
// extended to [x; zeta] with Phi_e = [[Phi, 0], [h S, I]], Gamma_e = [Gamma; 0] and the gain
// K_e = [K + h K_z S, K_z], and the delay is handled as above (s + k + m D states).
double zoh_spectral_radius(ClosedLoop& loop, Controller& controller, double t, const VectorXd& x,
                           const VectorXd& tau, double period, int delay);

}  // namespace cablerobot::simulator_detail
