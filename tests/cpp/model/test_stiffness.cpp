// Stiffness and natural modes of elastic cables (docs/elastic.md), against closed forms the
// tests compute themselves, the nonlinear equilibrium solved here, and finite differences of
// the model's own wrench -L^T T(X) - D(X) at fixed unstretched lengths.
#include "cablerobot/model/stiffness.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "model/model_test_helpers.hpp"

namespace cablerobot {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A point mass (x, y, z held by cables; its orientation by symmetry) on cables from `anchors`.
std::string point_mass_toml(double mass, const std::vector<Eigen::Vector3d>& anchors, double ea,
                            double gravity_z) {
  std::string t = "name = \"pm\"\ngravity = [0.0, 0.0, " + std::to_string(gravity_z) +
                  "]\n[[bodies]]\nname = \"P\"\nmass = " + std::to_string(mass) +
                  "\ninertia = [0.001, 0.001, 0.001]\ndofs = [\"x\", \"y\", \"z\"]\n"
                  "[[points]]\nname = \"p\"\nbody = \"P\"\nposition = [0.0, 0.0, 0.0]\n"
                  "[motor]\ndrum_radius = 0.02\nrotor_inertia = 0.001\ndamping = 0.0\n"
                  "stall_torque = 10.0\nfree_speed = 100.0\n";
  for (std::size_t k = 0; k < anchors.size(); ++k) {
    const std::string a = "A" + std::to_string(k + 1);
    t += "[[points]]\nname = \"" + a + "\"\nbody = \"ground\"\nposition = [" +
         std::to_string(anchors[k].x()) + ", " + std::to_string(anchors[k].y()) + ", " +
         std::to_string(anchors[k].z()) + "]\n";
  }
  for (std::size_t k = 0; k < anchors.size(); ++k) {
    t += "[[cables]]\nname = \"c" + std::to_string(k + 1) + "\"\nroute = [\"A" +
         std::to_string(k + 1) + "\", \"p\"]\nea = " + std::to_string(ea) + "\n";
  }
  return t;
}

Eigen::VectorXd sorted(Eigen::VectorXd v) {
  std::sort(v.data(), v.data() + v.size());
  return v;
}

TEST(Stiffness, RobotFileReadsEaAndCa) {
  const std::vector<Eigen::Vector3d> a = {{-1, 0, 0}, {1, 0, 0}};
  Robot robot(parse_robot_toml(point_mass_toml(2.0, a, 12000.0, 0.0), "pm"));
  EXPECT_EQ(cable_axial_stiffness(robot), Eigen::Vector2d(12000.0, 12000.0));
  EXPECT_EQ(cable_axial_damping(robot), Eigen::Vector2d::Zero());
  // Without ea: rigid (EA = inf), and the stiffness refuses it naming the cable.
  Robot rigid = load_robot("dual_stage");
  EXPECT_TRUE(std::isinf(cable_axial_stiffness(rigid)[0]));
  const Eigen::VectorXd X = rigid.home();
  try {
    stiffness_matrices(rigid, X, Eigen::VectorXd::Ones(rigid.num_cables()),
                       cable_axial_stiffness(rigid));
    FAIL() << "a rigid cable has no finite stiffness";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("EA[0] (cable " + rigid.description().cables[0].name),
              std::string::npos)
        << e.what();
  }
  std::string text = point_mass_toml(2.0, a, 12000.0, 0.0);
  const std::string ca = text + "ca = 3.5\n";
  EXPECT_DOUBLE_EQ(cable_axial_damping(Robot(parse_robot_toml(ca, "pm")))[1], 3.5);
  for (const std::string bad : {"-5.0", "0.0", "nan", "\"stiff\""}) {
    std::string t = text;
    t.replace(t.rfind("ea = "), std::string::npos, "ea = " + bad + "\n");
    try {
      parse_robot_toml(t, "pm");
      FAIL() << bad;
    } catch (const RobotFileError& e) {
      EXPECT_NE(std::string(e.what()).find("cables 'c2'.ea"), std::string::npos) << e.what();
    }
  }
  std::string no_ea = text;
  no_ea.replace(no_ea.rfind("ea = "), std::string::npos, "ca = 1.0\n");
  EXPECT_THROW(parse_robot_toml(no_ea, "pm"), RobotFileError);
}

// Two opposed cables along x, pretension T, no gravity: axial omega^2 = 2 (EA + T) / (l m)
// (k = dT/dl = EA / l0 = (EA + T) / l), lateral omega^2 = 2 T / (l m) (geometric only).
TEST(Stiffness, OpposedCablesClosedForm) {
  const double m = 2.5, l = 0.8, ea = 15000.0, T = 120.0;
  const std::vector<Eigen::Vector3d> a = {{-l, 0, 0}, {l, 0, 0}};
  Robot robot(parse_robot_toml(point_mass_toml(m, a, ea, 0.0), "pm"));
  const Eigen::VectorXd X = Eigen::VectorXd::Zero(6);
  const Eigen::Vector2d tensions(T, T);
  const StiffnessMatrices s = stiffness_matrices(robot, X, tensions, cable_axial_stiffness(robot));
  EXPECT_NEAR(s.total(0, 0), 2.0 * (ea + T) / l, 1e-9);
  EXPECT_NEAR(s.total(1, 1), 2.0 * T / l, 1e-9);
  EXPECT_NEAR(s.total(2, 2), 2.0 * T / l, 1e-9);
  EXPECT_NEAR(s.unstretched_length[0], l * ea / (ea + T), 1e-12);
  const NaturalModes modes = natural_modes(robot, X, tensions, cable_axial_stiffness(robot));
  ASSERT_EQ(modes.frequencies.size(), 3);
  const double lateral = std::sqrt(2.0 * T / (l * m)) / (2.0 * kPi);
  const double axial = std::sqrt(2.0 * (ea + T) / (l * m)) / (2.0 * kPi);
  EXPECT_NEAR(modes.frequencies[0], lateral, 1e-9 * axial);
  EXPECT_NEAR(modes.frequencies[1], lateral, 1e-9 * axial);
  EXPECT_NEAR(modes.frequencies[2], axial, 1e-9 * axial);
  EXPECT_NEAR(std::abs(modes.shapes(0, 2)), 1.0 / std::sqrt(m), 1e-9);  // v^T M v = 1, along x
  // Free motors: the axial mode couples to the drums (3 x 3 problem solved here), the lateral
  // ones do not.
  const NaturalModes f =
      natural_modes(robot, X, tensions, cable_axial_stiffness(robot), 0.0, MotorCoupling::free);
  ASSERT_EQ(f.frequencies.size(), 5);
  const double k = (ea + T) / l, r = 0.02, j = 0.001;
  Eigen::Matrix3d K, M = Eigen::Vector3d(m, j, j).asDiagonal().toDenseMatrix();
  // x, beta1, beta2: l1 = l + x (cable 1 from -l), l2 = l - x; stretch_k = l_k - l0 + r beta_k.
  K << 2 * k, k * r, -k * r, k * r, k * r * r, 0, -k * r, 0, k * r * r;
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::Matrix3d> ref(K, M);
  std::vector<double> expected = {lateral, lateral};
  for (int i = 0; i < 3; ++i)
    expected.push_back(std::sqrt(std::max(ref.eigenvalues()[i], 0.0)) / (2 * kPi));
  std::sort(expected.begin(), expected.end());
  for (int i = 0; i < 5; ++i)
    EXPECT_NEAR(f.frequencies[i], expected[static_cast<std::size_t>(i)], 1e-7 * axial) << i;
}

// Four cables from (+-1, +-1, 1) m to a point mass at the origin under gravity: each cable
// along u = (a - p) / sqrt(3), T = m g sqrt(3) / 4 holds it, and K = sum_k k u u^T +
// (T / l)(I - u u^T) = [(4/3)(k - T/l) + 4 T/l] I: isotropic, in x-y and in z.
TEST(Stiffness, FourCablesIsotropic) {
  const double m = 3.0, g = 9.81, ea = 20000.0;
  const std::vector<Eigen::Vector3d> a = {{1, 1, 1}, {-1, 1, 1}, {-1, -1, 1}, {1, -1, 1}};
  Robot robot(parse_robot_toml(point_mass_toml(m, a, ea, -g), "pm4"));
  const Eigen::VectorXd X = Eigen::VectorXd::Zero(6);
  const double l = std::sqrt(3.0), T = m * g * std::sqrt(3.0) / 4.0;
  const Eigen::VectorXd tensions = Eigen::VectorXd::Constant(4, T);
  // It is an equilibrium: L^T T = -D.
  ModelEvaluation ev = robot.make_workspace();
  robot.evaluate(X, Eigen::VectorXd::Zero(6), 0.0, ev);
  EXPECT_LT((ev.L.transpose() * tensions + ev.D).norm(), 1e-12);
  Eigen::Matrix3d expected = Eigen::Matrix3d::Zero();
  const double k = (ea + T) / l;
  for (const auto& ak : a) {
    const Eigen::Vector3d u = ak / l;
    expected += k * u * u.transpose() + (T / l) * (Eigen::Matrix3d::Identity() - u * u.transpose());
  }
  const StiffnessMatrices s = stiffness_matrices(robot, X, tensions, cable_axial_stiffness(robot));
  EXPECT_LT((s.total.topLeftCorner<3, 3>() - expected).norm(), 1e-9 * expected.norm());
  const double iso = (4.0 / 3.0) * (k - T / l) + 4.0 * T / l;
  EXPECT_LT((expected - iso * Eigen::Matrix3d::Identity()).norm(), 1e-9 * iso);
  const NaturalModes modes = natural_modes(robot, X, tensions, cable_axial_stiffness(robot));
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(modes.frequencies[i], std::sqrt(iso / m) / (2 * kPi), 1e-9);
  }
}

// The static deflection under an added weight: the linear K^-1 W against the nonlinear
// equilibrium of the stretched cables (Newton here, on T_k = EA (l_k - l0_k) / l0_k), error
// second order in the weight.
TEST(Stiffness, StaticDeflectionUnderWeight) {
  const double m = 3.0, g = 9.81, ea = 5000.0;
  const std::vector<Eigen::Vector3d> a = {{1, 1, 1}, {-1.2, 0.9, 1.1}, {-1, -1, 0.9}, {0.8, -1, 1}};
  Robot robot(parse_robot_toml(point_mass_toml(m, a, ea, -g), "pm4"));
  const Eigen::Vector3d p0(0.05, -0.02, 0.0);
  Eigen::VectorXd X = Eigen::VectorXd::Zero(6);
  X.head<3>() = p0;
  const Eigen::VectorXd tensions = robot.static_tensions(X);
  ASSERT_GT(tensions.minCoeff(), 1.0);
  const StiffnessMatrices s = stiffness_matrices(robot, X, tensions, cable_axial_stiffness(robot));
  const Eigen::VectorXd l0 = s.unstretched_length;
  auto residual = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& extra) {
    Eigen::Vector3d f = m * Eigen::Vector3d(0, 0, -g) + extra;
    for (std::size_t k = 0; k < a.size(); ++k) {
      const Eigen::Vector3d d = a[k] - p;
      const double l = d.norm(), lk = l0[static_cast<Eigen::Index>(k)];
      f += ea * (l - lk) / lk * d / l;
    }
    return f;
  };
  EXPECT_LT(residual(p0, Eigen::Vector3d::Zero()).norm(), 1e-9);
  const Eigen::Matrix3d K = s.total.topLeftCorner<3, 3>();
  double previous_error = 0.0;
  for (const double w : {2.0, 1.0, 0.5}) {
    const Eigen::Vector3d W(0.3 * w, -0.2 * w, -w);  // an added weight (and a push) [N]
    Eigen::Vector3d p = p0;
    for (int it = 0; it < 30; ++it) {  // Newton, forward-difference Jacobian
      const Eigen::Vector3d r = residual(p, W);
      Eigen::Matrix3d J;
      for (int i = 0; i < 3; ++i) {
        Eigen::Vector3d q = p;
        q[i] += 1e-7;
        J.col(i) = (residual(q, W) - r) / 1e-7;
      }
      p -= J.lu().solve(r);
    }
    ASSERT_LT(residual(p, W).norm(), 1e-9);
    const Eigen::Vector3d linear = K.lu().solve(W);
    const double error = ((p - p0) - linear).norm();
    EXPECT_LT(error, 0.05 * linear.norm());
    if (previous_error > 0.0) {
      EXPECT_NEAR(previous_error / error, 4.0, 0.6) << "second order in the weight";
    }
    previous_error = error;
  }
}

// K = -d(wrench)/dX for the wrench -L^T T(X) - D(X) at fixed unstretched lengths, with
// T = EA (l - l0) / l0, by central differences at random poses of the built-in robots.
class StiffnessFiniteDifference : public ::testing::TestWithParam<std::string> {};

TEST_P(StiffnessFiniteDifference, MatchesWrenchDerivative) {
  Robot robot = load_robot(GetParam());
  const int n = robot.num_coordinates(), m = robot.num_cables();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double payload = 1.5;
  ModelEvaluation ev = robot.make_workspace();
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::VectorXd X = testing::random_pose(robot, rng, 0.03, 0.3);
    Eigen::VectorXd T(m), EA(m);
    for (int k = 0; k < m; ++k) {
      T[k] = 10.0 + 90.0 * u(rng);
      EA[k] = 5000.0 + 20000.0 * u(rng);
    }
    const StiffnessMatrices s = stiffness_matrices(robot, X, T, EA, payload);
    const Eigen::VectorXd l0 = s.unstretched_length;
    auto wrench = [&](const Eigen::VectorXd& Y) {
      robot.evaluate(Y, Eigen::VectorXd::Zero(n), payload, ev);
      const Eigen::VectorXd t = EA.cwiseProduct(ev.lengths - l0).cwiseQuotient(l0);
      return Eigen::VectorXd(-ev.L.transpose() * t - ev.D);
    };
    Eigen::MatrixXd fd(n, n);
    const double h = 1e-6;
    for (int i = 0; i < n; ++i) {
      Eigen::VectorXd p = X, q = X;
      p[i] += h;
      q[i] -= h;
      fd.col(i) = -(wrench(p) - wrench(q)) / (2 * h);
    }
    EXPECT_LT((s.total - fd).norm(), 1e-6 * s.total.norm()) << GetParam() << " trial " << trial;
    // The parts: geometric + gravity alone are the derivative at fixed tensions.
    EXPECT_LT((s.total - s.total.transpose()).norm(), 1e-9 * s.total.norm());
    EXPECT_GT(s.gravity.norm() + s.geometric.norm(), 0.0);
  }
}

INSTANTIATE_TEST_SUITE_P(Builtin, StiffnessFiniteDifference,
                         ::testing::Values("dual_stage", "cogiro"));

}  // namespace
}  // namespace cablerobot
