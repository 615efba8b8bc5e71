#include "cablerobot/control/baseline_controllers.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace cablerobot {

OpenLoopController::OpenLoopController(const Robot& robot, double model_payload)
    : Controller(robot, model_payload) {}

void OpenLoopController::torques(const DesiredMotion& desired,
                                 const Eigen::Ref<const Eigen::VectorXd>& /*x*/,
                                 Eigen::Ref<Eigen::VectorXd> tau) {
  tau = feedforward(desired);
}

namespace {

void check_gains(const char* which, const Eigen::VectorXd& gains, int n) {
  if (gains.size() != n)
    throw std::invalid_argument(std::string("ComputedTorque fails: ") + which + " has size " +
                                std::to_string(gains.size()) + ", expected " + std::to_string(n) +
                                " (one gain per coordinate)");
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(gains(i)) || gains(i) < 0.0)
      throw std::invalid_argument(std::string("ComputedTorque fails: ") + which + "[" +
                                  std::to_string(i) + "] must be finite and >= 0");
}

}  // namespace

ComputedTorqueController::ComputedTorqueController(const Robot& robot, double model_payload,
                                                   Eigen::VectorXd kp, Eigen::VectorXd kd)
    : Controller(robot, model_payload),
      kp_(std::move(kp)),
      kd_(std::move(kd)),
      current_(robot.make_workspace()),
      commanded_acceleration_(Eigen::VectorXd::Zero(robot.num_coordinates())),
      tensions_(Eigen::VectorXd::Zero(robot.num_cables())) {
  check_gains("kp", kp_, robot.num_coordinates());
  check_gains("kd", kd_, robot.num_coordinates());
}

void ComputedTorqueController::torques(const DesiredMotion& desired,
                                       const Eigen::Ref<const Eigen::VectorXd>& x,
                                       Eigen::Ref<Eigen::VectorXd> tau) {
  const int n = robot_.num_coordinates();
  const auto X = x.head(n);
  const auto V = x.tail(n);
  commanded_acceleration_ =
      desired.Xdd + kd_.cwiseProduct(desired.Xd - V) + kp_.cwiseProduct(desired.X - X);
  robot_.evaluate(X, V, model_payload_, current_);
  robot_.inverse_dynamics(current_, commanded_acceleration_, tensions_, tau);
}

}  // namespace cablerobot
