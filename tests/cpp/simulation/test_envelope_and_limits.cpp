// The motor torque-speed envelope and the limits the monitors enforce, each against an
// evaluation written here from the robot file's numbers (stall_torque, free_speed and the
// [limits] table), at speeds where the speed term of the envelope matters (a large fraction of
// the free speed, both signs), in real closed-loop runs. These are the C++ counterparts of the
// pytest checks (the DLCC of a fast path against its closed form included), so that the C++
// suite alone catches a wrong envelope, a tracking error that ignores a direction, or a
// monitor that ignores or shifts a limit (docs/testing.md).
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "cablerobot/analysis/path_capacity.hpp"
#include "cablerobot/model/euler_angles.hpp"
#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/simulation/simulator.hpp"
#include "cablerobot/trajectory/trajectory.hpp"

namespace cablerobot {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// tau_s (1 - |speed| / omega_0), written out here from the motor data of the file.
double envelope(const Motor& motor, double speed) {
  const double tau_s = motor.stall_torque;
  const double omega_0 = motor.free_speed;
  return tau_s - tau_s * std::fabs(speed) / omega_0;
}

// The robot file with one line of its text replaced (e.g. a limit).
Robot robot_with(const std::string& name, const std::string& key, const std::string& line) {
  std::string text = builtin_robot_toml(name);
  const auto at = text.find(key);
  EXPECT_NE(at, std::string::npos) << key;
  const auto end = text.find('\n', at);
  text.replace(at, end - at, line);
  return Robot(parse_robot_toml(text, name + " with " + line));
}

TrajectoryPtr hold_home(const Robot& robot, double duration) {
  std::vector<TrajectoryPtr> parts;
  for (int b = 0; b < robot.num_bodies(); ++b)
    parts.push_back(std::make_shared<FixedPose>(robot.home().segment<6>(6 * b), duration));
  return std::make_shared<StackedTrajectory>(parts);
}

// A fast version of the paper's circle: twice the radius in a seventh of the time, so that the
// motors of the end-effector's cables turn at up to ~0.8 of their free speed, both ways.
PaperPathSettings fast_path() {
  PaperPathSettings p;
  p.radius = 0.10;
  p.duration = 3.0;
  return p;
}

// single_stage's fast circle: 0.10 m in 5 s (its motors reach ~0.45 of their free speed).
TrajectoryPtr fast_single_stage_path(const Robot& robot) {
  PaperPathSettings p;
  p.radius = 0.10;
  p.duration = 5.0;
  return make_paper_path(robot, p);
}

// A closed-loop run, computed torque with the exact model (it tracks to ~1e-8 m, so the run's
// torques are the inverse dynamics of the desired motion), sampled every `output_dt` (5 ms).
SimulationResult exact_computed_torque(const Robot& robot, const Trajectory& path, double payload,
                                       bool stop_on_violation = false, double output_dt = 0.005) {
  ControllerSettings c;
  c.type = ControllerType::kComputedTorque;
  c.model_payload = payload;
  SimulationSettings s;
  s.payload = payload;
  s.output_dt = output_dt;
  s.stop_on_violation = stop_on_violation;
  return simulate(robot, path, c, s);
}

TEST(Envelope, TorqueLimitsAreTheEnvelopeAtAnySpeedAndSign) {
  for (const std::string name : {"dual_stage", "single_stage"}) {
    const Robot robot = load_robot(name);
    const int m = robot.num_cables();
    for (const double fraction : {-1.2, -0.9, -0.6, -0.3, 0.0, 0.3, 0.6, 0.9, 1.2}) {
      VectorXd speeds(m);
      for (int k = 0; k < m; ++k)
        speeds(k) = fraction * (1.0 + 0.01 * k) * robot.description().cables[k].motor.free_speed;
      const VectorXd limits = robot.torque_limits(speeds);
      for (int k = 0; k < m; ++k) {
        const Motor& motor = robot.description().cables[k].motor;
        EXPECT_NEAR(limits(k), envelope(motor, speeds(k)), 1e-14 * motor.stall_torque)
            << name << " motor " << k << " at " << fraction << " free speed";
        EXPECT_DOUBLE_EQ(motor.torque_limit(speeds(k)), limits(k));
      }
    }
  }
}

TEST(Envelope, TorqueMarginOfAFastClosedLoopRunIsTheEnvelopeSampleBySample) {
  const Robot robot = load_robot("dual_stage");
  const SimulationResult r =
      exact_computed_torque(robot, *make_paper_path(robot, fast_path()), 0.3);
  const int m = robot.num_cables();
  ASSERT_EQ(r.t.size(), 601);
  double fastest_out = 0.0, fastest_in = 0.0, worst = INFINITY;
  for (Eigen::Index i = 0; i < r.t.size(); ++i) {
    const VectorXd X = r.X.row(i).transpose();
    const VectorXd V = r.Xd.row(i).transpose();
    // The motor speeds from the cable Jacobian: beta' = -(L X') / r.
    const VectorXd cable_rates = robot.cable_jacobian(X) * V;
    ASSERT_EQ(cable_rates.size(), m);
    for (int k = 0; k < m; ++k) {
      const Motor& motor = robot.description().cables[k].motor;
      const double speed = -cable_rates(k) / motor.drum_radius;
      ASSERT_NEAR(r.motor_speeds(i, k), speed, 1e-9 * motor.free_speed) << i << " " << k;
      const double expected = envelope(motor, speed) - std::fabs(r.torques(i, k));
      ASSERT_NEAR(r.torque_margin(i, k), expected, 1e-12) << "sample " << i << " motor " << k;
      fastest_out = std::max(fastest_out, speed / motor.free_speed);
      fastest_in = std::min(fastest_in, speed / motor.free_speed);
      worst = std::min(worst, expected);
    }
  }
  // The speed term matters: a large fraction of the free speed, in both directions.
  EXPECT_GT(fastest_out, 0.5);
  EXPECT_LT(fastest_in, -0.5);
  EXPECT_DOUBLE_EQ(r.min_torque_margin.value, worst);
}

TEST(Envelope, ABrokenEnvelopeIsTheFirstViolationOfAFastRun) {
  // single_stage, a fast circle at 1 kg: the torques needed exceed the envelope; the first
  // violation is the first sample where some |tau| exceeds tau_s (1 - |beta'| / omega_0).
  const Robot robot = load_robot("single_stage");
  const SimulationResult r = exact_computed_torque(robot, *fast_single_stage_path(robot), 1.0);
  Eigen::Index first = -1;
  for (Eigen::Index i = 0; i < r.t.size() && first < 0; ++i)
    for (int k = 0; k < robot.num_cables(); ++k) {
      const Motor& motor = robot.description().cables[k].motor;
      if (std::fabs(r.torques(i, k)) > envelope(motor, r.motor_speeds(i, k))) first = i;
    }
  ASSERT_GE(first, 0);
  ASSERT_TRUE(r.has_violation);
  EXPECT_EQ(r.violation.limit, "torque_envelope");
  EXPECT_DOUBLE_EQ(r.violation.time, r.t(first));
}

// The closed-form capacity of a desired motion, written here: along the path the torques and
// tensions that produce it are affine in the payload, tau(m) = tau(0) + m (tau(1) - tau(0)),
// T(m) likewise (the model's inverse dynamics at 0 and 1 kg, affinity checked at 0.5 kg), and
// the envelope of the motor speed -(L X')/r does not depend on m. So the capacity is the
// smallest root m >= 0 of |tau_k(m)| = tau_s (1 - |beta_k'|/omega_0) or T_k(m) = T_min.
// `stall_only` uses tau_s at every speed instead (how much the speed term takes away).
struct ClosedForm {
  double capacity = INFINITY, stall_only = INFINITY;
  std::string binding;
  double fastest = 0.0;  ///< max |beta'| / omega_0 over the path
};

ClosedForm closed_form_capacity(const Robot& robot, const Trajectory& path, double dt) {
  const int n = robot.num_coordinates(), m = robot.num_cables();
  const double t_min = robot.description().limits.min_tension;
  ClosedForm out;
  VectorXd X(n), Xd(n), Xdd(n);
  const auto samples = static_cast<int>(std::round(path.duration() / dt));
  for (int i = 0; i <= samples; ++i) {
    path.evaluate(std::min(i * dt, path.duration()), X, Xd, Xdd);
    const InverseDynamicsResult at0 = robot.inverse_dynamics(X, Xd, Xdd, 0.0);
    const InverseDynamicsResult at1 = robot.inverse_dynamics(X, Xd, Xdd, 1.0);
    const InverseDynamicsResult half = robot.inverse_dynamics(X, Xd, Xdd, 0.5);
    EXPECT_LT((half.torques - 0.5 * (at0.torques + at1.torques)).lpNorm<Eigen::Infinity>(), 1e-12);
    const VectorXd cable_rates = robot.cable_jacobian(X) * Xd;
    for (int k = 0; k < m; ++k) {
      const Motor& motor = robot.description().cables[k].motor;
      const double speed = -cable_rates(k) / motor.drum_radius;
      out.fastest = std::max(out.fastest, std::fabs(speed) / motor.free_speed);
      const double tau0 = at0.torques(k), dtau = at1.torques(k) - tau0;
      const double T0 = at0.tensions(k), dT = at1.tensions(k) - T0;
      if (dtau != 0.0) {  // the root on the side dtau points to
        const double root = (std::copysign(envelope(motor, speed), dtau) - tau0) / dtau;
        if (root >= 0.0 && root < out.capacity) {
          out.capacity = root;
          out.binding = "torque_envelope";
        }
        const double stall = (std::copysign(motor.stall_torque, dtau) - tau0) / dtau;
        if (stall >= 0.0) out.stall_only = std::min(out.stall_only, stall);
      }
      if (dT < 0.0 && (t_min - T0) / dT >= 0.0 && (t_min - T0) / dT < out.capacity) {
        out.capacity = (t_min - T0) / dT;
        out.binding = "min_tension";
      }
    }
  }
  return out;
}

TEST(Envelope, DlccOfAFastPathIsTheClosedFormCapacity) {
  // single_stage on its fast circle. The DLCC by bisection on the payload over real
  // closed-loop runs (exact_computed_torque: its torques are the inverse dynamics of the
  // desired motion) must bracket the closed-form capacity computed above on the runs' sample
  // grid; the library's path_capacity must equal it.
  const Robot robot = load_robot("single_stage");
  const TrajectoryPtr path = fast_single_stage_path(robot);
  const double dt = 0.005;
  const ClosedForm expected = closed_form_capacity(robot, *path, dt);
  ASSERT_TRUE(std::isfinite(expected.capacity));
  EXPECT_EQ(expected.binding, "torque_envelope");
  EXPECT_GT(expected.fastest, 0.4);                         // the speed term matters ...
  EXPECT_LT(expected.capacity, 0.8 * expected.stall_only);  // ... and decides the capacity

  auto feasible = [&](double payload, std::string* limit) {
    const SimulationResult r = exact_computed_torque(robot, *path, payload, true);
    if (limit != nullptr) *limit = r.violation.limit;
    return !r.has_violation;
  };
  double lo = 0.0, hi = 0.25;
  ASSERT_TRUE(feasible(lo, nullptr));
  while (feasible(hi, nullptr)) {
    lo = hi;
    hi *= 2.0;
    ASSERT_LT(hi, 100.0) << "no infeasible payload found";
  }
  const double tolerance = 1e-3;
  while (hi - lo > tolerance) {
    const double mid = 0.5 * (lo + hi);
    (feasible(mid, nullptr) ? lo : hi) = mid;
  }
  EXPECT_LE(lo - 1e-4, expected.capacity) << "closed loop [" << lo << ", " << hi << "] kg";
  EXPECT_GE(hi + 1e-4, expected.capacity) << "closed loop [" << lo << ", " << hi << "] kg";
  std::string limit;
  EXPECT_FALSE(feasible(hi, &limit));
  EXPECT_EQ(limit, expected.binding);

  PathCapacitySettings settings;
  settings.sample_dt = dt;
  settings.stride = 1;
  const PathCapacity library = path_capacity(robot, *path, settings);
  ASSERT_EQ(library.status, "bounded");
  EXPECT_NEAR(library.payload, expected.capacity, 1e-9 * expected.capacity);
}

TEST(Payload, InertiaPerKgOfTheFileEntersTheMassMatrix) {
  // The built-in robots carry a point mass (inertia_per_kg = 0), so nothing else would notice
  // if the payload's inertia were left out. With J = diag(0.01, 0.01, 0.02) m^2 per kg, the
  // payload's share of the kinetic energy, 1/2 X'^T (M(1 kg) - M(0)) X', must be
  // 1/2 |v_C|^2 + 1/2 w^T J w, with the body angular velocity w from R^T R' by differences.
  const Robot robot =
      robot_with("dual_stage", "inertia_per_kg = ", "inertia_per_kg = [0.01, 0.01, 0.02]");
  const int c = robot.description().payload.body;
  const Eigen::Matrix3d J = Eigen::Vector3d(0.01, 0.01, 0.02).asDiagonal();
  ASSERT_LT((robot.description().payload.inertia_per_kg - J).norm(), 1e-15);
  VectorXd X = robot.home();
  VectorXd Xd = VectorXd::Zero(robot.num_coordinates());
  X.segment<3>(6 * c + 3) << 0.1, -0.05, 0.3;
  Xd.segment<6>(6 * c) << 0.1, -0.2, 0.05, 0.7, -0.4, 0.9;
  const Eigen::Vector3d a = X.segment<3>(6 * c + 3), rates = Xd.segment<3>(6 * c + 3);
  const double eps = 1e-6;
  const Eigen::Matrix3d W = rotation_matrix(a).transpose() *
                            (rotation_matrix(a + eps * rates) - rotation_matrix(a - eps * rates)) /
                            (2 * eps);
  const Eigen::Vector3d w(W(2, 1), W(0, 2), W(1, 0));
  const double expected = 0.5 * Xd.segment<3>(6 * c).squaredNorm() + 0.5 * w.dot(J * w);
  const MatrixXd dM = robot.mass_matrix(X, 1.0) - robot.mass_matrix(X, 0.0);
  EXPECT_NEAR(0.5 * Xd.dot(dM * Xd), expected, 1e-8 * expected);
  EXPECT_GT(0.5 * w.dot(J * w), 0.1 * expected);  // the inertia part is not negligible
}

TEST(Limits, TrackingErrorIsTheThreeDimensionalDistanceAndAnErrorInZCounts) {
  // Open loop holding home with a payload the model does not know: C sags straight down, so
  // the error is (almost) only in z. The recorded error must be the 3-D distance of C.
  for (const std::string name : {"dual_stage", "single_stage"}) {
    const Robot robot = load_robot(name);
    ControllerSettings c;
    c.type = ControllerType::kOpenLoop;
    c.model_payload = 0.0;
    SimulationSettings s;
    s.payload = 0.2;
    s.output_dt = 0.005;
    const SimulationResult r = simulate(robot, *hold_home(robot, 0.3), c, s);
    const int ee = 6 * robot.description().end_effector;
    double worst_z = 0.0, worst_xy = 0.0;
    Eigen::Index first = -1;
    const double e_w = robot.description().limits.max_tracking_error;
    for (Eigen::Index i = 0; i < r.t.size(); ++i) {
      const double dx = r.X(i, ee) - r.X_desired(i, ee);
      const double dy = r.X(i, ee + 1) - r.X_desired(i, ee + 1);
      const double dz = r.X(i, ee + 2) - r.X_desired(i, ee + 2);
      const double distance = std::sqrt(dx * dx + dy * dy + dz * dz);
      ASSERT_NEAR(r.position_error(i), distance, 1e-15) << name << " sample " << i;
      worst_z = std::max(worst_z, std::fabs(dz));
      worst_xy = std::max(worst_xy, std::hypot(dx, dy));
      if (first < 0 && distance > e_w) first = i;
    }
    EXPECT_GT(worst_z, 2.0 * e_w) << name;   // beyond the file's limit, in z
    EXPECT_LT(worst_xy, 0.1 * e_w) << name;  // and (almost) nothing in x, y
    ASSERT_GE(first, 0);
    ASSERT_TRUE(r.has_violation) << name;
    EXPECT_EQ(r.violation.limit, "max_tracking_error") << name;
    EXPECT_DOUBLE_EQ(r.violation.time, r.t(first)) << name;
    EXPECT_DOUBLE_EQ(r.violation.limit_value, 0.001) << name;  // the file's [limits]
  }
}

// Computed torque holding `robot` at home for 0.1 s, sampled every 10 ms (stopping at the
// first violation if `stop_on_violation`).
SimulationResult computed_torque_at_home(const Robot& robot, bool stop_on_violation = false) {
  return exact_computed_torque(robot, *hold_home(robot, 0.1), 0.0, stop_on_violation, 0.01);
}

TEST(Limits, TensionLimitOfTheFileIsEnforcedExactly) {
  // Holding home (statics): the smallest tension is a fixed number T0. A file whose
  // min_tension is just above T0 is broken at t = 0; one just below it never is.
  const Robot plain = load_robot("single_stage");
  const SimulationResult base = computed_torque_at_home(plain);
  ASSERT_FALSE(base.has_violation);
  const double t0 = plain.static_tensions(plain.home(), 0.0).minCoeff();
  EXPECT_NEAR(base.min_tension_worst.value, t0, 1e-6);
  for (const double offset : {0.01, -0.01}) {
    const double limit = t0 + offset;
    const Robot robot =
        robot_with("single_stage", "min_tension = ", "min_tension = " + std::to_string(limit));
    ASSERT_NEAR(robot.description().limits.min_tension, limit, 1e-6);
    const SimulationResult r = computed_torque_at_home(robot);
    if (offset > 0) {
      ASSERT_TRUE(r.has_violation) << limit;
      EXPECT_EQ(r.violation.limit, "min_tension");
      EXPECT_EQ(r.violation.time, 0.0);
      EXPECT_DOUBLE_EQ(r.violation.limit_value, robot.description().limits.min_tension);
      EXPECT_NEAR(r.violation.value, t0, 1e-6);
    } else {
      EXPECT_FALSE(r.has_violation) << r.violation.limit << " " << r.violation.value;
    }
  }
}

TEST(Limits, ClearanceLimitOfTheFileIsEnforcedExactly) {
  // Holding home: the cables' closest pair is a fixed distance d0 apart (checked against a
  // brute-force search in test_cable_geometry). A file whose min_cable_distance is just above d0 is
  // broken at t = 0 (and a run that stops on violations ends there); one just below never is.
  // (A constructed crossing cannot serve: every pose that crosses cables of these robots also
  // needs a negative tension, which the monitors report first.)
  const Robot plain = load_robot("single_stage");
  const SimulationResult base = computed_torque_at_home(plain);
  ASSERT_FALSE(base.has_violation);
  const double d0 = base.min_cable_distance(0);
  EXPECT_GT(d0, 0.01);
  EXPECT_NEAR(base.min_cable_distance_worst.value, d0, 1e-9);
  for (const double offset : {1e-3, -1e-3}) {
    const double limit = d0 + offset;
    const Robot robot = robot_with(
        "single_stage", "min_cable_distance = ", "min_cable_distance = " + std::to_string(limit));
    const double d_min = robot.description().limits.min_cable_distance;
    ASSERT_NEAR(d_min, limit, 1e-6);
    const SimulationResult r = computed_torque_at_home(robot);
    if (offset > 0) {
      ASSERT_TRUE(r.has_violation) << limit;
      EXPECT_EQ(r.violation.limit, "min_cable_distance");
      EXPECT_EQ(r.violation.time, 0.0);
      EXPECT_DOUBLE_EQ(r.violation.limit_value, d_min);
      EXPECT_NEAR(r.violation.value, d0, 1e-9);
      const SimulationResult stopped = computed_torque_at_home(robot, true);
      EXPECT_EQ(stopped.t.size(), 1);
    } else {
      EXPECT_FALSE(r.has_violation) << r.violation.limit << " " << r.violation.value;
      EXPECT_EQ(r.t.size(), base.t.size());
    }
  }
}

}  // namespace
}  // namespace cablerobot
