// Closed-loop runs: the plant against energy conservation, the open loop against the model's
// inverse dynamics, SDRE tracking, the timing modes (exact vs continuous, sampled-loop
// stability at 1 and 10 kHz), the monitors on constructed negative-tension and cable-crossing
// cases, stop_on_violation, the CSV table, and the errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include "cablerobot/control/baseline_controllers.hpp"
#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/simulation/simulator.hpp"
#include "cablerobot/trajectory/trajectory.hpp"
#include "temp_path.hpp"

namespace cablerobot {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// tau = 0: the plant alone.
class ZeroTorque final : public Controller {
 public:
  using Controller::Controller;
  std::string name() const override { return "zero_torque"; }
  bool has_feedback() const override { return false; }
  void torques(const DesiredMotion&, const Eigen::Ref<const VectorXd>&,
               Eigen::Ref<VectorXd> tau) override {
    tau.setZero();
  }
};

Robot robot_with_damping(const std::string& name, const std::string& damping) {
  std::string text = builtin_robot_toml(name);
  const std::string key = "damping = 0.01";
  const auto at = text.find(key);
  EXPECT_NE(at, std::string::npos);
  text.replace(at, key.size(), "damping = " + damping);
  return Robot(parse_robot_toml(text, name + " with damping " + damping));
}

// Kinetic energy of bodies and rotors plus potential energy [J].
double energy(const Robot& robot, const VectorXd& X, const VectorXd& V) {
  const MatrixXd M = robot.mass_matrix(X, 0.0);
  const VectorXd beta_dot = robot.motor_speeds(X, V);
  double e = 0.5 * V.dot(M * V);
  for (int k = 0; k < robot.num_cables(); ++k)
    e += 0.5 * robot.description().cables[k].motor.rotor_inertia * beta_dot(k) * beta_dot(k);
  for (int b = 0; b < robot.num_bodies(); ++b)
    e -= robot.description().bodies[b].mass * robot.description().gravity.dot(X.segment<3>(6 * b));
  return e;
}

TrajectoryPtr hold_home(const Robot& robot, double duration) {
  std::vector<TrajectoryPtr> parts;
  for (int b = 0; b < robot.num_bodies(); ++b)
    parts.push_back(std::make_shared<FixedPose>(robot.home().segment<6>(6 * b), duration));
  return std::make_shared<StackedTrajectory>(parts);
}

// The dual-stage robot on the paper's path, with default controller and simulation settings
// that each test changes as it needs.
class PaperPath : public ::testing::Test {
 protected:
  // The controller modelling `model_payload`, the plant carrying `payload` [kg] for `duration` [s].
  void carrying(double model_payload, double payload, double duration) {
    c.model_payload = model_payload;
    s.payload = payload;
    s.duration = duration;
  }

  const Robot robot = load_robot("dual_stage");
  const TrajectoryPtr path = make_paper_path(robot, PaperPathSettings{});
  ControllerSettings c;
  SimulationSettings s;
};

TEST(Simulator, PassivePlantWithoutDampingConservesEnergy) {
  const Robot robot = robot_with_damping("dual_stage", "0.0");
  const int n = robot.num_coordinates();
  ZeroTorque controller(robot, 0.0);
  SimulationSettings settings;
  settings.duration = 0.5;
  settings.output_dt = 0.01;
  settings.initial_state = VectorXd::Zero(2 * n);
  settings.initial_state.head(n) = robot.home();
  // Energy drift at a tolerance: it must shrink with the tolerance (integration error, not
  // a model that creates or destroys energy).
  auto drift = [&](double rtol) {
    settings.rtol = rtol;
    settings.atol = 1e-2 * rtol;
    const SimulationResult r = simulate(robot, *hold_home(robot, 1.0), controller, settings);
    EXPECT_EQ(r.t.size(), 51);
    EXPECT_EQ(r.torques.norm(), 0.0);
    // It falls: potential energy becomes kinetic energy of bodies and rotors.
    EXPECT_GT(r.Xd.row(r.t.size() - 1).norm(), 0.05);
    const double e0 = energy(robot, r.X.row(0).transpose(), r.Xd.row(0).transpose());
    double worst = 0.0;
    for (Eigen::Index i = 0; i < r.t.size(); ++i)
      worst = std::max(
          worst, std::abs(energy(robot, r.X.row(i).transpose(), r.Xd.row(i).transpose()) - e0));
    return worst;
  };
  const double loose = drift(1e-8), tight = drift(1e-11);
  EXPECT_LT(loose, 2e-6);  // of |E| = 5 J
  EXPECT_LT(tight, 1e-8);
  EXPECT_LT(tight, 0.05 * loose);
}

TEST(Simulator, PassivePlantWithDampingLosesWhatTheMotorsDissipate) {
  const Robot robot = robot_with_damping("dual_stage", "0.05");
  const int n = robot.num_coordinates();
  ZeroTorque controller(robot, 0.0);
  SimulationSettings settings;
  settings.duration = 0.5;
  settings.output_dt = 1e-4;
  settings.initial_state = VectorXd::Zero(2 * n);
  settings.initial_state.head(n) = robot.home();
  const SimulationResult r = simulate(robot, *hold_home(robot, 1.0), controller, settings);
  // dE/dt = -sum_k c beta_k'^2, integrated by the trapezoid rule.
  double dissipated = 0.0;
  for (Eigen::Index i = 1; i < r.t.size(); ++i) {
    const double p0 = 0.05 * r.motor_speeds.row(i - 1).squaredNorm();
    const double p1 = 0.05 * r.motor_speeds.row(i).squaredNorm();
    dissipated += 0.5 * (p0 + p1) * (r.t(i) - r.t(i - 1));
  }
  const Eigen::Index last = r.t.size() - 1;
  const double loss = energy(robot, r.X.row(0).transpose(), r.Xd.row(0).transpose()) -
                      energy(robot, r.X.row(last).transpose(), r.Xd.row(last).transpose());
  EXPECT_GT(dissipated, 1e-3);
  EXPECT_NEAR(loss, dissipated, 1e-5 * dissipated + 1e-8);
}

TEST_F(PaperPath, OpenLoopWithAnExactModelFollowsThePapersPath) {
  c.type = ControllerType::kOpenLoop;
  carrying(0.5, 0.5, 1.0);
  const SimulationResult r = simulate(robot, *path, c, s);
  EXPECT_LT(r.position_error.maxCoeff(), 1e-6);
  EXPECT_LT((r.X - r.X_desired).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_EQ(r.t.size(), 1001);
  EXPECT_DOUBLE_EQ(r.t(1000), 1.0);
  // The tensions recovered from the motor equation are the model's inverse-dynamics tensions.
  VectorXd X(12), Xd(12), Xdd(12);
  path->evaluate(0.5, X, Xd, Xdd);
  const InverseDynamicsResult id = robot.inverse_dynamics(X, Xd, Xdd, 0.5);
  EXPECT_LT((r.tensions.row(500).transpose() - id.tensions).norm(), 1e-4 * id.tensions.norm());
  EXPECT_LT((r.torques.row(500).transpose() - id.torques).norm(), 1e-12 * id.torques.norm());
  EXPECT_GT(r.min_tension.minCoeff(), 0.0);
  EXPECT_FALSE(r.has_violation);
}

TEST_F(PaperPath, OpenLoopWithHalfThePayloadUnknownLeavesTheMillimetreBand) {
  c.type = ControllerType::kOpenLoop;
  carrying(0.25, 0.5, 1.0);
  const SimulationResult r = simulate(robot, *path, c, s);
  EXPECT_GT(r.max_position_error.value, 1e-3);
  ASSERT_TRUE(r.has_violation);
  EXPECT_EQ(r.violation.limit, "max_tracking_error");
  // With stop_on_violation the run ends at that sample.
  s.stop_on_violation = true;
  const SimulationResult stopped = simulate(robot, *path, c, s);
  EXPECT_TRUE(stopped.stopped_early);
  EXPECT_DOUBLE_EQ(stopped.t(stopped.t.size() - 1), r.violation.time);
  EXPECT_GT(stopped.position_error(stopped.t.size() - 1), 1e-3);
  EXPECT_LE(stopped.position_error(stopped.t.size() - 2), 1e-3);
  EXPECT_EQ((stopped.X - r.X.topRows(stopped.t.size())).norm(), 0.0);
}

TEST_F(PaperPath, SdreTracksThePathWithinAMillimetreAndBeatsTheOpenLoop) {
  // c: the default SDRE with the paper's weights; the zero-order hold's 1 kHz updates.
  carrying(0.25, 0.5, 1.0);
  s.gain_hold = GainHold::kZeroOrder;
  const SimulationResult r = simulate(robot, *path, c, s);
  EXPECT_LT(r.max_position_error.value, 1e-3);
  EXPECT_EQ(r.gain_update_time.count, 1000);  // 1 kHz, [0, 1) s
  EXPECT_GT(r.feedback_time.count, 1000);
  EXPECT_EQ(r.controller.gain_updates, 1000);
  // Consistency of the statistics only: no test asserts on how long anything takes.
  EXPECT_GE(r.gain_update_time.median_us, 0.0);
  EXPECT_LE(r.gain_update_time.median_us, r.gain_update_time.p99_us);
  EXPECT_LE(r.gain_update_time.p99_us, r.gain_update_time.max_us);
  EXPECT_EQ(r.controller_name, "sdre");
  EXPECT_EQ(r.timing, "continuous");
  EXPECT_EQ(r.gain_hold, "zero_order");
}

TEST_F(PaperPath, FirstOrderHoldStaysNearTheExactLawWithoutStoppingEveryMillisecond) {
  carrying(0.25, 0.5, 2.0);
  const SimulationResult first = simulate(robot, *path, c, s);  // the default
  EXPECT_EQ(first.gain_hold, "first_order");
  s.gain_hold = GainHold::kZeroOrder;
  const SimulationResult zero = simulate(robot, *path, c, s);
  s.gain_hold = GainHold::kFirstOrder;
  s.timing = TimingMode::kExact;
  const SimulationResult exact = simulate(robot, *path, c, s);
  // The same law to the accuracy the paper's numbers need (docs/simulation.md: measured
  // 7e-7 m over 20 s) ...
  EXPECT_LT((first.X - exact.X).cwiseAbs().maxCoeff(), 5e-6);
  EXPECT_LT(std::abs(first.max_position_error.value - exact.max_position_error.value),
            1e-3 * exact.max_position_error.value);
  EXPECT_LT(std::abs(first.max_position_error.value - zero.max_position_error.value),
            1e-3 * zero.max_position_error.value);
  // ... without one stop per gain period: no step longer than max_gain_interval, no more
  // updates than gain_rate allows, far fewer than the zero-order hold's.
  EXPECT_EQ(zero.integrator.steps >= 2000, true);
  EXPECT_LT(first.integrator.steps, zero.integrator.steps / 5);
  EXPECT_GE(first.integrator.steps, static_cast<long>(2.0 / s.max_gain_interval));
  EXPECT_LE(first.gain_update_time.count, 2001);
  EXPECT_EQ(first.integrator.reinitialisations, 0);  // no breakpoint in [0, 2] s
  // max_steps counts the steps of the one-step loop too: one error, no hang.
  s.timing = TimingMode::kContinuous;
  s.max_steps = 10;
  EXPECT_THROW(simulate(robot, *path, c, s), SimulationError);
}

TEST_F(PaperPath, ExactGainDiffersLittleFromTheHeldGainAndRestartsChangeNothing) {
  carrying(0.25, 0.5, 0.2);
  s.gain_hold = GainHold::kZeroOrder;
  const SimulationResult held = simulate(robot, *path, c, s);
  s.restart_at_gain_update = true;
  const SimulationResult restarted = simulate(robot, *path, c, s);
  s.restart_at_gain_update = false;
  s.rtol = 1e-11;
  s.atol = 1e-13;
  const SimulationResult reference = simulate(robot, *path, c, s);
  // Continuing across the small jumps of the held gain is as accurate as restarting CVODE.
  EXPECT_GT(restarted.integrator.reinitialisations, 150);
  const double continued_error = (held.X - reference.X).cwiseAbs().maxCoeff();
  const double restarted_error = (restarted.X - reference.X).cwiseAbs().maxCoeff();
  // Both are at the level the tolerances allow (measured ~1e-7 and ~7e-8 m at the defaults).
  EXPECT_LT(continued_error, 3e-7);
  EXPECT_LT(restarted_error, 3e-7);
  EXPECT_LT(continued_error, 3.0 * restarted_error);
  EXPECT_GT(restarted.integrator.steps, held.integrator.steps);
  // The gain re-solved at every right-hand side: the held 1 kHz gain is a close approximation.
  s = SimulationSettings{};
  s.payload = 0.5;
  s.duration = 0.2;
  s.timing = TimingMode::kExact;
  const SimulationResult exact = simulate(robot, *path, c, s);
  EXPECT_GT(exact.controller.gain_updates, exact.integrator.steps);
  EXPECT_LT((held.X - exact.X).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT(std::abs(held.max_position_error.value - exact.max_position_error.value), 1e-6);
}

TEST_F(PaperPath, SampledLoopIsUnstableAt1kHzAndStableAt10kHz) {
  carrying(0.5, 0.5, 0.05);
  s.timing = TimingMode::kSampled;
  s.control_rate = 1000.0;
  try {
    simulate(robot, *path, c, s);
    FAIL() << "a 1 kHz zero-order hold with the paper's weights must be reported unstable";
  } catch (const SimulationError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("unstable at 1000 Hz: spectral radius"), std::string::npos) << message;
    const double radius = std::stod(message.substr(message.find("spectral radius ") + 16));
    EXPECT_GT(radius, 10.0) << message;  // the design notes estimated about 15
    EXPECT_LT(radius, 20.0) << message;
  }
  s.control_rate = 10000.0;
  const SimulationResult r = simulate(robot, *path, c, s);
  EXPECT_LT(r.max_spectral_radius, 1.0);
  EXPECT_GT(r.max_spectral_radius, 0.99);
  EXPECT_LT(r.max_position_error.value, 1e-6);
  EXPECT_EQ(r.timing, "sampled");
}

TEST(Simulator, MonitorsCatchAConstructedNegativeTension) {
  // C pulled down at 15 m/s^2 (faster than free fall) with B held: cables would have to push.
  // The open loop with an exact model commands exactly that, the plant does it (the model
  // does not clamp tensions), and the monitors report the negative tensions.
  const Robot robot = load_robot("dual_stage");
  const int n = robot.num_coordinates();
  const int N = 101;
  VectorXd t = VectorXd::LinSpaced(N, 0.0, 0.1);
  MatrixXd X(N, n);
  for (int i = 0; i < N; ++i) {
    X.row(i) = robot.home().transpose();
    X(i, 8) -= 0.5 * 15.0 * t(i) * t(i);
  }
  const SplineTrajectory drop(t, X);
  ControllerSettings c;
  c.type = ControllerType::kOpenLoop;
  SimulationSettings s;
  const SimulationResult r = simulate(robot, drop, c, s);
  EXPECT_LT(r.min_tension_worst.value, -1.0);
  EXPECT_TRUE(r.has_violation);
  EXPECT_GT(r.min_tension(0), 0.0);  // at rest at t = 0 (natural spline: X'' = 0 there)
  // Independently: the model's inverse dynamics of the desired motion at the worst sample
  // (by symmetry several cables tie; compare the value and that cable's own tension).
  VectorXd Xs(n), Xds(n), Xdds(n);
  drop.evaluate(r.min_tension_worst.time, Xs, Xds, Xdds);
  const InverseDynamicsResult id = robot.inverse_dynamics(Xs, Xds, Xdds, 0.0);
  EXPECT_NEAR(id.tensions.minCoeff(), r.min_tension_worst.value, 1e-3);
  EXPECT_NEAR(id.tensions(r.min_tension_worst.index), r.min_tension_worst.value, 1e-3);
}

TEST(Simulator, MonitorsCatchAConstructedCableCrossing) {
  // single_stage: C yawing from 1.9 to 2.3 rad twists cables v1 and v3 through each other
  // (they share no waypoint) near 2.1 rad.
  const Robot robot = load_robot("single_stage");
  const int N = 41;
  VectorXd t = VectorXd::LinSpaced(N, 0.0, 0.4);
  MatrixXd X(N, 6);
  for (int i = 0; i < N; ++i) {
    X.row(i) = robot.home().transpose();
    const double u = t(i) / 0.4;
    X(i, 5) = 1.9 + 0.4 * (3 * u * u - 2 * u * u * u);  // rest to rest
  }
  const SplineTrajectory twist(t, X, SplineBoundary::kClamped);
  ControllerSettings c;
  c.type = ControllerType::kOpenLoop;
  SimulationSettings s;
  const SimulationResult r = simulate(robot, twist, c, s);
  EXPECT_LT(r.min_cable_distance_worst.value, 5e-4);
  const std::pair<int, int> pair(r.min_cable_distance_worst.index,
                                 r.min_cable_distance_worst.index2);
  EXPECT_TRUE(pair == std::make_pair(0, 2) || pair == std::make_pair(2, 4) ||
              pair == std::make_pair(0, 4))
      << pair.first << ", " << pair.second;
  // Before and after the crossing the cables are clear of each other.
  EXPECT_GT(r.min_cable_distance(0), 0.01);
  EXPECT_GT(r.min_cable_distance(r.t.size() - 1), 0.01);
  const double yaw_at_crossing =
      r.X(static_cast<Eigen::Index>(std::lround(r.min_cable_distance_worst.time / 1e-3)), 5);
  EXPECT_GT(yaw_at_crossing, 2.0);
  EXPECT_LT(yaw_at_crossing, 2.2);
}

TEST(Simulator, RotationalVariantAndSingleStageRun) {
  for (const std::string name : {"dual_stage", "single_stage"}) {
    const Robot robot = load_robot(name);
    PaperPathSettings p;
    p.rotation = true;
    const TrajectoryPtr path = make_paper_path(robot, p);
    ControllerSettings c;
    c.model_payload = 0.5;
    SimulationSettings s;
    s.payload = 0.5;
    s.duration = 0.5;
    const SimulationResult r = simulate(robot, *path, c, s);
    EXPECT_LT(r.max_position_error.value, 1e-3) << name;
    const int psi = 6 * robot.description().end_effector + 3;
    EXPECT_NEAR(r.X(500, psi), 0.03 * std::sin(M_PI * 0.5 / 2), 1e-5) << name;
  }
}

TEST(Simulator, CsvTableHasOneRowPerSampleAndNamedColumns) {
  const Robot robot = load_robot("single_stage");
  const TrajectoryPtr path = make_paper_path(robot, PaperPathSettings{});
  ControllerSettings c;
  c.type = ControllerType::kComputedTorque;
  SimulationSettings s;
  s.duration = 0.0105;  // not a multiple of output_dt: the end is a sample too
  const SimulationResult r = simulate(robot, *path, c, s);
  ASSERT_EQ(r.t.size(), 12);
  EXPECT_DOUBLE_EQ(r.t(11), 0.0105);
  const auto names = sample_column_names(robot);
  EXPECT_EQ(names.front(), "t");
  EXPECT_EQ(names[1], "X[C.x]");
  EXPECT_EQ(names.back(), "position_error");
  const MatrixXd table = sample_table(r);
  EXPECT_EQ(table.cols(), static_cast<Eigen::Index>(names.size()));
  EXPECT_EQ(table.rows(), 12);
  const std::string path_csv = unique_temp_path("samples.csv");
  write_samples_csv(robot, r, path_csv);
  std::ifstream in(path_csv);
  std::string line;
  int lines = 0;
  std::getline(in, line);
  EXPECT_EQ(line.substr(0, 8), "t,X[C.x]");
  while (std::getline(in, line)) ++lines;
  EXPECT_EQ(lines, 12);
  std::remove(path_csv.c_str());
  EXPECT_THROW(write_samples_csv(robot, r, "/nonexistent/dir/x.csv"), std::runtime_error);
}

TEST_F(PaperPath, CvodeFailureIsASimulationErrorWithTheTime) {
  s.duration = 0.01;
  s.max_steps = 1;
  try {
    simulate(robot, *path, c, s);
    FAIL() << "expected SimulationError";
  } catch (const SimulationError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("simulate fails: CVODE CVode returned CV_TOO_MUCH_WORK at t = "),
              std::string::npos)
        << message;
  }
}

// Issue 9, item 3: the interrupt callback is asked during the run (not only at its end),
// at most every few ms, and a true answer stops the run with Interrupted.
TEST_F(PaperPath, InterruptCallbackStopsTheRun) {
  s.duration = 5.0;
  int calls = 0;
  s.interrupt = [&calls] { return ++calls >= 3; };
  try {
    simulate(robot, *path, c, s);
    FAIL() << "expected Interrupted";
  } catch (const Interrupted& error) {
    EXPECT_NE(std::string(error.what()).find("simulate fails: interrupted at t = "),
              std::string::npos)
        << error.what();
  }
  EXPECT_EQ(calls, 3);
  // Never asked to stop: the run completes and the callback was asked along the way.
  calls = 0;
  s.duration = 0.2;
  s.interrupt = [&calls] {
    ++calls;
    return false;
  };
  const SimulationResult r = simulate(robot, *path, c, s);
  EXPECT_NEAR(r.t(r.t.size() - 1), 0.2, 1e-12);
  EXPECT_GE(calls, 1);
}

// Issue 9, item 8: failures once the run has started are numerical (SimulationError), not
// bad arguments: a singular pose reached (theta_C = pi/2 at the start) and an overflowing
// state.
TEST_F(PaperPath, NumericalFailuresDuringTheRunAreSimulationErrors) {
  c.type = ControllerType::kOpenLoop;
  s.duration = 0.01;
  VectorXd x(2 * robot.num_coordinates());
  VectorXd X(robot.num_coordinates()), Xd(robot.num_coordinates()), Xdd(robot.num_coordinates());
  path->evaluate(0.0, X, Xd, Xdd);
  x << X, Xd;
  x[10] = M_PI / 2;  // theta of C
  s.initial_state = x;
  try {
    simulate(robot, *path, c, s);
    FAIL() << "expected SimulationError";
  } catch (const SimulationError& error) {
    EXPECT_NE(std::string(error.what()).find("gimbal lock"), std::string::npos) << error.what();
  }
  x << X, Xd;
  x.tail(robot.num_coordinates()).setConstant(1e300);  // velocities that overflow at once
  s.initial_state = x;
  try {
    simulate(robot, *path, c, s);
    FAIL() << "expected SimulationError";
  } catch (const SimulationError& error) {
    EXPECT_NE(std::string(error.what()).find("simulate fails"), std::string::npos) << error.what();
  } catch (const std::invalid_argument& error) {
    FAIL() << "a numerical failure reported as a bad argument: " << error.what();
  }
}

// Issue 9, items 2 and 10: settings the run cannot resolve or hold are refused, naming the
// bound (gain_rate = 1e9 dropped the last sample, duration = 1e-12 simulated nothing, an
// output_dt of 1e-9 s over 20 s asked for 73 GB).
TEST_F(PaperPath, SettingsBeyondResolutionOrMemoryAreRefused) {
  auto message = [&](const SimulationSettings& settings) {
    try {
      simulate(robot, *path, c, settings);
    } catch (const std::invalid_argument& error) {
      return std::string(error.what());
    }
    return std::string("no error");
  };
  s.duration = 0.01;
  s.gain_rate = 1e9;
  EXPECT_NE(message(s).find("gain_rate 1e+09 Hz is beyond what the run resolves (at most 1e+06 Hz"),
            std::string::npos)
      << message(s);
  s = SimulationSettings{};
  s.duration = 1e-12;
  EXPECT_NE(message(s).find("duration 1e-12 s is beyond what the run resolves"), std::string::npos)
      << message(s);
  s = SimulationSettings{};
  s.output_dt = 1e-6;
  EXPECT_NE(message(s).find("more than 3.2e+07 values (256 MB); raise output_dt"),
            std::string::npos)
      << message(s);
  s = SimulationSettings{};
  s.max_steps = 2000000000;
  EXPECT_NE(message(s).find("max_steps must be at most 1e+09"), std::string::npos) << message(s);
}

TEST_F(PaperPath, BadSettingsAreRejected) {
  c.type = ControllerType::kOpenLoop;
  auto expect_invalid = [&](const SimulationSettings& settings, const std::string& what) {
    try {
      simulate(robot, *path, c, settings);
      ADD_FAILURE() << "no error for " << what;
    } catch (const std::invalid_argument& error) {
      EXPECT_NE(std::string(error.what()).find(what), std::string::npos) << error.what();
    }
  };
  s.duration = 30.0;
  expect_invalid(s, "longer than the trajectory");
  s = SimulationSettings{};
  s.gain_rate = 0.0;
  expect_invalid(s, "gain_rate");
  s = SimulationSettings{};
  s.output_dt = -1.0;
  expect_invalid(s, "output_dt");
  s = SimulationSettings{};
  s.rtol = std::nan("");
  expect_invalid(s, "rtol");
  s = SimulationSettings{};
  s.payload = -0.1;
  expect_invalid(s, "payload");
  s = SimulationSettings{};
  s.initial_state = VectorXd::Zero(3);
  expect_invalid(s, "initial_state has size 3");
  const Robot single = load_robot("single_stage");
  const TrajectoryPtr six = make_paper_path(single, PaperPathSettings{});
  try {
    simulate(robot, *six, c, SimulationSettings{});
    ADD_FAILURE() << "no error for a trajectory of the wrong size";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("trajectory has 6 coordinates"), std::string::npos);
  }
  EXPECT_THROW(parse_timing_mode("discrete"), std::invalid_argument);
}

}  // namespace
}  // namespace cablerobot
