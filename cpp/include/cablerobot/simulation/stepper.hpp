// The closed loop advanced one control period at a time with a torque given from outside
// (docs/gym.md): what a reinforcement-learning environment (cablerobot.gym) steps.
//
// Step k, at t_k = k h (h = 1 / control_rate), in state x_k = [X; X'] (2n):
//   residual mode  tau_k = tau_SDRE(t_k, x_k) + u_k: the controller's gain re-solved at x_k
//                  (every step, as simulate(timing = "sampled") with gain_rate = control_rate)
//                  and its torque computed from x_k, the given residual u_k (m) added;
//   torque mode    tau_k = u_k: the controller is not evaluated.
// tau_k is held over [t_k, t_k+1] (zero-order hold) and the plant (the robot with its payload,
// the simulator's equations of motion) integrated by CVODE, stopping at t_k+1 (the torque
// jumps there; StepperSettings::restart_at_steps). The sample of step k is (t_k, x_k, tau_k), the
// state the torque is applied at: the constraint quantities (torque margin, position error,
// smallest tension, cable clearance) are evaluated there and checked by the one ConstraintMonitor
// (constraints.hpp) against the active constraints. Unlike simulate() the sampled loop's stability
// is not checked (a learned torque is no linear feedback). After reset() a step allocates nothing.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <vector>

#include "cablerobot/control/controller.hpp"
#include "cablerobot/model/cable_geometry.hpp"
#include "cablerobot/model/robot.hpp"
#include "cablerobot/simulation/constraints.hpp"
#include "cablerobot/simulation/cvode_integrator.hpp"
#include "cablerobot/trajectory/trajectory.hpp"

namespace cablerobot {

/// The robot under torques `tau` held constant (set between integrations): the plant of the
/// stepper and of the real-time plant process (realtime/plant.hpp). rhs() allocates nothing.
class HeldTorquePlant final : public OdeSystem {
 public:
  HeldTorquePlant(const Robot& robot, double payload);
  int size() const override { return 2 * n_; }
  void rhs(double t, const Eigen::Ref<const Eigen::VectorXd>& y,
           Eigen::Ref<Eigen::VectorXd> ydot) override;
  void set_payload(double payload) { payload_ = payload; }

  Eigen::VectorXd tau;  ///< (m) [N m]

 private:
  const Robot& robot_;
  double payload_;
  int n_;
  ModelEvaluation ws_;
  Eigen::VectorXd xdd_;
};

/// Settings of a ClosedLoopStepper.
struct StepperSettings {
  double control_rate = 1000.0;  ///< steps per second [Hz]
  double duration = -1.0;        ///< the episode's end [s]; < 0: the trajectory's duration
  double rtol = 1e-8;            ///< CVODE tolerances, as SimulationSettings
  double atol = 1e-10;
  double atol_velocity = 0.0;  ///< 0: atol / 1 ms
  long max_steps = 500000;     ///< CVODE steps allowed per control period
  /// CVodeReInit at every step (the torque jumps there) instead of continuing across the
  /// jump, which CVODE's error control handles (never stepping past t_k+1) as the
  /// simulator's sampled timing does by default (restart_at_gain_update). Off by default: a
  /// restart allocates inside SUNDIALS (3 allocations measured), continuing does not.
  bool restart_at_steps = false;
  /// Which constraints apply and their limits: a step whose sample breaks an active one
  /// reports it (StepOutcome::broken).
  Constraints constraints;
};

/// What one step found at its sample (t_k, x_k, tau_k).
struct StepOutcome {
  ConstraintSample sample;
  /// The first active constraint the sample breaks (kAllConstraints order); empty if none.
  std::optional<Constraint> broken;
  double limit = 0.0;  ///< the limit it broke
};

class ClosedLoopStepper {
 public:
  /// `controller`: the feedback of residual mode (any type without internal state: no
  /// integral action, no payload estimator); its model_payload is replaced at each reset().
  /// @throws std::invalid_argument for bad settings (rate, duration, tolerances, sizes, a
  ///         controller with internal state).
  ClosedLoopStepper(const Robot& robot, TrajectoryPtr trajectory,
                    const ControllerSettings& controller, const StepperSettings& settings);
  ClosedLoopStepper(const ClosedLoopStepper&) = delete;
  ClosedLoopStepper& operator=(const ClosedLoopStepper&) = delete;

  /// Starts an episode at t = 0 in x0 (2n; empty: the desired state at t = 0) with the
  /// plant's `payload` and the controller's `model_payload` [kg]. Allocates (the monitor).
  /// @throws std::invalid_argument for a bad state or payload.
  void reset(const Eigen::Ref<const Eigen::VectorXd>& x0, double payload, double model_payload);

  /// Advances one control period with `input` (m): the residual added to the controller's
  /// torque (residual = true) or the torque itself. Allocates nothing.
  /// @throws std::invalid_argument for an input of the wrong size or not finite, or a step
  ///         beyond the episode's end; std::logic_error before reset(); ControlError if the
  ///         SDRE finds no gain; SimulationError if CVODE fails.
  const StepOutcome& step(const Eigen::Ref<const Eigen::VectorXd>& input, bool residual);

  int num_coordinates() const { return n_; }
  int num_inputs() const { return m_; }
  double period() const { return h_; }
  /// The number of steps of an episode: floor(duration * control_rate).
  long num_steps() const { return num_steps_; }
  long steps_taken() const { return k_; }
  double time() const { return static_cast<double>(k_) * h_; }
  /// x_k after the last step (or the reset), and the desired [X_d; X_d'] at its time.
  const Eigen::VectorXd& state() const { return x_; }
  const Eigen::VectorXd& desired_state() const { return desired_state_; }
  /// The controller's torque at the last step (zero in torque mode) and the applied tau_k.
  const Eigen::VectorXd& controller_torques() const { return tau_controller_; }
  const Eigen::VectorXd& applied_torques() const { return tau_; }
  /// The motor torque limits at the last sample's speeds (Robot::torque_limits) [N m].
  const Eigen::VectorXd& torque_limits() const { return limits_; }
  /// The reports of the episode so far (worst values, first violations, margins).
  const ConstraintReports& reports() const;
  const Limits& limits() const { return resolved_limits_; }

 private:
  void evaluate_desired(double t);

  const Robot robot_;  // a copy: the controller and the workspaces refer to it
  TrajectoryPtr trajectory_;
  ControllerSettings controller_settings_;
  StepperSettings settings_;
  int n_, m_;
  double h_;
  long num_steps_;
  Limits resolved_limits_;
  std::unique_ptr<Controller> controller_;
  double payload_ = 0.0;
  ModelEvaluation plant_ws_;
  HeldTorquePlant plant_;
  std::unique_ptr<CvodeIntegrator> integrator_;
  std::unique_ptr<ConstraintMonitor> monitor_;
  CableInterference interference_;
  std::vector<Eigen::Vector3d> points_;
  DesiredMotion desired_;
  Eigen::VectorXd x_, desired_state_, tau_, tau_controller_, speeds_, tensions_, limits_,
      acceleration_;
  long k_ = 0;
  StepOutcome outcome_;
};

}  // namespace cablerobot
