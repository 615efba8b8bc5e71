// Integral action and payload estimation of the SDRE/LQR against independent computations:
// the augmented pair against the plain factorisation and the integrator's own definition, the
// gain against a cold CARE solve of the augmented problem, the integral against its
// definition (and held while a command is beyond the envelope), the steady state of a hold
// pose and the paper's path with an unknown payload, the estimate against the true payload.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "cablerobot/control/sdre.hpp"
#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/simulation/simulator.hpp"
#include "cablerobot/solvers/care.hpp"
#include "cablerobot/trajectory/trajectory.hpp"

namespace cablerobot {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

VectorXd home_state(const Robot& robot) {
  VectorXd x = VectorXd::Zero(2 * robot.num_coordinates());
  x.head(robot.num_coordinates()) = robot.home();
  return x;
}

// Every body held at its home pose.
TrajectoryPtr hold_home(const Robot& robot, double duration) {
  std::vector<TrajectoryPtr> parts;
  for (int b = 0; b < robot.num_bodies(); ++b)
    parts.push_back(std::make_shared<FixedPose>(robot.home().segment<6>(6 * b), duration));
  return std::make_shared<StackedTrajectory>(parts);
}

ControllerSettings sdre_with(bool integral, bool estimator, double model_payload = 0.0) {
  ControllerSettings c;
  c.type = ControllerType::kSdre;
  c.model_payload = model_payload;
  c.integral.enabled = integral;
  c.estimator.enabled = estimator;
  return c;
}

// The end-effector's position error |X_C - X_C,d| at the last sample.
double final_error(const SimulationResult& r) { return r.position_error(r.t.size() - 1); }

TEST(IntegralAction, OffByDefaultLeavesTheControllerAsItWas) {
  const Robot robot = load_robot("dual_stage");
  const ControllerSettings settings;
  EXPECT_FALSE(settings.integral.enabled);
  EXPECT_FALSE(settings.estimator.enabled);
  auto plain = make_controller(robot, settings);
  EXPECT_FALSE(plain->has_internal_state());
  auto& riccati = dynamic_cast<RiccatiFeedbackController&>(*plain);
  EXPECT_EQ(riccati.num_integrals(), 0);
  EXPECT_EQ(riccati.gain().cols(), 2 * robot.num_coordinates());
}

TEST(IntegralAction, DefaultCoordinatesAreTheEndEffectorPosition) {
  const Robot robot = load_robot("dual_stage");
  const int ee = 6 * robot.description().end_effector;
  EXPECT_EQ(integral_coordinates(robot, {}), (std::vector<int>{ee, ee + 1, ee + 2}));
  const std::string b = robot.description().bodies[0].name;
  EXPECT_EQ(integral_coordinates(robot, {b + ".z", b + ".psi"}), (std::vector<int>{2, 3}));
}

TEST(IntegralAction, AugmentedPairIsThePlainFactorisationWithTheIntegrator) {
  const Robot robot = load_robot("dual_stage");
  const int n = robot.num_coordinates(), s = 2 * n, m = robot.num_cables();
  SdreController sdre(robot, 0.7, 100.0 * MatrixXd::Identity(s, s), 0.1 * MatrixXd::Identity(m, m),
                      kDefaultGravityFactorMinHeight,
                      IntegralActionSettings{true, {}, VectorXd(), AntiWindup::kConditional});
  const int k = sdre.num_integrals();
  ASSERT_EQ(k, 3);
  VectorXd x = home_state(robot);
  x(0) += 0.01;
  x(n + 7) = 0.05;
  sdre.update_gain(0.0, x);
  const MatrixXd& Aa = sdre.model_A();
  const MatrixXd& Ba = sdre.model_B();
  ASSERT_EQ(Aa.rows(), s + k);
  ASSERT_EQ(Ba.rows(), s + k);
  // Independent construction: the plain pair at x and the integrator z' = S X.
  const auto [A, B] = sdre_matrices(robot, x, 0.7);
  EXPECT_LT((Aa.topLeftCorner(s, s) - A).norm(), 1e-12 * A.norm());
  EXPECT_LT((Ba.topRows(s) - B).norm(), 1e-12 * B.norm());
  const auto [Aa2, Ba2] = augmented_matrices(A, B, sdre.integral_coordinate_indices());
  EXPECT_LT((Aa - Aa2).norm(), 1e-12 * A.norm());
  EXPECT_LT((Ba - Ba2).norm(), 1e-12 * B.norm());
  // Finite differences of the augmented error dynamics e_a' = [f(x, tau) - f(x_d, tau_ff);
  // X_i - X_d,i] in z: zero (z does not act on the plant) and in X_i: one.
  const int ee = 6 * robot.description().end_effector;
  for (int i = 0; i < k; ++i) {
    EXPECT_EQ(Aa.row(s + i).norm(), 1.0);
    EXPECT_EQ(Aa(s + i, ee + i), 1.0);
    EXPECT_EQ(Aa.col(s + i).norm(), 0.0);
    EXPECT_EQ(Ba.row(s + i).norm(), 0.0);
  }
  // The gain solves the augmented CARE (cold Schur solve, independent of the warm start) and
  // stabilises the augmented pair.
  const MatrixXd Qa = sdre.augmented_state_weight();
  EXPECT_EQ(Qa(s, s), kDefaultIntegralWeight);
  const MatrixXd R = 0.1 * MatrixXd::Identity(m, m);
  const MatrixXd P = solve_care(Aa2, Ba2, Qa, R);
  const MatrixXd K = R.ldlt().solve(Ba2.transpose() * P);
  EXPECT_LT((sdre.gain() - K).norm(), 1e-7 * K.norm());
  const Eigen::EigenSolver<MatrixXd> eig(Aa2 - Ba2 * K, false);
  EXPECT_LT(eig.eigenvalues().real().maxCoeff(), 0.0);
}

TEST(IntegralAction, IntegratesThePositionErrorAndResets) {
  const Robot robot = load_robot("dual_stage");
  const int n = robot.num_coordinates();
  auto c = make_controller(robot, sdre_with(true, false));
  auto& sdre = dynamic_cast<RiccatiFeedbackController&>(*c);
  DesiredMotion d(n);
  d.X = robot.home();
  VectorXd x = home_state(robot);
  const int ee = 6 * robot.description().end_effector;
  x(ee) += 1e-4;
  x(ee + 2) -= 2e-4;
  sdre.update_gain(0.0, x);
  sdre.advance(0.0, d, x, 0.0);
  sdre.advance(1e-3, d, x, 1e-3);
  sdre.advance(2e-3, d, x, 1e-3);
  ASSERT_FALSE(sdre.saturated());
  EXPECT_NEAR(sdre.integral_state()(0), 2e-3 * 1e-4, 1e-18);
  EXPECT_NEAR(sdre.integral_state()(1), 0.0, 1e-18);
  EXPECT_NEAR(sdre.integral_state()(2), -2e-3 * 2e-4, 1e-18);
  // The integral acts through the gain's last k columns.
  VectorXd tau(robot.num_cables()), tau0(robot.num_cables());
  sdre.torques(d, x, tau);
  sdre.reset();
  EXPECT_EQ(sdre.integral_state().norm(), 0.0);
  sdre.update_gain(0.0, x);
  sdre.torques(d, x, tau0);
  const MatrixXd Ki = sdre.gain().rightCols(3);
  const VectorXd z = (VectorXd(3) << 2e-7, 0.0, -4e-7).finished();
  EXPECT_LT((tau - (tau0 - Ki * z)).norm(), 1e-9 * (1.0 + tau.norm()));
}

TEST(IntegralAction, AntiWindupHoldsTheIntegralWhileACommandIsBeyondTheEnvelope) {
  const Robot robot = load_robot("dual_stage");
  const int n = robot.num_coordinates();
  for (AntiWindup mode : {AntiWindup::kConditional, AntiWindup::kNone}) {
    ControllerSettings settings = sdre_with(true, false);
    settings.integral.anti_windup = mode;
    auto c = make_controller(robot, settings);
    auto& sdre = dynamic_cast<RiccatiFeedbackController&>(*c);
    DesiredMotion d(n);
    d.X = robot.home();
    VectorXd x = home_state(robot);
    const int ee = 6 * robot.description().end_effector;
    x(ee + 2) -= 0.05;  // 5 cm below: the feedback asks for far more than the motors give
    sdre.update_gain(0.0, x);
    // Independent check that the command is beyond the envelope at the measured speeds.
    VectorXd tau(robot.num_cables());
    sdre.torques(d, x, tau);
    const VectorXd limits = robot.torque_limits(robot.motor_speeds(x.head(n), x.tail(n)));
    ASSERT_GT((tau.cwiseAbs() - limits).maxCoeff(), 0.0);
    sdre.advance(0.0, d, x, 0.0);
    sdre.advance(1e-3, d, x, 1e-3);
    EXPECT_TRUE(sdre.saturated());
    if (mode == AntiWindup::kConditional) {
      EXPECT_EQ(sdre.integral_state().norm(), 0.0);
      EXPECT_EQ(sdre.diagnostics().integral_frozen, 2);
    } else {
      EXPECT_NEAR(sdre.integral_state()(2), -0.05e-3, 1e-15);
      EXPECT_EQ(sdre.diagnostics().integral_frozen, 0);
    }
  }
}

TEST(IntegralAction, RemovesTheSteadyStateErrorOfAnUnknownPayloadOnAHoldPose) {
  const Robot robot = load_robot("dual_stage");
  const TrajectoryPtr hold = hold_home(robot, 4.0);
  SimulationSettings sim;
  sim.payload = 1.0;  // unknown to the controller (model_payload 0)
  const SimulationResult plain = simulate(robot, *hold, sdre_with(false, false), sim);
  const SimulationResult integral = simulate(robot, *hold, sdre_with(true, false), sim);
  // Without integral action the payload leaves a static sag (2.9 mm for 1 kg).
  EXPECT_GT(final_error(plain), 1e-3);
  EXPECT_LT(final_error(integral), 1e-5) << "plain " << final_error(plain);
  EXPECT_GT(integral.controller.state_advances, 3000);
}

TEST(IntegralAction, LqrWithIntegralActionRemovesTheSteadyStateErrorToo) {
  const Robot robot = load_robot("dual_stage");
  const TrajectoryPtr hold = hold_home(robot, 4.0);
  SimulationSettings sim;
  sim.payload = 1.0;
  ControllerSettings lqr = sdre_with(true, false);
  lqr.type = ControllerType::kLqr;
  const SimulationResult r = simulate(robot, *hold, lqr, sim);
  EXPECT_LT(final_error(r), 1e-5);
}

TEST(PayloadEstimator, ConvergesToTheTruePayloadOnAHoldPose) {
  const Robot robot = load_robot("dual_stage");
  const TrajectoryPtr hold = hold_home(robot, 2.0);
  SimulationSettings sim;
  sim.payload = 1.0;
  for (bool integral : {false, true}) {
    auto c = make_controller(robot, sdre_with(integral, true));
    const SimulationResult r = simulate(robot, *hold, *c, sim);
    EXPECT_NEAR(c->model_payload(), 1.0, 0.01) << "integral " << integral;
    // The model then carries the payload: the static sag is gone as well.
    EXPECT_LT(final_error(r), 1e-5) << "integral " << integral;
  }
}

TEST(PayloadEstimator, ConvergesOnThePaperPathWithSampledControl) {
  const Robot robot = load_robot("dual_stage");
  PaperPathSettings path_settings;
  path_settings.duration = 1.0;
  const TrajectoryPtr path = make_paper_path(robot, path_settings);
  SimulationSettings sim;
  sim.payload = 2.574;
  sim.timing = TimingMode::kSampled;
  sim.control_rate = 10000.0;  // the paper's weights need >= 8 kHz sampled (docs/simulation.md)
  auto c = make_controller(robot, sdre_with(false, true));
  simulate(robot, *path, *c, sim);
  EXPECT_NEAR(c->model_payload(), 2.574, 0.01 * 2.574);
}

// The regressor takes the torques the caller says the plant received (issue 22): at rest at
// home with the torques that hold 1 kg (inverse dynamics, independent of the estimator), the
// estimate goes to 1 kg; told nothing, the controller takes its own command (the feedforward
// for its model's 0 kg, which holds that state exactly) and stays at 0 kg.
TEST(PayloadEstimator, RegressorUsesTheAppliedTorquesItIsGiven) {
  const Robot robot = load_robot("dual_stage");
  const int n = robot.num_coordinates(), m = robot.num_cables();
  const VectorXd x = home_state(robot);
  const VectorXd zero = VectorXd::Zero(n);
  const VectorXd holding = robot.inverse_dynamics(robot.home(), zero, zero, 1.0).torques;
  DesiredMotion d(n);
  d.X = robot.home();
  for (bool told : {true, false}) {
    auto c = make_controller(robot, sdre_with(false, true));
    c->update_gain(0.0, x);
    AppliedTorques applied(m);
    applied.known = true;
    applied.start = holding;
    applied.end = holding;
    for (int k = 0; k <= 1000; ++k) {
      d.t = 1e-3 * k;
      if (told)
        c->advance(d.t, d, x, k == 0 ? 0.0 : 1e-3, applied);
      else
        c->advance(d.t, d, x, k == 0 ? 0.0 : 1e-3);
    }
    // 1 s of updates: the prior (weight 1 against ~96 per update) has decayed by e^-10.
    EXPECT_NEAR(c->model_payload(), told ? 1.0 : 0.0, 1e-6) << "told " << told;
  }
  // An interval the caller does not know (known = false) leaves the estimate alone.
  auto c = make_controller(robot, sdre_with(false, true, 0.3));
  c->update_gain(0.0, x);
  AppliedTorques unknown(m);
  for (int k = 0; k <= 100; ++k) c->advance(1e-3 * k, d, x, k == 0 ? 0.0 : 1e-3, unknown);
  EXPECT_EQ(c->model_payload(), 0.3);
}

// With sampled timing, a computation delay and a measurement delay the torque held over the
// measured interval is not the controller's present command: the simulator hands the
// estimator what the plant received (issue 22). An LQR with R = 10 I: the paper's weights are
// unstable at 10 kHz with a delay.
ControllerSettings lqr_with_estimator(const Robot& robot) {
  ControllerSettings lqr = sdre_with(false, true);
  lqr.type = ControllerType::kLqr;
  lqr.R = 10.0 * MatrixXd::Identity(robot.num_cables(), robot.num_cables());
  return lqr;
}

SimulationSettings sampled_with_delays(double payload, int measurement_samples, bool computation) {
  SimulationSettings sim;
  sim.payload = payload;
  sim.timing = TimingMode::kSampled;
  sim.control_rate = 10000.0;
  sim.output_dt = 0.01;
  sim.measurement_delay = measurement_samples / sim.control_rate;
  sim.computation_delay = computation;
  return sim;
}

// The documented tolerance: within 1 % after 1 s on the paper's path (docs/controllers.md),
// here with 3 samples of measurement delay and the computation delay.
TEST(PayloadEstimator, ConvergesUnderSampledTimingWithComputationAndMeasurementDelays) {
  const Robot robot = load_robot("dual_stage");
  PaperPathSettings path_settings;
  path_settings.duration = 1.0;
  const TrajectoryPtr path = make_paper_path(robot, path_settings);
  auto c = make_controller(robot, lqr_with_estimator(robot));
  const SimulationResult r = simulate(robot, *path, *c, sampled_with_delays(2.574, 3, true));
  EXPECT_LT(r.max_spectral_radius, 1.0);
  EXPECT_NEAR(c->model_payload(), 2.574, 0.01 * 2.574);
}

// On a hold pose the estimate with the delays is as accurate as without them (measured
// -5.4e-7 and -4.3e-7 kg of 1 kg after 0.3 s): the regressor gets the torque that was held
// over the measured interval. Given the present command instead (before issue 22) it was off
// by 3.2e-5 kg.
TEST(PayloadEstimator, DelaysDoNotBiasTheEstimateOnAHoldPose) {
  const Robot robot = load_robot("dual_stage");
  const TrajectoryPtr hold = hold_home(robot, 0.3);
  for (const auto& [delay, computation] : {std::pair<int, bool>{0, false}, {2, true}}) {
    auto c = make_controller(robot, lqr_with_estimator(robot));
    simulate(robot, *hold, *c, sampled_with_delays(1.0, delay, computation));
    EXPECT_NEAR(c->model_payload(), 1.0, 5e-6)
        << "measurement delay " << delay << " samples, computation delay " << computation;
  }
}

// The paper's Fig. 12 question: the whole DLCC (2.574 kg, docs/dlcc.md) unknown to the
// controller, on the paper's path (20 s). Transient: the first second.
// Under the sanitizers (scripts/sanitize.sh sets CABLEROBOT_TEST_SHORT_RUNS=1; docs/testing.md)
// the runs stop after the first 4 s of the same 20 s path: the same checks (settled within the
// first second, within 1 mm after it) on the same code, in a fifth of the time that ASan makes
// 4 minutes; the plain ctest of the same CI run checks all 20 s.
TEST(IntegralAction, HoldsOneMillimetreOnThePaperPathWithTheWholeDlccUnknown) {
  const Robot robot = load_robot("dual_stage");
  const TrajectoryPtr path = make_paper_path(robot, PaperPathSettings{});
  const char* short_runs = std::getenv("CABLEROBOT_TEST_SHORT_RUNS");
  const double end = short_runs != nullptr && std::string(short_runs) == "1" ? 4.0 : 20.0;
  SimulationSettings sim;
  sim.payload = 2.574;
  sim.duration = end;
  constexpr double kTransient = 1.0;
  for (int variant = 0; variant < 2; ++variant) {
    const bool estimator = variant == 1;
    const SimulationResult r = simulate(robot, *path, sdre_with(true, estimator), sim);
    double worst_after = 0.0, worst = 0.0, settled = 0.0;
    for (Eigen::Index i = 0; i < r.t.size(); ++i) {
      worst = std::max(worst, r.position_error(i));
      if (r.t(i) >= kTransient) worst_after = std::max(worst_after, r.position_error(i));
      if (r.position_error(i) > 1e-3) settled = r.t(i);
    }
    // The measured transient (last sample above 1 mm) and the worst errors, for the docs.
    std::printf("estimator %d: worst %.3g m, after 1 s %.3g m, above 1 mm until t = %.3f s\n",
                estimator ? 1 : 0, worst, worst_after, settled);
    EXPECT_LT(worst_after, 1e-3) << "estimator " << estimator << ", worst overall " << worst;
    EXPECT_LE(settled, kTransient);
    EXPECT_NEAR(r.t(r.t.size() - 1), end, 1e-9);
  }
}

TEST(IntegralAction, BadSettingsAreRefusedNamingTheField) {
  const Robot robot = load_robot("dual_stage");
  auto expect_error = [&](const ControllerSettings& s, const std::string& text) {
    try {
      make_controller(robot, s);
      ADD_FAILURE() << "no error for " << text;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
    }
  };
  ControllerSettings s = sdre_with(true, false);
  s.integral.coordinates = {"C.w"};
  expect_error(s, "integral.coordinates");
  s.integral.coordinates = {"C.x", "C.x"};
  expect_error(s, "twice");
  s.integral.coordinates = {};
  s.integral.weights = VectorXd::Ones(2);
  expect_error(s, "integral.weights");
  s.integral.weights = (VectorXd(3) << 1.0, -1.0, 1.0).finished();
  expect_error(s, "integral.weights[1]");
  // A zero weight: no stabilising gain exists (the integral's mode is undetectable); refused
  // naming the weight, not at the first CARE solve (issue 22).
  s.integral.weights = (VectorXd(3) << 1.0, 1.0, 0.0).finished();
  expect_error(s, "integral.weights[2] must be finite and > 0");
  s = sdre_with(false, true);
  s.estimator.forgetting_time = 0.0;
  expect_error(s, "estimator.forgetting_time");
  s = sdre_with(false, true);
  s.estimator.prior_weight = -1.0;
  expect_error(s, "estimator.prior_weight");
  s = sdre_with(true, false);
  s.type = ControllerType::kOpenLoop;
  expect_error(s, "integral action");
  s = sdre_with(false, true);
  s.type = ControllerType::kComputedTorque;
  expect_error(s, "estimator");
  EXPECT_THROW(parse_anti_windup("back"), std::invalid_argument);
  // Exact timing has no events to advance the integral at.
  SimulationSettings sim;
  sim.timing = TimingMode::kExact;
  EXPECT_THROW(simulate(robot, *hold_home(robot, 0.01), sdre_with(true, false), sim),
               std::invalid_argument);
}

}  // namespace
}  // namespace cablerobot
