// The plant options of a run (issue 13, item 3; docs/simulation.md "Plant options"), each
// against an independent computation: saturating motors against the envelope recomputed from
// the recorded motor speeds and the command recomputed by a second controller; measurement
// noise against the discrete Lyapunov equation of the linearised ZOH loop; the measurement and
// computation delays against the controller evaluated at the earlier recorded states.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <string>
#include <unsupported/Eigen/MatrixFunctions>

#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/simulation/scenario.hpp"
#include "cablerobot/simulation/simulator.hpp"
#include "cablerobot/trajectory/trajectory.hpp"
#include "model/model_test_helpers.hpp"

namespace cablerobot {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

TrajectoryPtr hold_home(const Robot& robot, double duration) {
  std::vector<TrajectoryPtr> parts;
  for (int b = 0; b < robot.num_bodies(); ++b)
    parts.push_back(std::make_shared<FixedPose>(robot.home().segment<6>(6 * b), duration));
  return std::make_shared<StackedTrajectory>(parts);
}

// The dual stage with weaker motors (stall torque in N m), so that the paper's path saturates.
Robot weak_dual_stage(const std::string& stall_torque) {
  std::string text = builtin_robot_toml("dual_stage");
  const std::string key = "stall_torque = 0.3";
  const auto at = text.find(key);
  EXPECT_NE(at, std::string::npos);
  text.replace(at, key.size(), "stall_torque = " + stall_torque);
  return Robot(parse_robot_toml(text, "dual_stage with stall torque " + stall_torque));
}

// An LQR with input weight R = r I (softer than the paper's 0.1 so that a 1 kHz sampled loop
// is stable).
ControllerSettings lqr(const Robot& robot, double r, double model_payload = 0.0) {
  ControllerSettings c;
  c.type = ControllerType::kLqr;
  c.model_payload = model_payload;
  c.R = r * MatrixXd::Identity(robot.num_cables(), robot.num_cables());
  return c;
}

VectorXd state_at(const SimulationResult& r, Eigen::Index k) {
  VectorXd x(2 * r.X.cols());
  x << r.X.row(k).transpose(), r.Xd.row(k).transpose();
  return x;
}

// The controller's command at (t, x), by a controller of its own (LQR: no internal state).
VectorXd command(Controller& controller, const Trajectory& trajectory, double t,
                 const VectorXd& x) {
  const int n = trajectory.num_coordinates();
  DesiredMotion d(n);
  d.t = t;
  trajectory.evaluate(t, d.X, d.Xd, d.Xdd);
  VectorXd tau(controller.robot().num_cables());
  controller.torques(d, x, tau);
  return tau;
}

TEST(PlantOptions, SaturatedTorquesStayInTheEnvelopeAndTheClippingIsTheExcess) {
  const Robot robot = weak_dual_stage("0.12");
  const TrajectoryPtr path = make_paper_path(robot, PaperPathSettings{});
  const ControllerSettings c = lqr(robot, 0.1, 1.0);
  SimulationSettings s;
  s.payload = 1.0;
  s.duration = 2.0;
  s.output_dt = 5e-3;
  const SimulationResult ideal = simulate(robot, *path, c, s);
  ASSERT_LT(ideal.min_torque_margin.value, -1e-3) << "the case must ask for more than the envelope";
  EXPECT_EQ(ideal.torque_clipping.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(ideal.torque_clipping_summary.clipped_samples, 0);

  s.saturate_motors = true;
  const SimulationResult r = simulate(robot, *path, c, s);
  const auto controller = make_controller(robot, c);
  controller->reset();
  long clipped = 0;
  double worst = 0.0;
  for (Eigen::Index k = 0; k < r.t.size(); ++k) {
    const VectorXd x = state_at(r, k);
    const int n = robot.num_coordinates();
    // The recorded speeds are the plant's, the envelope is recomputed from them.
    const VectorXd speeds = robot.motor_speeds(x.head(n), x.tail(n));
    ASSERT_LT((speeds - r.motor_speeds.row(k).transpose()).norm(), 1e-12);
    const VectorXd limits = robot.torque_limits(speeds);
    const VectorXd commanded = command(*controller, *path, r.t(k), x);
    const VectorXd applied = r.torques.row(k).transpose();
    bool any = false;
    for (int j = 0; j < robot.num_cables(); ++j) {
      const double bound = std::max(limits(j), 0.0);
      EXPECT_LE(std::abs(applied(j)), bound + 1e-12) << "t " << r.t(k) << " motor " << j;
      const double expected = commanded(j) - std::clamp(commanded(j), -bound, bound);
      EXPECT_NEAR(r.torque_clipping(k, j), expected, 1e-9 * (1.0 + std::abs(commanded(j))))
          << "t " << r.t(k) << " motor " << j;
      EXPECT_NEAR(applied(j) + r.torque_clipping(k, j), commanded(j),
                  1e-9 * (1.0 + std::abs(commanded(j))));
      any = any || expected != 0.0;
      worst = std::max(worst, std::abs(expected));
    }
    clipped += any ? 1 : 0;
  }
  ASSERT_GT(clipped, 0);
  EXPECT_EQ(r.torque_clipping_summary.clipped_samples, clipped);
  EXPECT_NEAR(r.torque_clipping_summary.max.value, worst, 1e-9 * worst);
  EXPECT_GE(r.torque_clipping_summary.max.index, 0);
  EXPECT_GE(r.torque_clipping_summary.first_time, 0.0);
  // The torque constraint holds by construction (margin 0 where a motor saturates); what the
  // motors could not deliver shows as the clipping, and its effect as tracking error.
  EXPECT_GE(r.min_torque_margin.value, -1e-12);
  EXPECT_GT(r.max_position_error.value, ideal.max_position_error.value);
}

// The covariance of the sampled LQR loop at the home pose under measurement noise n_k ~
// N(0, W): x_{k+1} = A x_k + G n_k with A = Phi + Gamma K, G = Gamma K (K = dtau/dx),
// P = A P A^T + G W G^T solved by Smith's doubling (the library's Lyapunov solver is for
// the continuous equation); the run's error standard deviations must match sqrt(P_ii).
TEST(PlantOptions, SampledNoiseGivesTheErrorSpreadOfTheDiscreteLyapunovEquation) {
  const Robot robot = load_robot("dual_stage");
  const int n = robot.num_coordinates(), m = robot.num_cables(), s2 = 2 * n;
  const double rate = 1000.0, h = 1.0 / rate, sp = 2e-5, sv = 2e-4;
  const double duration = 6.0, settle = 0.5;
  // Stiff on the coordinates, so that the slowest mode decays in 21 ms and 5.5 s hold many
  // independent samples (the paper's weights leave modes of 1 s at 1 kHz).
  ControllerSettings c = lqr(robot, 1.0);
  c.Q = MatrixXd::Identity(s2, s2) * 10.0;
  c.Q.topLeftCorner(n, n) *= 1e5;
  const auto controller = make_controller(robot, c);
  controller->reset();
  const TrajectoryPtr hold = hold_home(robot, duration);

  // The linearisation at the equilibrium (home, tau_eq), by central differences.
  VectorXd x0 = VectorXd::Zero(s2);
  x0.head(n) = robot.home();
  const VectorXd tau0 = command(*controller, *hold, 0.0, x0);
  const VectorXd Xdd0 = robot.forward_dynamics(x0.head(n), x0.tail(n), tau0, 0.0);
  ASSERT_LT(Xdd0.norm(), 1e-8) << "home with the feedforward must be an equilibrium";
  MatrixXd Ap = MatrixXd::Zero(s2, s2), Bp = MatrixXd::Zero(s2, m), K(m, s2);
  Ap.topRightCorner(n, n).setIdentity();
  for (int i = 0; i < s2; ++i) {
    Ap.block(n, i, n, 1) = testing::central_difference(
        [&](const VectorXd& x) { return robot.forward_dynamics(x.head(n), x.tail(n), tau0, 0.0); },
        x0, i, 1e-6);
    K.col(i) = testing::central_difference(
        [&](const VectorXd& x) { return command(*controller, *hold, 0.0, x); }, x0, i, 1e-6);
  }
  for (int j = 0; j < m; ++j) {
    Bp.block(n, j, n, 1) = testing::central_difference(
        [&](const VectorXd& tau) {
          return robot.forward_dynamics(x0.head(n), x0.tail(n), tau, 0.0);
        },
        tau0, j, 1e-5);
  }
  MatrixXd aug = MatrixXd::Zero(s2 + m, s2 + m);
  aug.topLeftCorner(s2, s2) = Ap * h;
  aug.topRightCorner(s2, m) = Bp * h;
  const MatrixXd E = aug.exp();
  const MatrixXd Phi = E.topLeftCorner(s2, s2), Gamma = E.topRightCorner(s2, m);
  const MatrixXd A = Phi + Gamma * K, G = Gamma * K;
  const double radius = Eigen::EigenSolver<MatrixXd>(A, false).eigenvalues().cwiseAbs().maxCoeff();
  ASSERT_LT(radius, 1.0);
  VectorXd w(s2);
  w.head(n).setConstant(sp * sp);
  w.tail(n).setConstant(sv * sv);
  const MatrixXd Q = G * w.asDiagonal() * G.transpose();
  MatrixXd P = Q, Ak = A;
  for (int i = 0; i < 40; ++i) {  // P = sum_k A^k Q A^kT, 2^40 terms
    P += Ak * P * Ak.transpose();
    Ak = Ak * Ak;
  }
  ASSERT_LT((A * P * A.transpose() + Q - P).norm(), 1e-9 * P.norm());

  SimulationSettings s;
  s.timing = TimingMode::kSampled;
  s.control_rate = rate;
  s.gain_rate = 1.0;  // LQR: the gain is fixed; the stability check once a second
  s.output_dt = h;
  s.duration = duration;
  s.measurement_noise_position = sp;
  s.measurement_noise_velocity = sv;
  s.noise_seed = 20261215;
  const SimulationResult r = simulate(robot, *hold, c, s);
  EXPECT_NEAR(r.max_spectral_radius, radius, 1e-3);
  const Eigen::Index first = static_cast<Eigen::Index>(settle * rate);
  const Eigen::Index count = r.t.size() - first;
  // End-effector C (x, y, z, psi) and the middle platform B (x, z): the error X - X_d.
  const int ee = 6 * robot.description().end_effector;
  for (int i : {ee, ee + 1, ee + 2, ee + 3, 0, 2}) {
    const VectorXd e = (r.X.col(i) - r.X_desired.col(i)).tail(count);
    const double measured = std::sqrt(e.squaredNorm() / static_cast<double>(count));
    const double predicted = std::sqrt(P(i, i));
    EXPECT_NEAR(measured / predicted, 1.0, 0.2)
        << "coordinate " << i << ": measured " << measured << ", predicted " << predicted;
  }
}

// The measurement delay: the torque applied from control sample k is the controller's
// command at t_k from the state recorded d earlier; the computation delay shifts it by one
// more sample (the command computed at t_{k-1}).
TEST(PlantOptions, DelaysShiftTheMeasurementAndTheCommand) {
  const Robot robot = load_robot("dual_stage");
  const TrajectoryPtr path = make_paper_path(robot, PaperPathSettings{});
  const ControllerSettings c = lqr(robot, 10.0, 0.5);
  const auto controller = make_controller(robot, c);
  controller->reset();
  const double rate = 10000.0;  // 1 kHz is unstable with 3 samples of delay
  for (const auto& [delay, computation] : {std::pair<int, bool>{3, false}, {0, true}, {2, true}}) {
    SimulationSettings s;
    s.payload = 0.25;  // unlike the model: the feedback works
    s.timing = TimingMode::kSampled;
    s.control_rate = rate;
    s.gain_rate = 10.0;
    s.output_dt = 1.0 / rate;
    s.duration = 0.02;
    s.measurement_delay = delay / rate;
    s.computation_delay = computation;
    const SimulationResult r = simulate(robot, *path, c, s);
    const int shift = computation ? 1 : 0;
    // The last sample, at the end of the run, holds the torque of the control sample before.
    for (Eigen::Index k = 0; k + 1 < r.t.size(); ++k) {
      const Eigen::Index computed = std::max<Eigen::Index>(0, k - shift);
      const Eigen::Index seen = std::max<Eigen::Index>(0, computed - delay);
      const VectorXd expected = command(*controller, *path, r.t(computed), state_at(r, seen));
      ASSERT_LT((r.torques.row(k).transpose() - expected).norm(), 1e-10 * expected.norm())
          << "delay " << delay << ", computation " << computation << ", sample " << k;
    }
    // The state did move over the delay (the test can tell the samples apart).
    EXPECT_GT((state_at(r, 10) - state_at(r, 10 - delay - shift)).norm(), 1e-6);
  }
}

// The stability check sees the delays: the loop's largest radius (the slowest mode, 0.99992
// at 10 kHz) moves with them, and a loop stable without delay is refused with enough of it
// (its fast modes leave the unit circle).
TEST(PlantOptions, TheStabilityCheckAccountsForTheDelays) {
  const Robot robot = load_robot("dual_stage");
  const TrajectoryPtr hold = hold_home(robot, 1.0);
  const ControllerSettings c = lqr(robot, 10.0);
  SimulationSettings s;
  s.timing = TimingMode::kSampled;
  s.control_rate = 10000.0;  // at 1 kHz one sample of delay is already unstable
  s.gain_rate = 1.0;         // one check, at t = 0
  s.duration = 0.002;
  const double plain = simulate(robot, *hold, c, s).max_spectral_radius;
  ASSERT_LT(plain, 1.0);
  s.computation_delay = true;
  const double computation = simulate(robot, *hold, c, s).max_spectral_radius;
  EXPECT_NE(computation, plain);
  EXPECT_NEAR(computation, plain, 1e-4);
  int refused_at = 0;
  for (int d = 1; d <= 32 && refused_at == 0; d *= 2) {
    s.measurement_delay = d / s.control_rate;
    try {
      EXPECT_LT(simulate(robot, *hold, c, s).max_spectral_radius, 1.0) << "delay " << d;
    } catch (const SimulationError& error) {
      const std::string message = error.what();
      EXPECT_NE(message.find("unstable at 10000 Hz: spectral radius"), std::string::npos);
      EXPECT_GT(std::stod(message.substr(message.find("spectral radius ") + 16)), 1.0);
      refused_at = d;
    }
  }
  EXPECT_GT(refused_at, 0) << "3.2 ms of delay must destabilise the loop (1 ms does at 1 kHz)";
  // At 1 kHz a single sample of computation is already too much.
  s = SimulationSettings{};
  s.timing = TimingMode::kSampled;
  s.gain_rate = 1.0;
  s.duration = 0.002;
  EXPECT_LT(simulate(robot, *hold, c, s).max_spectral_radius, 1.0);
  s.computation_delay = true;
  EXPECT_THROW(simulate(robot, *hold, c, s), SimulationError);
}

TEST(PlantOptions, NoiseIsReproduciblePerSeedAndDiffersBetweenSeeds) {
  const Robot robot = load_robot("dual_stage");
  const TrajectoryPtr hold = hold_home(robot, 1.0);
  const ControllerSettings c = lqr(robot, 10.0);
  for (TimingMode mode : {TimingMode::kSampled, TimingMode::kContinuous}) {
    SimulationSettings s;
    s.timing = mode;
    s.duration = 0.05;
    s.measurement_noise_position = 1e-5;
    s.measurement_noise_velocity = 1e-4;
    s.noise_seed = 7;
    const SimulationResult a = simulate(robot, *hold, c, s);
    s.noise_seed = 8;
    const SimulationResult b = simulate(robot, *hold, c, s);
    s.noise_seed = 7;
    const SimulationResult again = simulate(robot, *hold, c, s);
    EXPECT_EQ(a.X, again.X) << to_string(mode);
    EXPECT_EQ(a.torques, again.torques) << to_string(mode);
    EXPECT_GT((a.torques - b.torques).norm(), 1e-6) << to_string(mode);
    // Noise moves the robot away from the pose it holds exactly without noise.
    s.measurement_noise_position = s.measurement_noise_velocity = 0.0;
    const SimulationResult quiet = simulate(robot, *hold, c, s);
    EXPECT_LT(quiet.max_position_error.value, 1e-9) << to_string(mode);
    EXPECT_GT(a.max_position_error.value, 1e-8) << to_string(mode);
  }
}

// Continuous timing: the noise is drawn at each gain update and held until the next, so the
// torque's departure from the noiseless command, -K n, is constant within a gain period
// and changes from one period to the next.
TEST(PlantOptions, ContinuousNoiseIsHeldBetweenGainUpdates) {
  const Robot robot = load_robot("dual_stage");
  const TrajectoryPtr hold = hold_home(robot, 1.0);
  const ControllerSettings c = lqr(robot, 10.0);
  const auto controller = make_controller(robot, c);
  controller->reset();
  SimulationSettings s;
  s.duration = 0.05;
  s.gain_rate = 100.0;  // 10 output samples per noise draw
  s.output_dt = 1e-3;
  s.measurement_noise_position = 1e-5;
  s.measurement_noise_velocity = 1e-4;
  s.noise_seed = 11;
  const SimulationResult r = simulate(robot, *hold, c, s);
  MatrixXd offset(r.t.size(), robot.num_cables());
  for (Eigen::Index k = 0; k < r.t.size(); ++k)
    offset.row(k) =
        r.torques.row(k) - command(*controller, *hold, r.t(k), state_at(r, k)).transpose();
  for (Eigen::Index k = 1; k + 1 < r.t.size(); ++k) {
    const double jump = (offset.row(k) - offset.row(k - 1)).norm();
    if (k % 10 == 0)
      EXPECT_GT(jump, 1e-3 * offset.row(k).norm()) << "a new draw at t = " << r.t(k);
    else
      EXPECT_LT(jump, 1e-9 * offset.row(k).norm()) << "held at t = " << r.t(k);
  }
}

TEST(PlantOptions, OptionsOffByDefaultChangeNothing) {
  const Robot robot = load_robot("dual_stage");
  const TrajectoryPtr path = make_paper_path(robot, PaperPathSettings{});
  ControllerSettings c;
  c.model_payload = 0.25;
  SimulationSettings s;
  s.payload = 0.5;
  s.duration = 0.1;
  const SimulationResult a = simulate(robot, *path, c, s);
  // Zero noise with a seed, a zero delay: the same run, bit for bit.
  s.noise_seed = 99;
  s.measurement_delay = 0.0;
  const SimulationResult b = simulate(robot, *path, c, s);
  EXPECT_EQ(a.X, b.X);
  EXPECT_EQ(a.torques, b.torques);
  EXPECT_EQ(a.integrator.steps, b.integrator.steps);
  EXPECT_EQ(a.torque_clipping.rows(), a.t.size());
  EXPECT_EQ(a.torque_clipping.cwiseAbs().maxCoeff(), 0.0);
  // Saturation of a run that never reaches the envelope changes nothing either.
  s.saturate_motors = true;
  const SimulationResult c2 = simulate(robot, *path, c, s);
  ASSERT_GT(a.min_torque_margin.value, 0.0);
  EXPECT_EQ(a.X, c2.X);
  EXPECT_EQ(c2.torque_clipping_summary.clipped_samples, 0);
  EXPECT_EQ(c2.torque_clipping_summary.max.index, -1);
}

TEST(PlantOptions, BadOptionsAreRejectedNamingTheField) {
  const Robot robot = load_robot("dual_stage");
  const TrajectoryPtr path = make_paper_path(robot, PaperPathSettings{});
  ControllerSettings c;
  c.type = ControllerType::kOpenLoop;
  auto expect_invalid = [&](const SimulationSettings& s, const std::string& what) {
    try {
      simulate(robot, *path, c, s);
      ADD_FAILURE() << "no error for " << what;
    } catch (const std::invalid_argument& error) {
      EXPECT_NE(std::string(error.what()).find(what), std::string::npos) << error.what();
    }
  };
  SimulationSettings base;
  base.duration = 0.01;
  SimulationSettings s = base;
  s.measurement_noise_position = -1e-3;
  expect_invalid(s, "measurement_noise_position must be a finite number >= 0, got -0.001");
  s = base;
  s.measurement_noise_velocity = std::nan("");
  expect_invalid(s, "measurement_noise_velocity must be a finite number >= 0, got nan");
  s = base;
  s.measurement_noise_velocity = 1e-3;
  s.timing = TimingMode::kExact;
  expect_invalid(s, "measurement noise needs timing 'continuous'");
  s = base;
  s.measurement_delay = 1e-3;
  expect_invalid(s, "measurement_delay needs timing 'sampled'");
  s = base;
  s.computation_delay = true;
  expect_invalid(s, "computation_delay needs timing 'sampled', got timing 'continuous'");
  s = base;
  s.timing = TimingMode::kSampled;
  s.measurement_delay = 1.5e-3;
  expect_invalid(s,
                 "measurement_delay must be a whole number of control periods (1/control_rate "
                 "= 0.001 s), got 0.0015 s (1.5 periods)");
  s.measurement_delay = 0.06;
  expect_invalid(s, "measurement_delay must be at most 50 control periods");
  s.computation_delay = true;
  s.measurement_delay = 0.05;
  expect_invalid(s, "measurement_delay must be at most 49 control periods");
  s.measurement_delay = -0.001;
  expect_invalid(s, "measurement_delay must be a finite number >= 0");
}

TEST(PlantOptions, ScenarioPlantTableSetsTheOptions) {
  const Robot robot = load_robot("dual_stage");
  const Scenario sc = parse_scenario_toml(
      "[timing]\nmode = \"sampled\"\n[plant]\nsaturate_motors = true\n"
      "measurement_noise_position = 1e-5\nmeasurement_noise_velocity = 2e-4\nnoise_seed = 42\n"
      "measurement_delay = 0.002\ncomputation_delay = true\n",
      "s.toml", ".", robot);
  EXPECT_TRUE(sc.simulation.saturate_motors);
  EXPECT_EQ(sc.simulation.measurement_noise_position, 1e-5);
  EXPECT_EQ(sc.simulation.measurement_noise_velocity, 2e-4);
  EXPECT_EQ(sc.simulation.noise_seed, 42u);
  EXPECT_EQ(sc.simulation.measurement_delay, 0.002);
  EXPECT_TRUE(sc.simulation.computation_delay);
  const Scenario none = parse_scenario_toml("", "s.toml", ".", robot);
  EXPECT_FALSE(none.simulation.saturate_motors);
  EXPECT_EQ(none.simulation.measurement_delay, 0.0);
  auto error = [&](const std::string& text) {
    try {
      parse_scenario_toml(text, "s.toml", ".", robot);
    } catch (const ScenarioError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error("[plant]\nnoise_seed = -1\n"),
            "s.toml:2: plant.noise_seed: expected an integer >= 0, got -1");
  EXPECT_EQ(error("[plant]\nnoise_seed = 1.5\n"),
            "s.toml:2: plant.noise_seed: expected an integer >= 0, got a number");
  EXPECT_NE(error("[plant]\nmeasurement_noise_position = -1\n")
                .find("s.toml:2: plant.measurement_noise_position: expected a number >= 0"),
            std::string::npos);
  EXPECT_NE(error("[plant]\nsaturate = true\n").find("plant.saturate: unknown key"),
            std::string::npos);
  EXPECT_EQ(error("[plant]\nsaturate_motors = 1\n"),
            "s.toml:2: plant.saturate_motors: expected true or false, got an integer");
}

}  // namespace
}  // namespace cablerobot
