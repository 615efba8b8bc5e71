// Controllers against independent computations: the state-dependent factorisation reproduces
// the model's dynamics exactly, the feedforward is the model's inverse dynamics, the SDRE/LQR
// gains solve the CARE, computed torque imposes its error dynamics, bad settings are refused.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>

#include "cablerobot/control/baseline_controllers.hpp"
#include "cablerobot/control/sdre.hpp"
#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/solvers/care.hpp"
#include "cablerobot/trajectory/trajectory.hpp"

namespace cablerobot {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// A state near home with some velocity, reproducible.
VectorXd state_near_home(const Robot& robot, unsigned seed, double spread = 0.02) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int n = robot.num_coordinates();
  VectorXd x(2 * n);
  for (int i = 0; i < n; ++i) {
    x(i) = robot.home()(i) + spread * u(rng);
    x(n + i) = 0.1 * u(rng);
  }
  return x;
}

// x' = f(x, tau) from the model's forward dynamics.
VectorXd dynamics(const Robot& robot, const VectorXd& x, const VectorXd& tau, double payload) {
  const int n = robot.num_coordinates();
  VectorXd f(2 * n);
  f << x.tail(n), robot.forward_dynamics(x.head(n), x.tail(n), tau, payload);
  return f;
}

class Controllers : public ::testing::TestWithParam<std::string> {};

TEST_P(Controllers, StateDependentFactorisationReproducesTheDynamics) {
  const Robot robot = load_robot(GetParam());
  const int m = robot.num_cables();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  for (unsigned seed = 0; seed < 10; ++seed) {
    const VectorXd x = state_near_home(robot, seed);
    VectorXd tau(m);
    for (int k = 0; k < m; ++k) tau(k) = u(rng);
    const auto [A, B] = sdre_matrices(robot, x, 0.5);
    // A(x) x + B(x) tau = f(x, tau): h = C X', D = G X and the motor terms are all in.
    const VectorXd f = dynamics(robot, x, tau, 0.5);
    EXPECT_LT((A * x + B * tau - f).norm(), 1e-10 * (1.0 + f.norm())) << "seed " << seed;
  }
}

TEST_P(Controllers, InputMatrixUsesThePositiveMotorInertia) {
  // B = [0; -Mt^-1 L^T diag(1/r)] with Mt = M + L^T diag(j/r^2) L, built here from the model's
  // separate pieces (the paper's Eq. 26 prints this motor term with a minus sign: a typo).
  const Robot robot = load_robot(GetParam());
  const int n = robot.num_coordinates(), m = robot.num_cables();
  const VectorXd x = state_near_home(robot, 3);
  const MatrixXd M = robot.mass_matrix(x.head(n), 0.5);
  const MatrixXd L = robot.cable_jacobian(x.head(n));
  VectorXd j_over_r2(m), inv_r(m);
  for (int k = 0; k < m; ++k) {
    const Motor& motor = robot.description().cables[k].motor;
    j_over_r2(k) = motor.rotor_inertia / (motor.drum_radius * motor.drum_radius);
    inv_r(k) = 1.0 / motor.drum_radius;
  }
  const MatrixXd Mt = M + L.transpose() * j_over_r2.asDiagonal() * L;
  const MatrixXd expected = -Mt.llt().solve(L.transpose() * inv_r.asDiagonal());
  const auto [A, B] = sdre_matrices(robot, x, 0.5);
  EXPECT_LT((B.topRows(n)).norm(), 1e-300);
  EXPECT_LT((B.bottomRows(n) - expected).norm(), 1e-10 * expected.norm());
  EXPECT_EQ((A.topRightCorner(n, n) - MatrixXd::Identity(n, n)).norm(), 0.0);
}

TEST_P(Controllers, GainsSolveTheCareAndStabiliseTheLinearModel) {
  const Robot robot = load_robot(GetParam());
  const int n = robot.num_coordinates(), m = robot.num_cables();
  const MatrixXd Q = 100.0 * MatrixXd::Identity(2 * n, 2 * n);
  const MatrixXd R = 0.1 * MatrixXd::Identity(m, m);
  SdreController sdre(robot, 0.5, Q, R);
  const VectorXd x = state_near_home(robot, 11);
  sdre.update_gain(0.0, x);
  const auto [A, B] = sdre_matrices(robot, x, 0.5);
  const MatrixXd P = solve_care(A, B, Q, R);  // cold Schur solve, independent
  const MatrixXd K = R.llt().solve(B.transpose() * P);
  EXPECT_LT((sdre.gain() - K).norm(), 1e-7 * K.norm());
  const Eigen::VectorXcd poles = (A - B * K).eigenvalues();
  EXPECT_LT(poles.real().maxCoeff(), 0.0);
  EXPECT_EQ(sdre.diagnostics().gain_updates, 1);

  // LQR: the gain of the home pose, computed once; update_gain does not change it.
  LqrController lqr(robot, 0.5, Q, R);
  VectorXd home_state = VectorXd::Zero(2 * n);
  home_state.head(n) = robot.home();
  sdre.update_gain(0.0, home_state);
  EXPECT_LT((lqr.gain() - sdre.gain()).norm(), 1e-8 * sdre.gain().norm());
  const MatrixXd before = lqr.gain();
  lqr.update_gain(1.0, x);
  EXPECT_EQ((lqr.gain() - before).norm(), 0.0);
  EXPECT_FALSE(lqr.has_state_dependent_gain());
  EXPECT_TRUE(sdre.has_state_dependent_gain());
}

TEST_P(Controllers, FeedforwardIsTheModelsInverseDynamicsAndFeedbackIsLinear) {
  const Robot robot = load_robot(GetParam());
  const int n = robot.num_coordinates(), m = robot.num_cables();
  const TrajectoryPtr path = make_paper_path(robot, PaperPathSettings{});
  DesiredMotion d(n);
  d.t = 3.7;
  path->evaluate(d.t, d.X, d.Xd, d.Xdd);
  const double model_payload = 0.25;
  const InverseDynamicsResult id = robot.inverse_dynamics(d.X, d.Xd, d.Xdd, model_payload);

  OpenLoopController open_loop(robot, model_payload);
  VectorXd tau(m), x(2 * n);
  x << d.X, d.Xd;
  x(2) += 1e-3;  // the open loop ignores the state
  open_loop.torques(d, x, tau);
  EXPECT_LT((tau - id.torques).norm(), 1e-12 * id.torques.norm());
  EXPECT_FALSE(open_loop.has_feedback());

  SdreController sdre(robot, model_payload, 100.0 * MatrixXd::Identity(2 * n, 2 * n),
                      0.1 * MatrixXd::Identity(m, m));
  sdre.update_gain(d.t, x);
  VectorXd error(2 * n);
  error << x.head(n) - d.X, x.tail(n) - d.Xd;
  sdre.torques(d, x, tau);
  EXPECT_LT((tau - (id.torques - sdre.gain() * error)).norm(), 1e-10 * id.torques.norm());
  // On the path itself the feedback vanishes.
  VectorXd on_path(2 * n);
  on_path << d.X, d.Xd;
  sdre.torques(d, on_path, tau);
  EXPECT_LT((tau - id.torques).norm(), 1e-12 * id.torques.norm());
}

TEST_P(Controllers, ComputedTorqueImposesItsErrorDynamicsWithAnExactModel) {
  const Robot robot = load_robot(GetParam());
  const int n = robot.num_coordinates(), m = robot.num_cables();
  const TrajectoryPtr path = make_paper_path(robot, PaperPathSettings{});
  DesiredMotion d(n);
  d.t = 6.1;
  path->evaluate(d.t, d.X, d.Xd, d.Xdd);
  const VectorXd kp = VectorXd::LinSpaced(n, 100.0, 900.0);
  const VectorXd kd = VectorXd::LinSpaced(n, 20.0, 60.0);
  ComputedTorqueController ct(robot, 0.5, kp, kd);
  VectorXd x = state_near_home(robot, 5, 0.005);
  x.head(n) += d.X - robot.home();
  VectorXd tau(m);
  ct.torques(d, x, tau);
  // The plant with the same payload accelerates exactly as commanded.
  const VectorXd Xdd = robot.forward_dynamics(x.head(n), x.tail(n), tau, 0.5);
  const VectorXd commanded =
      d.Xdd + kd.cwiseProduct(d.Xd - x.tail(n)) + kp.cwiseProduct(d.X - x.head(n));
  EXPECT_LT((Xdd - commanded).norm(), 1e-9 * (1.0 + commanded.norm()));
}

INSTANTIATE_TEST_SUITE_P(BuiltinRobots, Controllers,
                         ::testing::Values(std::string("dual_stage"), std::string("single_stage")));

TEST(Sdre, LinearisedClosedLoopAtHomeIsStiffAsDesignSays) {
  // With Q = 100 I, R = 0.1 I the closed loop at home has poles near
  // -1.6e4 rad/s (why CVODE integrates it and a 1 kHz zero-order hold is unstable).
  const Robot robot = load_robot("dual_stage");
  const int n = robot.num_coordinates(), m = robot.num_cables();
  VectorXd home = VectorXd::Zero(2 * n);
  home.head(n) = robot.home();
  const auto [A, B] = sdre_matrices(robot, home, 0.5);
  const MatrixXd Q = 100.0 * MatrixXd::Identity(2 * n, 2 * n);
  const MatrixXd R = 0.1 * MatrixXd::Identity(m, m);
  const MatrixXd K = R.llt().solve(B.transpose() * solve_care(A, B, Q, R));
  const Eigen::VectorXcd poles = (A - B * K).eigenvalues();
  EXPECT_GT(-poles.real().minCoeff(), 1.0e4);
  EXPECT_LT(-poles.real().minCoeff(), 2.5e4);
}

TEST(Sdre, GravityFactorIsLeftOutNearZeroHeightAndCounted) {
  const Robot robot = load_robot("dual_stage");
  const int n = robot.num_coordinates(), m = robot.num_cables();
  ModelEvaluation ws = robot.make_workspace();
  MatrixXd A(2 * n, 2 * n), B(2 * n, m);
  VectorXd X = robot.home(), V = VectorXd::Zero(n);
  robot.evaluate(X, V, 0.0, ws);
  EXPECT_EQ(sdre_matrices(robot, ws, 0.01, A, B), 0);
  // The z columns of the lower-left block are -Mt^-1 G e_z with G_zz = D_z / z.
  VectorXd g = VectorXd::Zero(n);
  g(2) = ws.D(2) / X(2);
  g(8) = ws.D(8) / X(8);
  EXPECT_LT((A.bottomLeftCorner(n, n) + ws.Mt.llt().solve(MatrixXd(g.asDiagonal()))).norm(),
            1e-12 * A.bottomLeftCorner(n, n).norm());
  // B at z = -5 mm: its factor is left out (and counted); C's is still there.
  X(2) = -0.005;
  robot.evaluate(X, V, 0.0, ws);
  EXPECT_EQ(sdre_matrices(robot, ws, 0.01, A, B), 1);
  g.setZero();
  g(8) = ws.D(8) / X(8);
  EXPECT_LT((A.bottomLeftCorner(n, n) + ws.Mt.llt().solve(MatrixXd(g.asDiagonal()))).norm(),
            1e-12 * A.bottomLeftCorner(n, n).norm());
  SdreController sdre(robot, 0.0, 100.0 * MatrixXd::Identity(2 * n, 2 * n),
                      0.1 * MatrixXd::Identity(m, m));
  VectorXd x(2 * n);
  x << X, V;
  try {
    sdre.update_gain(0.0, x);
    EXPECT_EQ(sdre.diagnostics().gravity_terms_dropped, 1);
  } catch (const ControlError&) {
    // Not stabilisable at such a pose is a legitimate outcome; only the count is checked.
  }
}

TEST(Sdre, RejectsBadWeightsAndSettings) {
  const Robot robot = load_robot("dual_stage");
  const int s = 24, m = 12;
  const MatrixXd Q = 100.0 * MatrixXd::Identity(s, s), R = 0.1 * MatrixXd::Identity(m, m);
  EXPECT_THROW(SdreController(robot, 0.0, MatrixXd::Identity(12, 12), R), std::invalid_argument);
  EXPECT_THROW(SdreController(robot, 0.0, Q, MatrixXd::Identity(3, 3)), std::invalid_argument);
  MatrixXd asymmetric = Q;
  asymmetric(0, 1) = 1.0;
  EXPECT_THROW(SdreController(robot, 0.0, asymmetric, R), std::invalid_argument);
  EXPECT_THROW(SdreController(robot, 0.0, -Q, R), std::invalid_argument);
  EXPECT_THROW(SdreController(robot, 0.0, Q, MatrixXd::Zero(m, m)), std::invalid_argument);
  MatrixXd nan_q = Q;
  nan_q(3, 3) = std::nan("");
  EXPECT_THROW(SdreController(robot, 0.0, nan_q, R), std::invalid_argument);
  EXPECT_THROW(SdreController(robot, -1.0, Q, R), std::invalid_argument);
  EXPECT_THROW(OpenLoopController(robot, std::nan("")), std::invalid_argument);
  EXPECT_THROW(ComputedTorqueController(robot, 0.0, VectorXd::Ones(3), VectorXd::Ones(12)),
               std::invalid_argument);
  EXPECT_THROW(ComputedTorqueController(robot, 0.0, -VectorXd::Ones(12), VectorXd::Ones(12)),
               std::invalid_argument);
  EXPECT_THROW(parse_controller_type("pid"), std::invalid_argument);
  EXPECT_THROW(sdre_matrices(robot, VectorXd::Zero(5), 0.0), std::invalid_argument);
}

TEST(Controllers, FactoryAppliesTheDefaults) {
  const Robot robot = load_robot("dual_stage");
  ControllerSettings settings;
  for (ControllerType type : {ControllerType::kSdre, ControllerType::kLqr,
                              ControllerType::kOpenLoop, ControllerType::kComputedTorque}) {
    settings.type = type;
    const auto controller = make_controller(robot, settings);
    EXPECT_EQ(controller->name(), to_string(type));
    EXPECT_EQ(parse_controller_type(controller->name()), type);
  }
  settings.type = ControllerType::kSdre;
  const auto sdre = make_controller(robot, settings);
  const auto* riccati = dynamic_cast<const RiccatiFeedbackController*>(sdre.get());
  ASSERT_NE(riccati, nullptr);
  EXPECT_EQ((riccati->state_weight() - 100.0 * MatrixXd::Identity(24, 24)).norm(), 0.0);
  EXPECT_EQ((riccati->input_weight() - 0.1 * MatrixXd::Identity(12, 12)).norm(), 0.0);
  settings.type = ControllerType::kComputedTorque;
  const auto ct = make_controller(robot, settings);
  const auto* computed = dynamic_cast<const ComputedTorqueController*>(ct.get());
  ASSERT_NE(computed, nullptr);
  EXPECT_EQ(computed->kp(), VectorXd::Constant(12, 2500.0));
  EXPECT_EQ(computed->kd(), VectorXd::Constant(12, 100.0));
}

}  // namespace
}  // namespace cablerobot
