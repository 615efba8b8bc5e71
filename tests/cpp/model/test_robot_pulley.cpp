// Pulleys in Robot (docs/pulleys.md): a swivel pulley at a cable's first waypoint, against
// computations made here: the point model at radius 0 (lengths and L exactly, L', dynamics to
// rounding), the length against a brute-force search over the pulley circle, L against finite
// differences of those lengths, L' against finite differences of L, the cable forces by virtual
// work, the energy of a run under constant tensions, the kinematic motor speeds, the pose errors
// and the robot file's [[pulleys]] table.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "cablerobot/model/pulley.hpp"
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

// The cable direction into the pulley of cable k (all kinds of wraps): from a winch below (+z),
// above (-z), from outboard towards the centre (horizontal), and a skewed one.
Eigen::Vector3d test_axis(int k, const Eigen::Vector3d& anchor) {
  Eigen::Vector3d inward(-anchor.x(), -anchor.y(), 0.0);
  inward.normalize();
  switch (k % 4) {
    case 0:
      return Eigen::Vector3d::UnitZ();
    case 1:
      return -Eigen::Vector3d::UnitZ();
    case 2:
      return inward;
    default:
      return (inward + Eigen::Vector3d(0.3, -0.2, 0.8)).normalized();
  }
}

RobotDescription with_pulleys(RobotDescription d, double radius) {
  for (std::size_t k = 0; k < d.cables.size(); ++k) {
    CablePulley p;
    p.radius = radius;
    p.axis = test_axis(static_cast<int>(k), d.cables[k].route.front().position);
    d.cables[k].pulley = p;
  }
  return d;
}

Robot dual_stage_with(double radius) {
  return Robot(with_pulleys(load_robot("dual_stage").description(), radius));
}

// The length of cable k over its pulley, by brute force: in the plane of the axis a and of the
// cable point p (the pulley swivels into it), the circle of the pulley is X(phi) = M + r (-cos
// phi u + sin phi a) with M = A + r u, phi the angle wrapped from A; the cable is the arc to
// X(phi) and the straight line from it to p, taut where that line does not cut into the pulley
// ((p - X) . (X - M) >= 0). So the length is the smallest r phi + |p - X(phi)| over the phi
// where it does not: a scan over the circle, refined by bisection on the sign change.
double brute_force_segment(const Eigen::Vector3d& A, const Eigen::Vector3d& a, double r,
                           const Eigen::Vector3d& p) {
  const Eigen::Vector3d q = p - A;
  const Eigen::Vector3d u = (q - q.dot(a) * a).normalized();
  const Eigen::Vector3d M = A + r * u;
  auto X = [&](double phi) { return M + r * (-std::cos(phi) * u + std::sin(phi) * a); };
  auto clear = [&](double phi) { return (p - X(phi)).dot(X(phi) - M); };
  const int steps = 20000;
  double lo = -1.0;
  for (int i = 1; i <= steps; ++i) {
    const double phi = 2 * kPi * i / steps;
    if (clear(phi) >= 0.0 && clear(phi - 2 * kPi / steps) < 0.0) {
      lo = phi - 2 * kPi / steps;
      break;
    }
  }
  EXPECT_GE(lo, 0.0) << "no tangent found";
  double hi = lo + 2 * kPi / steps;
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (clear(mid) < 0.0 ? lo : hi) = mid;
  }
  return r * hi + (p - X(hi)).norm();
}

Eigen::VectorXd brute_force_lengths(const Robot& robot, const Eigen::VectorXd& X) {
  const auto& cables = robot.description().cables;
  Eigen::VectorXd l = Eigen::VectorXd::Zero(robot.num_cables());
  for (std::size_t k = 0; k < cables.size(); ++k) {
    const auto& route = cables[k].route;
    for (std::size_t i = 0; i + 1 < route.size(); ++i) {
      const Eigen::Vector3d from = reference_point(route[i], X);
      const Eigen::Vector3d to = reference_point(route[i + 1], X);
      l[k] += i == 0 && cables[k].pulley
                  ? brute_force_segment(from, cables[k].pulley->axis, cables[k].pulley->radius, to)
                  : (to - from).norm();
    }
  }
  return l;
}

TEST(RobotPulley, RadiusZeroIsThePointModel) {
  const Robot point = load_robot("dual_stage");
  const Robot zero = dual_stage_with(0.0);
  std::mt19937 rng(1);
  ModelEvaluation a = point.make_workspace(), b = zero.make_workspace();
  const int n = point.num_coordinates();
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::VectorXd X = random_pose(point, rng);
    const Eigen::VectorXd Xd = random_vector(n, rng, 0.5);
    point.evaluate(X, Xd, 0.3, a);
    zero.evaluate(X, Xd, 0.3, b);
    // The kernel at r_p = 0 computes l = |p - A| and e = (p - A)/|p - A| as the point model does.
    EXPECT_EQ(a.lengths, b.lengths);
    EXPECT_EQ(a.L, b.L);
    EXPECT_EQ(point.cable_lengths(X), zero.cable_lengths(X));
    // L' differs by rounding only ((I - e e^T) p' / f against (p' - e e.p') / f).
    EXPECT_LT((a.Ldot - b.Ldot).cwiseAbs().maxCoeff(), 1e-14 * (1 + a.Ldot.cwiseAbs().maxCoeff()));
    const Eigen::VectorXd tau = random_vector(point.num_cables(), rng, 0.2);
    Eigen::VectorXd fa(n), fb(n);
    point.forward_dynamics(a, tau, fa);
    zero.forward_dynamics(b, tau, fb);
    EXPECT_LT((fa - fb).cwiseAbs().maxCoeff(), 1e-11 * (1 + fa.cwiseAbs().maxCoeff()));
    const Eigen::VectorXd Xdd = random_vector(n, rng, 0.5);
    const auto ia = point.inverse_dynamics(X, Xd, Xdd, 0.3);
    const auto ib = zero.inverse_dynamics(X, Xd, Xdd, 0.3);
    EXPECT_LT((ia.tensions - ib.tensions).cwiseAbs().maxCoeff(),
              1e-9 * (1 + ia.tensions.cwiseAbs().maxCoeff()));
  }
  // and a small radius is near it, by about the radius
  const Robot tiny = dual_stage_with(1e-7);
  const Eigen::VectorXd X = point.home();
  const double dl = (tiny.cable_lengths(X) - point.cable_lengths(X)).cwiseAbs().maxCoeff();
  EXPECT_GT(dl, 0.0);
  EXPECT_LT(dl, 4e-7);
  EXPECT_LT((tiny.cable_jacobian(X) - point.cable_jacobian(X)).cwiseAbs().maxCoeff(), 1e-5);
}

TEST(RobotPulley, LengthsMatchABruteForceSearchOverThePulleyCircle) {
  for (const double radius : {0.01, 0.025, 0.08}) {
    const Robot r = dual_stage_with(radius);
    std::mt19937 rng(2);
    double largest_wrap_gain = 0.0;
    for (int trial = 0; trial < 8; ++trial) {
      const Eigen::VectorXd X = random_pose(r, rng, 0.05, 0.3);
      const Eigen::VectorXd bf = brute_force_lengths(r, X);
      EXPECT_LT((r.cable_lengths(X) - bf).cwiseAbs().maxCoeff(), 1e-10) << radius;
      ModelEvaluation ev = r.make_workspace();
      r.evaluate(X, Eigen::VectorXd::Zero(r.num_coordinates()), 0.0, ev);
      EXPECT_LT((ev.lengths - bf).cwiseAbs().maxCoeff(), 1e-10) << radius;
      largest_wrap_gain = std::max(largest_wrap_gain,
                                   (bf - testing::reference_lengths(r, X)).cwiseAbs().maxCoeff());
    }
    EXPECT_GT(largest_wrap_gain, 0.1 * radius);  // the pulley changes the lengths
  }
}

TEST(RobotPulley, JacobianAndItsRateMatchFiniteDifferences) {
  const Robot r = dual_stage_with(0.025);
  std::mt19937 rng(3);
  const auto lengths = [&](const Eigen::VectorXd& x) { return brute_force_lengths(r, x); };
  for (int trial = 0; trial < 4; ++trial) {
    const Eigen::VectorXd X = random_pose(r, rng, 0.05, 0.3);
    const Eigen::MatrixXd L = r.cable_jacobian(X);
    Eigen::MatrixXd fd(r.num_cables(), r.num_coordinates());
    for (int j = 0; j < r.num_coordinates(); ++j)
      fd.col(j) = central_difference(lengths, X, j, 1e-5);
    EXPECT_LT((L - fd).cwiseAbs().maxCoeff(), 1e-6) << trial;
    const Eigen::VectorXd Xd = random_vector(r.num_coordinates(), rng, 0.8);
    const Eigen::MatrixXd Ldot_fd = central_difference_along(
        [&](const Eigen::VectorXd& x) { return r.cable_jacobian(x); }, X, Xd, 1e-6);
    const Eigen::MatrixXd Ldot = r.cable_jacobian_rate(X, Xd);
    EXPECT_LT((Ldot - Ldot_fd).cwiseAbs().maxCoeff(), 1e-7) << trial;
    EXPECT_GT(Ldot.cwiseAbs().maxCoeff(), 1e-2);
    // the kinematic motor speeds agree with -L X' / r
    ModelEvaluation ws = r.make_workspace();
    Eigen::VectorXd speeds(r.num_cables());
    r.motor_speeds(X, Xd, ws, speeds);
    EXPECT_LT((speeds - r.motor_speeds(X, Xd)).cwiseAbs().maxCoeff(),
              1e-12 * (1 + speeds.cwiseAbs().maxCoeff()));
  }
}

TEST(RobotPulley, CableForcesAreTheGradientOfTheTensionPotential) {
  // Virtual work: the generalised cable force -L^T T is minus the gradient of V = sum T_k l_k
  // (constant tensions), here taken from the brute-force lengths; read back from the dynamics
  // as M X'' + h + D at X' = 0.
  const Robot r = dual_stage_with(0.025);
  std::mt19937 rng(4);
  const int n = r.num_coordinates();
  const Eigen::VectorXd T = 5.0 + 10.0 * random_vector(r.num_cables(), rng).array().abs();
  const Eigen::VectorXd X = random_pose(r, rng, 0.05, 0.3);
  const auto potential = [&](const Eigen::VectorXd& x) {
    return Eigen::Matrix<double, 1, 1>(T.dot(brute_force_lengths(r, x)));
  };
  Eigen::VectorXd grad(n);
  for (int j = 0; j < n; ++j) grad[j] = central_difference(potential, X, j, 1e-5)[0];
  ModelEvaluation ev = r.make_workspace();
  r.evaluate(X, Eigen::VectorXd::Zero(n), 0.0, ev);
  Eigen::VectorXd Xdd(n);
  r.forward_dynamics_tensions(ev, T, Xdd);
  const Eigen::VectorXd force = ev.M * Xdd + ev.h + ev.D;  // = -L^T T
  EXPECT_LT((force + grad).cwiseAbs().maxCoeff(), 1e-5 * (1 + grad.cwiseAbs().maxCoeff()));
}

TEST(RobotPulley, ARunUnderConstantTensionsConservesEnergy) {
  // M X'' + h + D = -L^T T with constant T: E = K + V_gravity + sum T_k l_k is conserved
  // (RK4, 0.2 s), which holds only if L is the gradient of the pulley lengths along the motion.
  const Robot r = dual_stage_with(0.025);
  const auto& d = r.description();
  const int n = r.num_coordinates();
  std::mt19937 rng(5);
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
  EXPECT_GT(travelled, 0.01);  // it moved
  EXPECT_LT(std::abs(energy(X, Xd) - E0), 1e-9 * (std::abs(E0) + K0));
  // With the point model's Jacobian the same lengths would not be conserved: the check can fail.
}

TEST(RobotPulley, PoseWithoutSolutionNamesTheCableAndThePose) {
  RobotDescription d = load_robot("dual_stage").description();
  const Robot point(d);
  const Eigen::VectorXd X = point.home();
  const auto pts = point.cable_points(X);
  // cable 0's axis straight at its next waypoint: the swivel angle is undefined
  CablePulley p;
  p.radius = 0.02;
  p.axis = pts[0].col(0) - pts[0].col(1);
  d.cables[0].pulley = p;
  const Robot on_axis(d);
  // cable 1: a pulley so large that its next waypoint lies inside the circle
  d.cables[0].pulley.reset();
  p.axis = Eigen::Vector3d::UnitZ();
  p.radius = 5.0;
  d.cables[1].pulley = p;
  const Robot inside(d);
  ModelEvaluation ws = on_axis.make_workspace();
  Eigen::VectorXd speeds(on_axis.num_cables());
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(X.size());
  for (const Robot* robot : {&on_axis, &inside}) {
    const std::string cable = robot->description().cables[robot == &on_axis ? 0 : 1].name;
    for (int call = 0; call < 3; ++call) {
      try {
        if (call == 0) robot->cable_lengths(X);
        if (call == 1) robot->cable_jacobian(X);
        if (call == 2) robot->motor_speeds(X, zero, ws, speeds);
        ADD_FAILURE() << "no PulleyPoseError from call " << call;
      } catch (const PulleyPoseError& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("cable '" + cable + "'"), std::string::npos) << what;
        EXPECT_NE(what.find("X = [0, 0, -0.2, 0, 0, 0, 0, 0, -0.45"), std::string::npos) << what;
        EXPECT_NE(what.find(robot == &on_axis ? "swivel axis" : "pulley circle"), std::string::npos)
            << what;
      }
    }
  }
}

TEST(RobotPulley, DescriptionsAreValidated) {
  RobotDescription d = load_robot("dual_stage").description();
  CablePulley p;
  p.radius = -0.01;
  p.axis = Eigen::Vector3d::UnitZ();
  d.cables[2].pulley = p;
  EXPECT_THROW(
      {
        try {
          Robot robot(d);
        } catch (const std::invalid_argument& e) {
          EXPECT_NE(std::string(e.what()).find("cables[2].pulley.radius"), std::string::npos);
          throw;
        }
      },
      std::invalid_argument);
  d.cables[2].pulley->radius = 0.01;
  d.cables[2].pulley->axis.setZero();
  EXPECT_THROW(
      {
        try {
          Robot robot(d);
        } catch (const std::invalid_argument& e) {
          EXPECT_NE(std::string(e.what()).find("cables[2].pulley.axis"), std::string::npos);
          throw;
        }
      },
      std::invalid_argument);
}

std::string file_with(const std::string& pulleys) {
  return builtin_robot_toml("dual_stage") + pulleys;
}

TEST(RobotPulley, RobotFileReadsPulleys) {
  const RobotDescription d = parse_robot_toml(
      file_with("[[pulleys]]\ncable = \"" + load_robot("dual_stage").description().cables[3].name +
                "\"\nradius = 0.02\naxis = [0, 0, 2]\n"),
      "test");
  ASSERT_TRUE(d.cables[3].pulley.has_value());
  EXPECT_EQ(d.cables[3].pulley->radius, 0.02);
  EXPECT_EQ(d.cables[3].pulley->axis, Eigen::Vector3d::UnitZ());  // normalised
  for (std::size_t k = 0; k < d.cables.size(); ++k) {
    if (k != 3) EXPECT_FALSE(d.cables[k].pulley.has_value());
  }
  // no pulley: the description of the built-in, unchanged
  EXPECT_FALSE(load_robot("dual_stage").description().cables[3].pulley.has_value());
  const std::string name = d.cables[3].name;
  const auto message = [&](const std::string& table) {
    try {
      parse_robot_toml(file_with(table), "test.toml");
    } catch (const RobotFileError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string good = "\ncable = \"" + name + "\"\n";
  EXPECT_NE(message("[[pulleys]]" + good + "radius = 0\naxis = [0, 0, 1]\n")
                .find("pulleys[0].radius: expected a positive number (m), got 0"),
            std::string::npos);
  EXPECT_NE(message("[[pulleys]]" + good + "radius = 0.01\naxis = [0, 0, 0]\n")
                .find("pulleys[0].axis: expected a non-zero direction"),
            std::string::npos);
  EXPECT_NE(message("[[pulleys]]" + good + "radius = 0.01\n").find("pulleys[0].axis: missing"),
            std::string::npos);
  EXPECT_NE(message("[[pulleys]]\ncable = \"nope\"\nradius = 0.01\naxis = [0, 0, 1]\n")
                .find("pulleys[0].cable: unknown cable 'nope'"),
            std::string::npos);
  EXPECT_NE(message("[[pulleys]]" + good + "radius = 0.01\naxis = [0, 0, 1]\n[[pulleys]]" + good +
                    "radius = 0.01\naxis = [0, 0, 1]\n")
                .find("pulleys[1].cable: cable '" + name + "' has a pulley already"),
            std::string::npos);
  EXPECT_NE(message("[[pulleys]]" + good + "radius = 0.01\naxis = [0, 0, 1]\nradus = 1\n")
                .find("pulleys[0].radus: unknown key; did you mean 'radius'?"),
            std::string::npos);
}

}  // namespace
}  // namespace cablerobot
