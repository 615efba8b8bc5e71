// The closed-loop stepper (simulation/stepper.hpp) against the simulator: with a zero residual
// it is simulate(timing = "sampled") with the gain re-solved at every control sample; in
// torque mode, fed the simulator's recorded torques, it follows the same states; bad input is an
// invalid_argument.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/simulation/simulator.hpp"
#include "cablerobot/simulation/stepper.hpp"
#include "cablerobot/trajectory/trajectory.hpp"

namespace cablerobot {
namespace {

constexpr double kRate = 1000.0;
constexpr double kDuration = 0.05;
constexpr double kRtol = 1e-10, kAtol = 1e-12;

struct Reference {
  Robot robot = load_robot("dual_stage");
  TrajectoryPtr path = make_paper_path(robot, PaperPathSettings{});
  ControllerSettings controller;
  SimulationResult run;
  Reference() {
    controller.model_payload = 0.3;
    // R = 10 I: the sampled loop is stable at 1 kHz (the default 0.1 I needs about 10 kHz).
    controller.R = 10.0 * Eigen::MatrixXd::Identity(robot.num_cables(), robot.num_cables());
    SimulationSettings s;
    s.timing = TimingMode::kSampled;
    s.control_rate = s.gain_rate = kRate;
    s.output_dt = 1.0 / kRate;
    s.duration = kDuration;
    s.payload = 0.5;
    s.rtol = kRtol;
    s.atol = kAtol;
    run = simulate(robot, *path, controller, s);
  }
  StepperSettings settings() const {
    StepperSettings s;
    s.control_rate = kRate;
    s.duration = kDuration;
    s.rtol = kRtol;
    s.atol = kAtol;
    return s;
  }
};

const Reference& reference() {
  static const Reference r;
  return r;
}

// Largest coordinate difference between the stepper's state after step k and the simulator's
// sample k + 1, over the run.
TEST(Stepper, ZeroResidualIsTheSampledSimulation) {
  const Reference& ref = reference();
  ClosedLoopStepper stepper(ref.robot, ref.path, ref.controller, ref.settings());
  stepper.reset(Eigen::VectorXd(), 0.5, 0.3);
  const int n = ref.robot.num_coordinates(), m = ref.robot.num_cables();
  ASSERT_EQ(stepper.num_steps(), 50);
  ASSERT_EQ(ref.run.t.size(), 51);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(m);
  double worst_x = 0.0, worst_tau = 0.0, worst_error = 0.0;
  for (long k = 0; k < stepper.num_steps(); ++k) {
    const StepOutcome& out = stepper.step(zero, true);
    EXPECT_FALSE(out.broken.has_value()) << "step " << k;
    // The torque applied over [t_k, t_k+1] is the simulator's sample k.
    worst_tau = std::max(
        worst_tau,
        (stepper.applied_torques().transpose() - ref.run.torques.row(k)).cwiseAbs().maxCoeff());
    worst_error =
        std::max(worst_error, std::abs(out.sample.position_error - ref.run.position_error(k)));
    worst_x = std::max(
        worst_x,
        (stepper.state().head(n).transpose() - ref.run.X.row(k + 1)).cwiseAbs().maxCoeff());
    EXPECT_NEAR(stepper.time(), ref.run.t(k + 1), 1e-12);
  }
  // Both integrate the same held torques, the simulator without restarts at the samples:
  // they agree to the integration tolerance (at the default rtol 1e-8, atol 1e-10 to 2e-7
  // m, here 1e-8 m), far below the tracking error.
  EXPECT_LT(worst_x, 3e-8);
  EXPECT_LT(worst_tau, 1e-5 * ref.run.torques.cwiseAbs().maxCoeff());
  EXPECT_LT(worst_error, 3e-8);
  EXPECT_GT(ref.run.position_error.maxCoeff(), 100 * 3e-8);       // the comparison is not vacuous
  EXPECT_THROW(stepper.step(zero, true), std::invalid_argument);  // past the episode's end
}

TEST(Stepper, TorqueModeFollowsTheGivenTorques) {
  const Reference& ref = reference();
  ClosedLoopStepper stepper(ref.robot, ref.path, ref.controller, ref.settings());
  stepper.reset(Eigen::VectorXd(), 0.5, 0.3);
  const int n = ref.robot.num_coordinates();
  double worst_x = 0.0;
  for (long k = 0; k < stepper.num_steps(); ++k) {
    const Eigen::VectorXd tau = ref.run.torques.row(k).transpose();
    stepper.step(tau, false);
    EXPECT_EQ(stepper.controller_torques().norm(), 0.0);
    worst_x = std::max(
        worst_x,
        (stepper.state().head(n).transpose() - ref.run.X.row(k + 1)).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst_x, 5e-8);  // the open loop's state drifts more for the same tolerance
}

TEST(Stepper, ASlackCableEndsTheEpisode) {
  const Reference& ref = reference();
  ClosedLoopStepper stepper(ref.robot, ref.path, ref.controller, ref.settings());
  stepper.reset(Eigen::VectorXd(), 0.5, 0.5);
  // The first motor pulls in at its stall torque, the others pay out: the drums' inertia
  // keeps a cable taut under a negative torque alone, but not against this (a negative
  // tension of some newtons).
  Eigen::VectorXd tau = Eigen::VectorXd::Constant(ref.robot.num_cables(), -0.3);
  tau(0) = 0.3;
  const StepOutcome& out = stepper.step(tau, false);
  ASSERT_TRUE(out.broken.has_value());
  EXPECT_EQ(*out.broken, Constraint::kTension);
  EXPECT_LT(out.sample.tension, out.limit);
  EXPECT_LT(out.sample.tension, -1.0);
  // The sample is the start state with the torque: the model's tensions there.
  Eigen::VectorXd expected(ref.robot.num_cables()), xdd(ref.robot.num_coordinates());
  const int n = ref.robot.num_coordinates();
  const Eigen::VectorXd x0 = ref.run.X.row(0).transpose(), v0 = ref.run.Xd.row(0).transpose();
  ModelEvaluation ws = ref.robot.make_workspace();
  ref.robot.evaluate(x0, v0, 0.5, ws);
  ref.robot.forward_dynamics(ws, tau, xdd);
  ref.robot.tensions_from_torques(ws, xdd, tau, expected);
  EXPECT_NEAR(out.sample.tension, expected.minCoeff(), 1e-9 * expected.cwiseAbs().maxCoeff());
  EXPECT_EQ(stepper.state().size(), 2 * n);
}

TEST(Stepper, BadInputIsAnInvalidArgument) {
  const Reference& ref = reference();
  StepperSettings s = ref.settings();
  ClosedLoopStepper stepper(ref.robot, ref.path, ref.controller, s);
  EXPECT_THROW(stepper.step(Eigen::VectorXd::Zero(ref.robot.num_cables()), true), std::logic_error);
  EXPECT_THROW(stepper.reset(Eigen::VectorXd::Zero(3), 0.5, 0.5), std::invalid_argument);
  EXPECT_THROW(stepper.reset(Eigen::VectorXd(), -1.0, 0.5), std::invalid_argument);
  EXPECT_THROW(stepper.reset(Eigen::VectorXd(), 0.5, NAN), std::invalid_argument);
  stepper.reset(Eigen::VectorXd(), 0.5, 0.5);
  EXPECT_THROW(stepper.step(Eigen::VectorXd::Zero(2), true), std::invalid_argument);
  Eigen::VectorXd nan = Eigen::VectorXd::Zero(ref.robot.num_cables());
  nan(0) = NAN;
  EXPECT_THROW(stepper.step(nan, true), std::invalid_argument);
  s.control_rate = 0.0;
  EXPECT_THROW(ClosedLoopStepper(ref.robot, ref.path, ref.controller, s), std::invalid_argument);
  s = ref.settings();
  s.duration = 1e-6;  // no whole step
  EXPECT_THROW(ClosedLoopStepper(ref.robot, ref.path, ref.controller, s), std::invalid_argument);
  ControllerSettings integral = ref.controller;
  integral.integral.enabled = true;
  EXPECT_THROW(ClosedLoopStepper(ref.robot, ref.path, integral, ref.settings()),
               std::invalid_argument);
}

}  // namespace
}  // namespace cablerobot
