// The pose from the motor encoders (cablerobot/model/encoder_estimate.hpp): with the lengths
// a rigid cable gives, the rigid estimate recovers the pose and the velocities; with stretched
// cables (l = l0 (1 + T / EA), l0 from the encoders) the compensated estimate recovers them
// and the rigid one is off by the stretch, L dX = -e to first order.
#include "cablerobot/model/encoder_estimate.hpp"

#include <gtest/gtest.h>

#include <random>

#include "model/model_test_helpers.hpp"

namespace cablerobot {
namespace {

TEST(EncoderEstimator, RecoversPoseAndVelocityOfRigidAndStretchedCables) {
  const Robot robot = load_robot("dual_stage");
  const int n = robot.num_coordinates(), m = robot.num_cables();
  std::mt19937 rng(5);
  const Eigen::VectorXd r = robot.drum_radii();
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::VectorXd X = testing::random_pose(robot, rng, 0.03, 0.15);
    const Eigen::VectorXd Xd = testing::random_vector(n, rng, 0.2);
    const Eigen::VectorXd l = robot.cable_lengths(X);
    const Eigen::MatrixXd L = robot.cable_jacobian(X);
    const Eigen::VectorXd guess = X + testing::random_vector(n, rng, 0.003);
    // Rigid: the encoders read beta = (l0ref - l) / r and beta' = -L X' / r.
    const Eigen::VectorXd l0ref = l + testing::random_vector(m, rng, 0.05).cwiseAbs();
    const Eigen::VectorXd beta = (l0ref - l).cwiseQuotient(r);
    const Eigen::VectorXd beta_dot = -(L * Xd).cwiseQuotient(r);
    const Eigen::VectorXd T = Eigen::VectorXd::Constant(m, 20.0);
    EncoderEstimator rigid(robot, l0ref);
    Eigen::VectorXd x(2 * n);
    rigid.estimate(beta, beta_dot, T, T, guess, x);  // T is ignored by the rigid estimate
    EXPECT_LT((x.head(n) - X).cwiseAbs().maxCoeff(), 1e-9) << trial;
    EXPECT_LT((x.tail(n) - Xd).cwiseAbs().maxCoeff(), 1e-8) << trial;
    EXPECT_LE(rigid.last_residual(), 1e-12);
    // Stretched by T: the unstretched length l0 = l / (1 + T / EA) is what the drum unwound.
    const Eigen::VectorXd ea = Eigen::VectorXd::Constant(m, 3e4);
    const Eigen::VectorXd l0 = l.array() / (1.0 + T.array() / ea.array());
    const Eigen::VectorXd beta_s = (l0ref - l0).cwiseQuotient(r);
    // l' = l0' (1 + T / EA) at constant T.
    const Eigen::VectorXd beta_dot_s = beta_dot.array() / (1.0 + T.array() / ea.array());
    EncoderEstimator compensated(robot, l0ref, ea);
    compensated.estimate(beta_s, beta_dot_s, T, Eigen::VectorXd::Zero(m), guess, x);
    EXPECT_LT((x.head(n) - X).cwiseAbs().maxCoeff(), 1e-9) << trial;
    EXPECT_LT((x.tail(n) - Xd).cwiseAbs().maxCoeff(), 1e-8) << trial;
    // Changing tensions: l' = L X' = l0' (1 + T / EA) + l0 T' / EA gives the drums' rate.
    const Eigen::VectorXd Tdot = testing::random_vector(m, rng, 50.0);
    const Eigen::VectorXd l0dot = ((L * Xd).array() - l0.array() * Tdot.array() / ea.array()) /
                                  (1.0 + T.array() / ea.array());
    const Eigen::VectorXd beta_dot_t = -l0dot.cwiseQuotient(r);
    compensated.estimate(beta_s, beta_dot_t, T, Tdot, guess, x);
    EXPECT_LT((x.tail(n) - Xd).cwiseAbs().maxCoeff(), 1e-8) << trial;
    compensated.estimate(beta_s, beta_dot_t, T, Eigen::VectorXd::Zero(m), guess, x);
    EXPECT_GT((x.tail(n) - Xd).cwiseAbs().maxCoeff(), 1e-5) << trial;  // the rate term matters
    rigid.estimate(beta_s, beta_dot_s, T, T, guess, x);
    // The rigid estimate: l(X + dX) = l0, so L dX = l0 - l = -e to first order in e.
    const Eigen::VectorXd e = l - l0;
    const Eigen::VectorXd dX = L.colPivHouseholderQr().solve(-e);
    EXPECT_LT((x.head(n) - X - dX).norm(), 0.05 * dX.norm()) << trial;
    EXPECT_GT(dX.norm(), 1e-4);
  }
}

TEST(EncoderEstimator, RefusesBadCalibration) {
  const Robot robot = load_robot("dual_stage");
  const int m = robot.num_cables();
  EXPECT_THROW(EncoderEstimator(robot, Eigen::VectorXd::Ones(m - 1)), std::invalid_argument);
  EXPECT_THROW(EncoderEstimator(robot, -Eigen::VectorXd::Ones(m)), std::invalid_argument);
  EXPECT_THROW(EncoderEstimator(robot, Eigen::VectorXd::Ones(m), Eigen::VectorXd::Zero(m)),
               std::invalid_argument);
}

}  // namespace
}  // namespace cablerobot
