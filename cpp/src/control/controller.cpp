#include "cablerobot/control/controller.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "cablerobot/base/format.hpp"
#include "cablerobot/control/baseline_controllers.hpp"
#include "cablerobot/control/sdre.hpp"

namespace cablerobot {
namespace {

void check_model_payload(double payload) {
  if (!std::isfinite(payload) || payload < 0.0)
    throw std::invalid_argument(
        "Controller fails: model_payload must be a finite mass >= 0 kg, "
        "got " +
        format_number(payload));
}

}  // namespace

Controller::Controller(const Robot& robot, double model_payload)
    : robot_(robot),
      model_payload_((check_model_payload(model_payload), model_payload)),
      model_(robot.make_workspace()),
      feedforward_torques_(Eigen::VectorXd::Zero(robot.num_cables())),
      feedforward_tensions_(Eigen::VectorXd::Zero(robot.num_cables())),
      feedforward_time_(0.0) {}

void Controller::reset() {
  feedforward_valid_ = false;
  diagnostics_ = ControllerDiagnostics{};
}

void Controller::update_gain(double, const Eigen::Ref<const Eigen::VectorXd>&) {}

void Controller::set_gain_update_policy(const GainUpdatePolicy& policy) {
  if (!(policy.reuse_tolerance >= 0.0) || !std::isfinite(policy.reuse_tolerance))
    throw std::invalid_argument(
        "set_gain_update_policy fails: reuse_tolerance must be a finite number >= 0, got " +
        format_number(policy.reuse_tolerance));
  gain_policy_ = policy;
}

void Controller::advance(double, const DesiredMotion&, const Eigen::Ref<const Eigen::VectorXd>&,
                         double) {}

void Controller::advance(double t, const DesiredMotion& desired,
                         const Eigen::Ref<const Eigen::VectorXd>& x_measured, double dt,
                         const AppliedTorques&) {
  advance(t, desired, x_measured, dt);
}

void Controller::integral_linearisation(Eigen::Ref<Eigen::MatrixXd> selection,
                                        Eigen::Ref<Eigen::MatrixXd> torque_per_integral) const {
  if (selection.size() != 0 || torque_per_integral.size() != 0)
    throw std::invalid_argument("integral_linearisation fails: the " + name() +
                                " controller has no integral states (expected empty outputs)");
}

AntiWindup parse_anti_windup(const std::string& name) {
  if (name == "conditional") return AntiWindup::kConditional;
  if (name == "none") return AntiWindup::kNone;
  throw std::invalid_argument(
      "parse_anti_windup fails: integral.anti_windup must be 'conditional' or 'none', got '" +
      name + "'");
}

std::string to_string(AntiWindup mode) {
  return mode == AntiWindup::kConditional ? "conditional" : "none";
}

const Eigen::VectorXd& Controller::feedforward(const DesiredMotion& desired) {
  if (feedforward_valid_ && desired.t == feedforward_time_) return feedforward_torques_;
  robot_.evaluate(desired.X, desired.Xd, model_payload_, model_);
  robot_.inverse_dynamics(model_, desired.Xdd, feedforward_tensions_, feedforward_torques_);
  feedforward_time_ = desired.t;
  feedforward_valid_ = true;
  return feedforward_torques_;
}

ControllerType parse_controller_type(const std::string& name) {
  if (name == "sdre") return ControllerType::kSdre;
  if (name == "lqr") return ControllerType::kLqr;
  if (name == "open_loop") return ControllerType::kOpenLoop;
  if (name == "computed_torque") return ControllerType::kComputedTorque;
  throw std::invalid_argument(
      "parse_controller_type fails: controller must be 'sdre', 'lqr', 'open_loop' or "
      "'computed_torque', got '" +
      name + "'");
}

std::string to_string(ControllerType type) {
  switch (type) {
    case ControllerType::kSdre:
      return "sdre";
    case ControllerType::kLqr:
      return "lqr";
    case ControllerType::kOpenLoop:
      return "open_loop";
    case ControllerType::kComputedTorque:
      return "computed_torque";
  }
  return "unknown";
}

std::unique_ptr<Controller> make_controller(const Robot& robot,
                                            const ControllerSettings& settings) {
  const int n = robot.num_coordinates();
  const int m = robot.num_cables();
  const bool riccati =
      settings.type == ControllerType::kSdre || settings.type == ControllerType::kLqr;
  if (!riccati && settings.integral.enabled)
    throw std::invalid_argument(
        "make_controller fails: integral action is for 'sdre' and 'lqr', "
        "the controller is '" +
        to_string(settings.type) + "'");
  if (!riccati && settings.estimator.enabled)
    throw std::invalid_argument(
        "make_controller fails: the payload estimator is for 'sdre' and "
        "'lqr', the controller is '" +
        to_string(settings.type) + "'");
  switch (settings.type) {
    case ControllerType::kSdre:
    case ControllerType::kLqr: {
      const Eigen::MatrixXd Q =
          settings.Q.size() == 0
              ? Eigen::MatrixXd(kDefaultStateWeight * Eigen::MatrixXd::Identity(2 * n, 2 * n))
              : settings.Q;
      const Eigen::MatrixXd R =
          settings.R.size() == 0
              ? Eigen::MatrixXd(kDefaultInputWeight * Eigen::MatrixXd::Identity(m, m))
              : settings.R;
      if (settings.type == ControllerType::kSdre)
        return std::make_unique<SdreController>(robot, settings.model_payload, Q, R,
                                                settings.gravity_factor_min_height,
                                                settings.integral, settings.estimator);
      return std::make_unique<LqrController>(robot, settings.model_payload, Q, R,
                                             settings.gravity_factor_min_height, settings.integral,
                                             settings.estimator);
    }
    case ControllerType::kOpenLoop:
      return std::make_unique<OpenLoopController>(robot, settings.model_payload);
    case ControllerType::kComputedTorque: {
      const double w = kDefaultComputedTorqueFrequency;
      const Eigen::VectorXd kp = settings.kp.size() == 0
                                     ? Eigen::VectorXd(Eigen::VectorXd::Constant(n, w * w))
                                     : settings.kp;
      const Eigen::VectorXd kd = settings.kd.size() == 0
                                     ? Eigen::VectorXd(Eigen::VectorXd::Constant(n, 2.0 * w))
                                     : settings.kd;
      return std::make_unique<ComputedTorqueController>(robot, settings.model_payload, kp, kd);
    }
  }
  throw std::invalid_argument("make_controller fails: unknown controller type");
}

}  // namespace cablerobot
