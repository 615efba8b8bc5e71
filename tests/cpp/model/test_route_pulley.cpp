// Pulleys at inner waypoints (docs/pulleys.md, model/route_pulley.hpp), on a moving body: the
// dual stage's pulleys on C where cables 7-12 turn. Against computations made here: wraps and
// lengths given by hand, tangency at both touching points, the length against a scan over the
// pulley circle, the point model at radius 0 (bit for bit), the Jacobian, its rate and the wrap
// rate against finite differences, virtual work, the energy of a run under constant tensions,
// the free segments, the pose errors and the robot file's `waypoint` key.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "cablerobot/model/route_pulley.hpp"
#include "model_test_helpers.hpp"

namespace cablerobot {
namespace {

using testing::central_difference;
using testing::central_difference_along;
using testing::random_pose;
using testing::random_vector;
using testing::reference_point;
using testing::reference_rotation;

constexpr double kPi = 3.14159265358979323846;

// Cables 7-12 of the dual stage (A -> pulley on C -> B) get a pulley of `radius` at C.
RobotDescription with_route_pulleys(RobotDescription d, double radius) {
  for (std::size_t k = 6; k < d.cables.size(); ++k) {
    RoutePulley p;
    p.waypoint = 1;
    p.radius = radius;
    d.cables[k].route_pulleys.push_back(p);
  }
  return d;
}

Robot dual_stage_on_c(double radius) {
  return Robot(with_route_pulleys(load_robot("dual_stage").description(), radius));
}

// The length P -> around the pulley (C, r) -> N by a scan, in the plane of P, C, N: with e1
// the direction away from both neighbours and e2 in the plane towards P, the circle is
// X(t) = C + r (cos t e1 + sin t e2); a tangent from a neighbour Q touches where
// (X - C) . (X - Q) = 0; of the two roots the one nearest t = 0 (the far side) is taken (scan
// of 20000 steps, bisection). The cable is |T1 - P| + r (t1 - t2) + |N - T2|.
struct ScanResult {
  double length, wrap;
  Eigen::Vector3d T1, T2;
};
ScanResult scan_route_pulley(const Eigen::Vector3d& P, const Eigen::Vector3d& C,
                             const Eigen::Vector3d& N, double r) {
  const Eigen::Vector3d a = (P - C).normalized(), b = (N - C).normalized();
  const Eigen::Vector3d e1 = -(a + b).normalized();
  const Eigen::Vector3d e2 = (a - a.dot(e1) * e1).normalized();
  auto X = [&](double t) { return Eigen::Vector3d(C + r * (std::cos(t) * e1 + std::sin(t) * e2)); };
  auto root = [&](const Eigen::Vector3d& Q, double sign) {
    auto g = [&](double t) { return (X(t) - C).dot(X(t) - Q); };
    const int steps = 20000;
    double lo = 0.0, hi = 0.0;
    for (int i = 0; i < steps; ++i) {  // from t = 0 towards sign * pi: the first sign change
      const double t0 = sign * kPi * i / steps, t1 = sign * kPi * (i + 1) / steps;
      if ((g(t0) > 0.0) != (g(t1) > 0.0)) {
        lo = t0;
        hi = t1;
        break;
      }
    }
    for (int it = 0; it < 200; ++it) {
      const double mid = 0.5 * (lo + hi);
      if ((g(mid) > 0.0) == (g(lo) > 0.0))
        lo = mid;
      else
        hi = mid;
    }
    return 0.5 * (lo + hi);
  };
  const double t1 = root(P, 1.0), t2 = root(N, -1.0);
  ScanResult s;
  s.T1 = X(t1);
  s.T2 = X(t2);
  s.wrap = t1 - t2;
  s.length = (s.T1 - P).norm() + r * s.wrap + (N - s.T2).norm();
  return s;
}

// Lengths of the robot from the description alone, inner pulleys by the scan.
Eigen::VectorXd scan_lengths(const Robot& robot, const Eigen::VectorXd& X) {
  const auto& cables = robot.description().cables;
  Eigen::VectorXd l = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(cables.size()));
  for (std::size_t k = 0; k < cables.size(); ++k) {
    const auto& route = cables[k].route;
    std::vector<double> radius(route.size(), 0.0);
    for (const RoutePulley& p : cables[k].route_pulleys) radius[p.waypoint] = p.radius;
    for (std::size_t i = 0; i + 1 < route.size(); ++i) {
      if (radius[i + 1] > 0.0) {
        l[k] += scan_route_pulley(reference_point(route[i], X), reference_point(route[i + 1], X),
                                  reference_point(route[i + 2], X), radius[i + 1])
                    .length;
        ++i;  // the segment out of the pulley is in the scan's length
        continue;
      }
      l[k] += (reference_point(route[i + 1], X) - reference_point(route[i], X)).norm();
    }
  }
  return l;
}

TEST(RoutePulleyKernel, WrapsGivenByHand) {
  const Eigen::Vector3d C(0.3, -0.2, 0.1), zero = Eigen::Vector3d::Zero();
  const double r = 0.04, H = 0.7;
  // Both neighbours straight above the pulley's sides: the cable hangs around the bottom half.
  const RoutePulleyKinematics half = route_pulley(
      C + Eigen::Vector3d(-r, H, 0), C, C + Eigen::Vector3d(r, H, 0), zero, zero, zero, r);
  EXPECT_NEAR(half.wrap, kPi, 1e-12);
  EXPECT_NEAR(half.length, 2 * H + kPi * r, 1e-12);
  EXPECT_LT((half.in_point - (C + Eigen::Vector3d(-r, 0, 0))).norm(), 1e-12);
  EXPECT_LT((half.out_point - (C + Eigen::Vector3d(r, 0, 0))).norm(), 1e-12);
  EXPECT_LT((half.in_direction - Eigen::Vector3d(0, -1, 0)).norm(), 1e-12);
  EXPECT_LT((half.out_direction - Eigen::Vector3d(0, 1, 0)).norm(), 1e-12);
  // Down on the left, out to the right along the bottom: a quarter turn.
  const RoutePulleyKinematics quarter = route_pulley(
      C + Eigen::Vector3d(-r, 0, H), C, C + Eigen::Vector3d(H, 0, -r), zero, zero, zero, r);
  EXPECT_NEAR(quarter.wrap, kPi / 2, 1e-12);
  EXPECT_NEAR(quarter.length, H + H + kPi * r / 2, 1e-12);
  EXPECT_LT((quarter.out_point - (C + Eigen::Vector3d(0, 0, -r))).norm(), 1e-12);
}

TEST(RoutePulleyKernel, TangentAtBothPointsAndAgreesWithAScan) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Vector3d C = random_vector(3, rng, 0.5);
    const double r = 0.01 + 0.05 * std::abs(random_vector(1, rng)[0]);
    const Eigen::Vector3d P = C + random_vector(3, rng, 1.0), N = C + random_vector(3, rng, 1.0);
    if ((P - C).norm() < 3 * r || (N - C).norm() < 3 * r) continue;
    const Eigen::Vector3d z = Eigen::Vector3d::Zero();
    const RoutePulleyKinematics k = route_pulley(P, C, N, z, z, z, r);
    // on the circle, tangent there, and the free lengths the distances to the neighbours
    EXPECT_NEAR((k.in_point - C).norm(), r, 1e-14);
    EXPECT_NEAR((k.out_point - C).norm(), r, 1e-14);
    EXPECT_NEAR((k.in_point - P).dot(k.in_point - C), 0.0, 1e-14);
    EXPECT_NEAR((k.out_point - N).dot(k.out_point - C), 0.0, 1e-14);
    EXPECT_NEAR(k.in_length, (k.in_point - P).norm(), 1e-14);
    EXPECT_NEAR(k.out_length, (N - k.out_point).norm(), 1e-14);
    EXPECT_LT((k.in_direction - (k.in_point - P).normalized()).norm(), 1e-12);
    EXPECT_LT((k.out_direction - (N - k.out_point).normalized()).norm(), 1e-12);
    // in the plane of the neighbours
    EXPECT_NEAR((k.in_point - C).dot(k.normal), 0.0, 1e-14);
    EXPECT_NEAR((k.out_point - C).dot(k.normal), 0.0, 1e-14);
    const ScanResult s = scan_route_pulley(P, C, N, r);
    EXPECT_NEAR(k.wrap, s.wrap, 1e-10);
    EXPECT_NEAR(k.length, s.length, 1e-10);
    EXPECT_LT((k.in_point - s.T1).norm(), 1e-10);
    EXPECT_LT((k.out_point - s.T2).norm(), 1e-10);
  }
}

TEST(RoutePulleyKernel, RatesMatchFiniteDifferences) {
  std::mt19937 rng(12);
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::Vector3d C = random_vector(3, rng, 0.5);
    const double r = 0.03;
    const Eigen::Vector3d P = C + random_vector(3, rng, 1.0), N = C + random_vector(3, rng, 1.0);
    if ((P - C).norm() < 3 * r || (N - C).norm() < 3 * r) continue;
    const Eigen::Vector3d Pd = random_vector(3, rng), Cd = random_vector(3, rng),
                          Nd = random_vector(3, rng);
    const RoutePulleyKinematics k = route_pulley(P, C, N, Pd, Cd, Nd, r);
    const double h = 1e-6;
    const Eigen::Vector3d z = Eigen::Vector3d::Zero();
    const RoutePulleyKinematics kp = route_pulley(P + h * Pd, C + h * Cd, N + h * Nd, z, z, z, r);
    const RoutePulleyKinematics km = route_pulley(P - h * Pd, C - h * Cd, N - h * Nd, z, z, z, r);
    EXPECT_LT((k.in_direction_rate - (kp.in_direction - km.in_direction) / (2 * h)).norm(), 1e-7);
    EXPECT_LT((k.out_direction_rate - (kp.out_direction - km.out_direction) / (2 * h)).norm(),
              1e-7);
    EXPECT_NEAR(k.wrap_rate, (kp.wrap - km.wrap) / (2 * h), 1e-7);
    // l' = -u1 . (P' - C') + u2 . (N' - C'): the length's gradient is in the directions
    EXPECT_NEAR((kp.length - km.length) / (2 * h),
                -k.in_direction.dot(Pd - Cd) + k.out_direction.dot(Nd - Cd), 1e-8);
  }
}

TEST(RoutePulleyKernel, RadiusZeroIsThePointModelAndBadPosesAreErrors) {
  const Eigen::Vector3d P(1, 0.2, 0.3), C(0.1, -0.2, 0), N(-0.4, 0.5, 0.9), z(0, 0, 0);
  const RoutePulleyKinematics k = route_pulley(P, C, N, z, z, z, 0.0);
  const Eigen::Vector3d d1 = C - P, d2 = N - C;
  EXPECT_EQ(k.in_direction, d1 / d1.norm());
  EXPECT_EQ(k.out_direction, d2 / d2.norm());
  EXPECT_EQ(k.in_length, d1.norm());
  EXPECT_EQ(k.out_length, d2.norm());
  EXPECT_THROW(route_pulley(P, C, N, z, z, z, 1.5), PulleyPoseError);  // P inside
  try {
    route_pulley(P, C, C + 2.0 * (C - P), z, z, z, 0.01);  // straight through: no plane
    ADD_FAILURE() << "no error";
  } catch (const PulleyPoseError& e) {
    EXPECT_NE(std::string(e.what()).find("on one line"), std::string::npos) << e.what();
  }
}

TEST(RobotRoutePulley, RadiusZeroIsThePointModelBitForBit) {
  const Robot point = load_robot("dual_stage");
  const Robot zero = dual_stage_on_c(0.0);
  std::mt19937 rng(13);
  ModelEvaluation a = point.make_workspace(), b = zero.make_workspace();
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::VectorXd X = random_pose(point, rng);
    const Eigen::VectorXd Xd = random_vector(point.num_coordinates(), rng, 0.5);
    point.evaluate(X, Xd, 0.3, a);
    zero.evaluate(X, Xd, 0.3, b);
    EXPECT_EQ(a.lengths, b.lengths);
    EXPECT_EQ(a.L, b.L);
    EXPECT_EQ(a.Ldot, b.Ldot);
    EXPECT_EQ(point.cable_lengths(X), zero.cable_lengths(X));
    EXPECT_EQ(point.motor_speeds(X, Xd), zero.motor_speeds(X, Xd));
  }
  // a small radius is near it, by about the radius
  const Robot tiny = dual_stage_on_c(1e-7);
  const Eigen::VectorXd X = point.home();
  const double dl = (tiny.cable_lengths(X) - point.cable_lengths(X)).cwiseAbs().maxCoeff();
  EXPECT_GT(dl, 0.0);
  EXPECT_LT(dl, 1e-6);
  EXPECT_LT((tiny.cable_jacobian(X) - point.cable_jacobian(X)).cwiseAbs().maxCoeff(), 1e-5);
}

TEST(RobotRoutePulley, LengthsJacobianRateAndAnglesAgainstIndependentComputations) {
  for (const double radius : {0.01, 0.025}) {
    const Robot r = dual_stage_on_c(radius);
    const int n = r.num_coordinates();
    std::mt19937 rng(14);
    const auto lengths = [&](const Eigen::VectorXd& x) { return scan_lengths(r, x); };
    double largest_change = 0.0;
    for (int trial = 0; trial < 3; ++trial) {
      const Eigen::VectorXd X = random_pose(r, rng, 0.03, 0.3);
      const Eigen::VectorXd ref = scan_lengths(r, X);
      EXPECT_LT((r.cable_lengths(X) - ref).cwiseAbs().maxCoeff(), 1e-10);
      largest_change =
          std::max(largest_change, (ref - testing::reference_lengths(r, X)).cwiseAbs().maxCoeff());
      const Eigen::MatrixXd L = r.cable_jacobian(X);
      Eigen::MatrixXd fd(r.num_cables(), n);
      for (int j = 0; j < n; ++j) fd.col(j) = central_difference(lengths, X, j, 1e-5);
      EXPECT_LT((L - fd).cwiseAbs().maxCoeff(), 1e-6) << trial;
      const Eigen::VectorXd Xd = random_vector(n, rng, 0.8);
      const Eigen::MatrixXd Ldot_fd = central_difference_along(
          [&](const Eigen::VectorXd& x) { return r.cable_jacobian(x); }, X, Xd, 1e-6);
      EXPECT_LT((r.cable_jacobian_rate(X, Xd) - Ldot_fd).cwiseAbs().maxCoeff(), 1e-7) << trial;
      // the kinematic motor speeds are -L X' / r_drum
      ModelEvaluation ws = r.make_workspace();
      Eigen::VectorXd speeds(r.num_cables());
      r.motor_speeds(X, Xd, ws, speeds);
      EXPECT_LT((speeds - r.motor_speeds(X, Xd)).cwiseAbs().maxCoeff(),
                1e-12 * (1 + speeds.cwiseAbs().maxCoeff()));
      // the wrap angles and their rates, against the scan and its finite differences
      const auto states = r.pulley_states(X, Xd);
      ASSERT_EQ(states.size(), 6u);
      const double h = 1e-6;
      const auto plus = r.pulley_states(X + h * Xd, Xd), minus = r.pulley_states(X - h * Xd, Xd);
      for (std::size_t s = 0; s < states.size(); ++s) {
        const Cable& cable = r.description().cables[states[s].cable];
        EXPECT_EQ(states[s].waypoint, 1);
        EXPECT_TRUE(std::isnan(states[s].swivel));
        const ScanResult scan = scan_route_pulley(reference_point(cable.route[0], X),
                                                  reference_point(cable.route[1], X),
                                                  reference_point(cable.route[2], X), radius);
        EXPECT_NEAR(states[s].wrap, scan.wrap, 1e-9);
        EXPECT_LT((states[s].in_point - scan.T1).norm(), 1e-10);
        EXPECT_LT((states[s].out_point - scan.T2).norm(), 1e-10);
        EXPECT_NEAR(states[s].wrap_rate, (plus[s].wrap - minus[s].wrap) / (2 * h), 1e-6);
      }
    }
    EXPECT_GT(largest_change, 0.5 * radius);  // the pulley changes the lengths
  }
}

TEST(RobotRoutePulley, FreeSegmentsEndAtTheTangentPoints) {
  const Robot r = dual_stage_on_c(0.025);
  const Eigen::VectorXd X = r.home();
  const auto segments = r.free_segments(X);
  const auto points = r.cable_points(X);
  for (int k = 0; k < r.num_cables(); ++k) {
    const Eigen::Matrix3Xd& s = segments[k];
    ASSERT_EQ(s.cols(), 2 * (points[k].cols() - 1));
    if (k < 6) {  // point cables: the waypoints
      EXPECT_EQ(s.col(0), points[k].col(0));
      EXPECT_EQ(s.col(1), points[k].col(1));
      continue;
    }
    const Eigen::Vector3d C = points[k].col(1);
    EXPECT_EQ(s.col(0), points[k].col(0));
    EXPECT_EQ(s.col(3), points[k].col(2));
    for (int end : {1, 2}) {  // on the circle, and the segment tangent there
      const Eigen::Vector3d T = s.col(end), other = s.col(end == 1 ? 0 : 3);
      EXPECT_NEAR((T - C).norm(), 0.025, 1e-14);
      EXPECT_NEAR((T - other).dot(T - C), 0.0, 1e-14);
    }
  }
}

TEST(RobotRoutePulley, CableForcesByVirtualWorkAndEnergy) {
  const Robot r = dual_stage_on_c(0.025);
  const auto& d = r.description();
  const int n = r.num_coordinates();
  std::mt19937 rng(15);
  {  // -L^T T read back from the dynamics is minus the gradient of sum T_k l_k (scan lengths)
    const Eigen::VectorXd T = 5.0 + 10.0 * random_vector(r.num_cables(), rng).array().abs();
    const Eigen::VectorXd X = random_pose(r, rng, 0.03, 0.3);
    const auto potential = [&](const Eigen::VectorXd& x) {
      return Eigen::Matrix<double, 1, 1>(T.dot(scan_lengths(r, x)));
    };
    Eigen::VectorXd grad(n);
    for (int j = 0; j < n; ++j) grad[j] = central_difference(potential, X, j, 1e-5)[0];
    ModelEvaluation ev = r.make_workspace();
    r.evaluate(X, Eigen::VectorXd::Zero(n), 0.0, ev);
    Eigen::VectorXd Xdd(n);
    r.forward_dynamics_tensions(ev, T, Xdd);
    const Eigen::VectorXd force = ev.M * Xdd + ev.h + ev.D;
    EXPECT_LT((force + grad).cwiseAbs().maxCoeff(), 1e-5 * (1 + grad.cwiseAbs().maxCoeff()));
  }
  // a run under constant tensions conserves K + V_gravity + sum T_k l_k (RK4, 0.2 s)
  const Eigen::VectorXd T = r.static_tensions(r.home());
  ModelEvaluation ev = r.make_workspace();
  auto accel = [&](const Eigen::VectorXd& X, const Eigen::VectorXd& Xd) {
    r.evaluate(X, Xd, 0.0, ev);
    Eigen::VectorXd Xdd(n);
    r.forward_dynamics_tensions(ev, T, Xdd);
    return Xdd;
  };
  auto energy = [&](const Eigen::VectorXd& X, const Eigen::VectorXd& Xd) {
    r.evaluate(X, Xd, 0.0, ev);
    double V = T.dot(ev.lengths);
    for (int b = 0; b < r.num_bodies(); ++b) {
      const Eigen::Matrix3d Rb = reference_rotation(X.segment<3>(6 * b + 3));
      V -= d.bodies[b].mass * d.gravity.dot(X.segment<3>(6 * b) + Rb * d.bodies[b].com);
    }
    return 0.5 * Xd.dot(ev.M * Xd) + V;
  };
  Eigen::VectorXd X = r.home(), Xd = random_vector(n, rng, 0.3);
  const double E0 = energy(X, Xd), K0 = 0.5 * Xd.dot(ev.M * Xd);
  const double dt = 1e-4;
  double travelled = 0.0;
  for (int step = 0; step < 2000; ++step) {
    const Eigen::VectorXd a1 = accel(X, Xd);
    const Eigen::VectorXd v2 = Xd + 0.5 * dt * a1, x2 = X + 0.5 * dt * Xd;
    const Eigen::VectorXd a2 = accel(x2, v2);
    const Eigen::VectorXd v3 = Xd + 0.5 * dt * a2, x3 = X + 0.5 * dt * v2;
    const Eigen::VectorXd a3 = accel(x3, v3);
    const Eigen::VectorXd v4 = Xd + dt * a3, x4 = X + dt * v3;
    const Eigen::VectorXd a4 = accel(x4, v4);
    const Eigen::VectorXd step_X = dt / 6 * (Xd + 2 * v2 + 2 * v3 + v4);
    X += step_X;
    Xd += dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4);
    travelled += step_X.norm();
  }
  EXPECT_GT(travelled, 0.01);
  EXPECT_LT(std::abs(energy(X, Xd) - E0), 1e-9 * (std::abs(E0) + K0));
}

TEST(RobotRoutePulley, PoseWithoutSolutionNamesTheCableThePulleyAndThePose) {
  const Robot big = dual_stage_on_c(0.3);  // B3 is 0.26 m from C1 at home: inside
  const Eigen::VectorXd X = big.home();
  for (int call = 0; call < 3; ++call) {
    try {
      if (call == 0) big.cable_lengths(X);
      if (call == 1) big.cable_jacobian(X);
      if (call == 2) big.free_segments(X);
      ADD_FAILURE() << "no PulleyPoseError from call " << call;
    } catch (const PulleyPoseError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("cable 'v1w1' over its pulley at C1 (radius 0.3 m)"), std::string::npos)
          << what;
      EXPECT_NE(what.find("X = [0, 0, -0.2, 0, 0, 0, 0, 0, -0.45"), std::string::npos) << what;
      EXPECT_NE(what.find("pulley circle"), std::string::npos) << what;
    }
  }
  // validation: the waypoint must be inner, pulleys not adjacent
  RobotDescription d = with_route_pulleys(load_robot("dual_stage").description(), 0.01);
  d.cables[6].route_pulleys[0].waypoint = 2;
  EXPECT_THROW(Robot{d}, std::invalid_argument);
  d = with_route_pulleys(load_robot("dual_stage").description(), 0.01);
  CablePulley p;
  p.radius = 0.01;
  p.axis = Eigen::Vector3d::UnitZ();
  d.cables[6].pulley = p;
  EXPECT_THROW(Robot{d}, std::invalid_argument);
}

std::string file_with(const std::string& pulleys) {
  return builtin_robot_toml("dual_stage") + pulleys;
}

TEST(RobotRoutePulley, RobotFileReadsTheWaypoint) {
  const RobotDescription d =
      parse_robot_toml(file_with("[[pulleys]]\ncable = \"v1w1\"\nwaypoint = \"C1\"\nradius = 0.01\n"
                                 "[[pulleys]]\ncable = \"q1\"\nradius = 0.02\naxis = [0, 0, 1]\n"),
                       "test");
  ASSERT_EQ(d.cables[6].route_pulleys.size(), 1u);
  EXPECT_EQ(d.cables[6].route_pulleys[0].waypoint, 1);
  EXPECT_EQ(d.cables[6].route_pulleys[0].radius, 0.01);
  EXPECT_FALSE(d.cables[6].pulley.has_value());
  EXPECT_TRUE(d.cables[0].pulley.has_value());
  const auto message = [&](const std::string& table) {
    try {
      parse_robot_toml(file_with(table), "test.toml");
    } catch (const RobotFileError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string good = "[[pulleys]]\ncable = \"v1w1\"\n";
  EXPECT_NE(message(good + "waypoint = \"B3\"\nradius = 0.01\n")
                .find("pulleys[0].waypoint: expected a waypoint of the route of cable 'v1w1'"),
            std::string::npos);
  EXPECT_NE(message(good + "waypoint = \"C1\"\nradius = 0.01\naxis = [0, 0, 1]\n")
                .find("pulleys[0].axis: a pulley at an inner waypoint has no axis"),
            std::string::npos);
  EXPECT_NE(message(good + "waypoint = \"C1\"\nradius = 0.01\n" + good +
                    "radius = 0.01\naxis = [0, 0, 1]\n")
                .find("has a pulley at its second waypoint already"),
            std::string::npos);
  EXPECT_NE(message(good + "radius = 0.01\naxis = [0, 0, 1]\n" + good +
                    "waypoint = \"C1\"\nradius = 0.01\n")
                .find("a pulley's neighbours must be points"),
            std::string::npos);
  EXPECT_NE(message(good + "waypoint = \"C1\"\nradius = 0.01\n" + good +
                    "waypoint = \"C1\"\nradius = 0.02\n")
                .find("has a pulley already at this waypoint"),
            std::string::npos);
}

}  // namespace
}  // namespace cablerobot
