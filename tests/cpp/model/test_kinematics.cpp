// Kinematics: orientation maps, waypoint positions, cable lengths, the cable Jacobian L and
// its rate L', each against an independent computation (Eigen's angle-axis rotations,
// central finite differences).
#include <gtest/gtest.h>

#include "cablerobot/model/euler_angles.hpp"
#include "model/model_test_helpers.hpp"

namespace cablerobot {
namespace {

using testing::random_pose;
using testing::random_vector;

Robot twisted() { return Robot(parse_robot_toml(testing::kTwistedRobotToml, "twisted")); }

TEST(EulerAngles, RotationMatchesAngleAxisProduct) {
  std::mt19937 rng(1);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Vector3d a = random_vector(3, rng, 2.0);
    EXPECT_LT((rotation_matrix(a) - testing::reference_rotation(a)).norm(), 1e-14);
  }
}

TEST(EulerAngles, BodyAngularVelocityMatchesFiniteDifferenceOfR) {
  // [omega]x = R^T R' (body frame), R' by central differences along the angle rates.
  std::mt19937 rng(2);
  const double eps = 1e-6;
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Vector3d a = random_vector(3, rng, 1.2);
    const Eigen::Vector3d rates = random_vector(3, rng, 2.0);
    const Eigen::Matrix3d Rdot =
        (rotation_matrix(a + eps * rates) - rotation_matrix(a - eps * rates)) / (2 * eps);
    const Eigen::Matrix3d W = rotation_matrix(a).transpose() * Rdot;
    const Eigen::Vector3d omega_fd(W(2, 1), W(0, 2), W(1, 0));
    EXPECT_LT((angular_velocity_matrix(a) * rates - omega_fd).norm(), 1e-8);
    const Eigen::Matrix3d Pdot_fd =
        (angular_velocity_matrix(a + eps * rates) - angular_velocity_matrix(a - eps * rates)) /
        (2 * eps);
    EXPECT_LT((angular_velocity_matrix_rate(a, rates) - Pdot_fd).norm(), 1e-8);
  }
}

class KinematicsOfRobot : public ::testing::TestWithParam<std::string> {
 protected:
  Robot robot() const { return GetParam() == "twisted" ? twisted() : load_robot(GetParam()); }
};

TEST_P(KinematicsOfRobot, LengthsAndPointsMatchIndependentGeometry) {
  const Robot r = robot();
  std::mt19937 rng(3);
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::VectorXd X = random_pose(r, rng);
    EXPECT_LT((r.cable_lengths(X) - testing::reference_lengths(r, X)).norm(), 1e-13);
    const auto points = r.cable_points(X);
    ASSERT_EQ(points.size(), r.description().cables.size());
    for (std::size_t k = 0; k < points.size(); ++k) {
      const auto& route = r.description().cables[k].route;
      ASSERT_EQ(points[k].cols(), static_cast<Eigen::Index>(route.size()));
      for (std::size_t i = 0; i < route.size(); ++i) {
        EXPECT_LT((points[k].col(i) - testing::reference_point(route[i], X)).norm(), 1e-14);
      }
    }
  }
}

TEST_P(KinematicsOfRobot, JacobianMatchesCentralDifferencesOfLengths) {
  const Robot r = robot();
  std::mt19937 rng(4);
  const double eps = 1e-6;
  const auto lengths = [&](const Eigen::VectorXd& x) { return testing::reference_lengths(r, x); };
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::VectorXd X = random_pose(r, rng);
    const Eigen::MatrixXd L = r.cable_jacobian(X);
    Eigen::MatrixXd fd(r.num_cables(), r.num_coordinates());
    for (int j = 0; j < r.num_coordinates(); ++j) {
      fd.col(j) = testing::central_difference(lengths, X, j, eps);
    }
    EXPECT_LT((L - fd).cwiseAbs().maxCoeff(), 1e-8) << "trial " << trial;
    EXPECT_GT(L.cwiseAbs().maxCoeff(), 0.1);  // not trivially zero
  }
}

TEST_P(KinematicsOfRobot, JacobianRateMatchesCentralDifferencesAlongVelocity) {
  // L'(X, X') = d/de L(X + e X') at e = 0.
  const Robot r = robot();
  std::mt19937 rng(5);
  const double eps = 1e-6;
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::VectorXd X = random_pose(r, rng);
    const Eigen::VectorXd Xd = random_vector(r.num_coordinates(), rng, 0.8);
    const Eigen::MatrixXd fd = testing::central_difference_along(
        [&](const Eigen::VectorXd& x) { return r.cable_jacobian(x); }, X, Xd, eps);
    const Eigen::MatrixXd Ldot = r.cable_jacobian_rate(X, Xd);
    EXPECT_LT((Ldot - fd).cwiseAbs().maxCoeff(), 1e-7) << "trial " << trial;
    EXPECT_GT(Ldot.cwiseAbs().maxCoeff(), 1e-2);
    // and L' X' is the second derivative of the lengths along the motion
    const Eigen::VectorXd l0 = testing::reference_lengths(r, X);
    const double h = 1e-4;
    const Eigen::VectorXd second = (testing::reference_lengths(r, X + h * Xd) - 2 * l0 +
                                    testing::reference_lengths(r, X - h * Xd)) /
                                   (h * h);
    EXPECT_LT((Ldot * Xd - second).cwiseAbs().maxCoeff(), 1e-5);
  }
}

TEST_P(KinematicsOfRobot, MotorSpeedsAreMinusCableRatesOverDrumRadius) {
  const Robot r = robot();
  std::mt19937 rng(6);
  const Eigen::VectorXd X = random_pose(r, rng);
  const Eigen::VectorXd Xd = random_vector(r.num_coordinates(), rng, 0.5);
  const double eps = 1e-6;
  const Eigen::VectorXd rate = testing::central_difference_along(
      [&](const Eigen::VectorXd& x) { return testing::reference_lengths(r, x); }, X, Xd, eps);
  const Eigen::VectorXd speeds = r.motor_speeds(X, Xd);
  for (int k = 0; k < r.num_cables(); ++k) {
    EXPECT_NEAR(speeds[k], -rate[k] / r.description().cables[k].motor.drum_radius, 1e-6);
  }
}

TEST_P(KinematicsOfRobot, KinematicMotorSpeedsMatchTheEvaluatedOnes) {
  // The waypoint-only speeds (the controller process's state check) against the central
  // difference of the independent lengths along X' and against -L X' / r of evaluate().
  const Robot r = robot();
  std::mt19937 rng(16);
  ModelEvaluation ws = r.make_workspace();
  Eigen::VectorXd speeds(r.num_cables());
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::VectorXd X = random_pose(r, rng);
    const Eigen::VectorXd Xd = random_vector(r.num_coordinates(), rng, 0.5);
    r.motor_speeds(X, Xd, ws, speeds);
    const Eigen::VectorXd rate = testing::central_difference_along(
        [&](const Eigen::VectorXd& x) { return testing::reference_lengths(r, x); }, X, Xd, 1e-6);
    for (int k = 0; k < r.num_cables(); ++k)
      EXPECT_NEAR(speeds[k], -rate[k] / r.description().cables[k].motor.drum_radius, 1e-6);
    EXPECT_LT((speeds - r.motor_speeds(X, Xd)).cwiseAbs().maxCoeff(),
              1e-12 * (1.0 + speeds.cwiseAbs().maxCoeff()));
  }
  EXPECT_THROW(r.motor_speeds(Eigen::VectorXd::Zero(1), Eigen::VectorXd::Zero(1), ws, speeds),
               std::invalid_argument);
}

TEST_P(KinematicsOfRobot, ReachBoxHoldsTheFrameAndTheHomePoseWithOneRobotSizeAround) {
  const Robot r = robot();
  Eigen::Vector3d lower, upper;
  r.reach_box(lower, upper);
  // Independently: the box of every waypoint at home and of the body origins.
  const Eigen::VectorXd X = r.home();
  Eigen::Vector3d lo = X.head<3>(), hi = X.head<3>();
  for (int b = 0; b < r.num_bodies(); ++b) {
    lo = lo.cwiseMin(X.segment<3>(6 * b));
    hi = hi.cwiseMax(X.segment<3>(6 * b));
  }
  for (const Cable& cable : r.description().cables)
    for (const Waypoint& w : cable.route) {
      const Eigen::Vector3d p = testing::reference_point(w, X);
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  const double size = (hi - lo).maxCoeff();
  EXPECT_GT(size, 0.1);
  EXPECT_LT((lower - (lo.array() - size).matrix()).norm(), 1e-14);
  EXPECT_LT((upper - (hi.array() + size).matrix()).norm(), 1e-14);
}

INSTANTIATE_TEST_SUITE_P(Robots, KinematicsOfRobot,
                         ::testing::Values("dual_stage", "single_stage", "twisted"));

TEST(Kinematics, DualStageHomeLengthsFromThePaperGeometry) {
  // q1 = |B2 - A1| at home, written out from the rings of docs/model.md.
  const Robot r = load_robot("dual_stage");
  const double d2r = M_PI / 180.0;
  const Eigen::Vector3d A1(0.68 * std::cos(90 * d2r), 0.68 * std::sin(90 * d2r), 0.0);
  const Eigen::Vector3d A2(0.68 * std::cos(210 * d2r), 0.68 * std::sin(210 * d2r), 0.0);
  const Eigen::Vector3d B2(0.05 * std::cos(150 * d2r), 0.05 * std::sin(150 * d2r), -0.20);
  const Eigen::Vector3d B1(0.05 * std::cos(90 * d2r), 0.05 * std::sin(90 * d2r), -0.20);
  const Eigen::Vector3d C1(0.098 * std::cos(150 * d2r), 0.098 * std::sin(150 * d2r), -0.45);
  const Eigen::VectorXd l = r.cable_lengths(r.home());
  EXPECT_NEAR(l[0], (B2 - A1).norm(), 1e-14);
  EXPECT_NEAR(l[7], (C1 - A2).norm() + (B1 - C1).norm(), 1e-14);  // v2w6: A2 - C1 - B1
}

TEST(Kinematics, RejectsBadArguments) {
  const Robot r = load_robot("dual_stage");
  try {
    r.cable_jacobian(Eigen::VectorXd::Zero(11));
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "cable_jacobian fails: X has size 11, expected 12");
  }
  Eigen::VectorXd X = r.home();
  X[3] = std::nan("");
  try {
    r.cable_lengths(X);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "cable_lengths fails: X[3] is not finite (nan)");
  }
  EXPECT_THROW(r.cable_jacobian_rate(r.home(), Eigen::VectorXd::Zero(6)), std::invalid_argument);
  ModelEvaluation wrong = load_robot("single_stage").make_workspace();
  EXPECT_THROW(r.evaluate(r.home(), Eigen::VectorXd::Zero(12), 0.0, wrong), std::invalid_argument);
  ModelEvaluation ws = r.make_workspace();
  EXPECT_THROW(r.evaluate(r.home(), Eigen::VectorXd::Zero(12), -1.0, ws), std::invalid_argument);
}

TEST(Kinematics, ZeroLengthSegmentIsReported) {
  // Put C so that its point C1 coincides with B's point B1... simplest: single body robot
  // whose body point sits exactly on a ground anchor.
  const Robot r = load_robot("single_stage");
  Eigen::VectorXd X = r.home();
  const Eigen::Vector3d A1(0.0, 0.68, 0.0);
  const Eigen::Vector3d C1(0.098 * std::cos(150 * M_PI / 180), 0.098 * std::sin(150 * M_PI / 180),
                           0);
  X.head<3>() = A1 - C1;
  ModelEvaluation ws = r.make_workspace();
  try {
    r.evaluate(X, Eigen::VectorXd::Zero(6), 0.0, ws);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cable 'v1' (A1 -> C1) has zero length"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace cablerobot
