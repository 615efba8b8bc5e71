// The reference controllers next to the SDRE: open loop and computed torque (docs/controllers.md).
#pragma once

#include <Eigen/Core>

#include "cablerobot/control/controller.hpp"

namespace cablerobot {

/// tau = tau_ff: inverse dynamics of the desired motion with the controller's model, no
/// feedback. With an exact model the plant follows the path up to integration error.
class OpenLoopController final : public Controller {
 public:
  OpenLoopController(const Robot& robot, double model_payload);
  std::string name() const override { return "open_loop"; }
  bool has_feedback() const override { return false; }
  void torques(const DesiredMotion& desired, const Eigen::Ref<const Eigen::VectorXd>& x,
               Eigen::Ref<Eigen::VectorXd> tau) override;
};

/// Computed torque (PD on the error through the inverse dynamics, the classical baseline):
///   X''_cmd = X''_d + Kd (X'_d - X') + Kp (X_d - X),
///   tau = inverse dynamics of X''_cmd at the current (X, X') with the controller's model.
/// With an exact model the error obeys e'' + Kd e' + Kp e = 0 per coordinate; the defaults
/// Kp = w^2, Kd = 2 w with w = 50 rad/s make that critically damped with a 20 ms time
/// constant (docs/controllers.md says why).
class ComputedTorqueController final : public Controller {
 public:
  /// kp, kd: the diagonals of Kp, Kd (n each, finite, >= 0).
  /// @throws std::invalid_argument for wrong sizes or negative / non-finite gains.
  ComputedTorqueController(const Robot& robot, double model_payload, Eigen::VectorXd kp,
                           Eigen::VectorXd kd);
  std::string name() const override { return "computed_torque"; }
  void torques(const DesiredMotion& desired, const Eigen::Ref<const Eigen::VectorXd>& x,
               Eigen::Ref<Eigen::VectorXd> tau) override;
  const Eigen::VectorXd& kp() const { return kp_; }
  const Eigen::VectorXd& kd() const { return kd_; }

 private:
  Eigen::VectorXd kp_, kd_;
  ModelEvaluation current_;  // the controller's model at the current state
  Eigen::VectorXd commanded_acceleration_, tensions_;
};

}  // namespace cablerobot
