// Dynamics: cable forces by virtual work against an independent sum of point forces, the
// mass matrix against kinetic energy, h against Lagrange's equations by finite differences,
// energy and momentum of a free spinning body, forward(inverse(X'')) = X'', static tensions.
#include <gtest/gtest.h>

#include <Eigen/SVD>
#include <cmath>

#include "cablerobot/model/euler_angles.hpp"
#include "model/model_test_helpers.hpp"

namespace cablerobot {
namespace {

using testing::random_pose;
using testing::random_vector;

Robot twisted() { return Robot(parse_robot_toml(testing::kTwistedRobotToml, "twisted")); }
Robot by_name(const std::string& name) {
  if (name == "twisted") return twisted();
  if (name == "twisted_offset") {
    return Robot(parse_robot_toml(testing::twisted_offset_robot_toml(), "twisted_offset"));
  }
  if (name == "eight_offset") {
    return Robot(parse_robot_toml(testing::eight_offset_robot_toml(), "eight_offset"));
  }
  return load_robot(name);
}

// Generalised force of the cable tensions, summed waypoint by waypoint: at a body waypoint
// the cable pulls along the unit vectors to its neighbours; forces and world-frame moments
// (R r) x F about the body origin, mapped to Euler-angle coordinates by P^T R^T.
Eigen::VectorXd reference_cable_force(const Robot& robot, const Eigen::VectorXd& X,
                                      const Eigen::VectorXd& T) {
  const int nb = robot.num_bodies();
  Eigen::MatrixXd force = Eigen::MatrixXd::Zero(3, nb), moment = Eigen::MatrixXd::Zero(3, nb);
  const auto& cables = robot.description().cables;
  for (std::size_t k = 0; k < cables.size(); ++k) {
    const auto& route = cables[k].route;
    for (std::size_t i = 0; i < route.size(); ++i) {
      if (route[i].body == kGround) continue;
      const Eigen::Vector3d x = testing::reference_point(route[i], X);
      Eigen::Vector3d F = Eigen::Vector3d::Zero();
      if (i > 0) F += (testing::reference_point(route[i - 1], X) - x).normalized();
      if (i + 1 < route.size()) F += (testing::reference_point(route[i + 1], X) - x).normalized();
      F *= T[k];
      const int b = route[i].body;
      const Eigen::Vector3d arm =
          testing::reference_rotation(X.segment<3>(6 * b + 3)) * route[i].position;
      force.col(b) += F;
      moment.col(b) += arm.cross(F);
    }
  }
  Eigen::VectorXd Q(6 * nb);
  for (int b = 0; b < nb; ++b) {
    const Eigen::Vector3d a = X.segment<3>(6 * b + 3);
    Q.segment<3>(6 * b) = force.col(b);
    Q.segment<3>(6 * b + 3) = angular_velocity_matrix(a).transpose() *
                              testing::reference_rotation(a).transpose() * moment.col(b);
  }
  return Q;
}

class DynamicsOfRobot : public ::testing::TestWithParam<std::string> {};

TEST_P(DynamicsOfRobot, CableForceByVirtualWorkEqualsSumOfPointForces) {
  const Robot r = by_name(GetParam());
  std::mt19937 rng(11);
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::VectorXd X = random_pose(r, rng);
    const Eigen::VectorXd T = 1.0 + 5.0 * random_vector(r.num_cables(), rng).array().abs();
    const Eigen::VectorXd Q = -r.cable_jacobian(X).transpose() * T;
    const Eigen::VectorXd ref = reference_cable_force(r, X, T);
    EXPECT_LT((Q - ref).cwiseAbs().maxCoeff(), 1e-12 * (1 + ref.cwiseAbs().maxCoeff()));
  }
}

TEST_P(DynamicsOfRobot, MassMatrixGivesKineticEnergy) {
  // 1/2 X'^T M X' = sum over bodies and the payload of 1/2 m |v_c|^2 + 1/2 w^T I_c w, with
  // the velocity v_c = p' + R (w x c) of each centre of mass c and w from R^T R' by differences.
  const Robot r = by_name(GetParam());
  std::mt19937 rng(12);
  const double payload = 0.7;
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::VectorXd X = random_pose(r, rng);
    const Eigen::VectorXd Xd = random_vector(r.num_coordinates(), rng);
    double energy = 0.0;
    for (int b = 0; b < r.num_bodies(); ++b) {
      const Body& body = r.description().bodies[b];
      const Eigen::Vector3d a = X.segment<3>(6 * b + 3), rates = Xd.segment<3>(6 * b + 3);
      const double eps = 1e-6;
      const Eigen::Matrix3d Rb = testing::reference_rotation(a);
      const Eigen::Matrix3d W = Rb.transpose() *
                                (testing::reference_rotation(a + eps * rates) -
                                 testing::reference_rotation(a - eps * rates)) /
                                (2 * eps);
      const Eigen::Vector3d w(W(2, 1), W(0, 2), W(1, 0));
      const Eigen::Vector3d p_dot = Xd.segment<3>(6 * b);
      const Eigen::Vector3d v_body = p_dot + Rb * w.cross(body.com);
      energy += 0.5 * body.mass * v_body.squaredNorm() + 0.5 * w.dot(body.inertia * w);
      if (b == r.description().payload.body) {
        const Eigen::Vector3d v_payload = p_dot + Rb * w.cross(r.description().payload.position);
        energy += 0.5 * payload * v_payload.squaredNorm() +
                  0.5 * payload * w.dot(r.description().payload.inertia_per_kg * w);
      }
    }
    const Eigen::MatrixXd M = r.mass_matrix(X, payload);
    EXPECT_NEAR(0.5 * Xd.dot(M * Xd), energy, 1e-8 * energy);
    EXPECT_LT((M - M.transpose()).norm(), 1e-15 * M.norm());
  }
}

TEST_P(DynamicsOfRobot, CoriolisTermSatisfiesLagrangesEquations) {
  // With kinetic energy K(X, X') = 1/2 X'^T M(X) X', Lagrange's equations give
  // h = M'(X, X') X' - dK/dX, both by central differences.
  const Robot r = by_name(GetParam());
  std::mt19937 rng(13);
  const int n = r.num_coordinates();
  const double eps = 1e-6;
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::VectorXd X = random_pose(r, rng);
    const Eigen::VectorXd Xd = random_vector(n, rng, 2.0);
    const Eigen::MatrixXd Mdot = testing::central_difference_along(
        [&](const Eigen::VectorXd& x) { return r.mass_matrix(x); }, X, Xd, eps);
    Eigen::VectorXd dK(n);
    for (int j = 0; j < n; ++j) {
      Eigen::VectorXd xp = X, xm = X;
      xp[j] += eps;
      xm[j] -= eps;
      dK[j] = 0.5 * Xd.dot((r.mass_matrix(xp) - r.mass_matrix(xm)) * Xd) / (2 * eps);
    }
    const Eigen::VectorXd h_ref = Mdot * Xd - dK;
    ModelEvaluation ev = r.make_workspace();
    r.evaluate(X, Xd, 0.0, ev);
    EXPECT_LT((ev.h - h_ref).cwiseAbs().maxCoeff(), 1e-7 * (1 + h_ref.cwiseAbs().maxCoeff()));
    EXPECT_GT(ev.h.cwiseAbs().maxCoeff(), 1e-5);
    // The SDRE factorisation h = C X', C block diagonal with zero translational part.
    EXPECT_LT((ev.coriolis * Xd - ev.h).cwiseAbs().maxCoeff(), 1e-14 * (1 + ev.h.norm()));
    // (Zero translational rows when the centre of mass is at the body origin.)
    for (int b = 0; b < r.num_bodies(); ++b) {
      if (r.description().bodies[b].com.squaredNorm() > 0.0) continue;
      if (b == r.description().payload.body && r.description().payload.position.squaredNorm() > 0.0)
        continue;
      EXPECT_EQ(ev.coriolis.middleRows<3>(6 * b).cwiseAbs().maxCoeff(), 0.0);
      EXPECT_EQ(ev.h.segment<3>(6 * b).cwiseAbs().maxCoeff(), 0.0);
    }
  }
}

TEST_P(DynamicsOfRobot, ForwardOfInverseDynamicsIsIdentity) {
  const Robot r = by_name(GetParam());
  if (r.num_cables() < r.num_coordinates()) GTEST_SKIP() << "under-actuated";
  std::mt19937 rng(14);
  const int n = r.num_coordinates();
  for (double payload : {0.0, 2.5}) {
    for (int trial = 0; trial < 10; ++trial) {
      const Eigen::VectorXd X = random_pose(r, rng, 0.02, 0.1);
      const Eigen::VectorXd Xd = random_vector(n, rng, 0.5);
      const Eigen::VectorXd Xdd = random_vector(n, rng, 2.0);
      const InverseDynamicsResult id = r.inverse_dynamics(X, Xd, Xdd, payload);
      EXPECT_LT((r.forward_dynamics(X, Xd, id.torques, payload) - Xdd).cwiseAbs().maxCoeff(), 1e-9);
      EXPECT_LT(
          (r.forward_dynamics_tensions(X, Xd, id.tensions, payload) - Xdd).cwiseAbs().maxCoeff(),
          1e-9);
      // The motor equation recovers the same tensions from the torques.
      EXPECT_LT(
          (r.tensions_from_torques(X, Xd, Xdd, id.torques) - id.tensions).cwiseAbs().maxCoeff(),
          1e-9 * (1 + id.tensions.cwiseAbs().maxCoeff()));
    }
  }
}

TEST_P(DynamicsOfRobot, MotorAugmentedEquationAgreesWithRigidBodiesAndMotors) {
  // Forward dynamics from torques, then T from the motor equation j beta'' + c beta' = tau - r T
  // (beta from l = l0 - r beta): the rigid bodies must then satisfy M X'' + h + D = -L^T T.
  const Robot r = by_name(GetParam());
  std::mt19937 rng(15);
  const int n = r.num_coordinates();
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::VectorXd X = random_pose(r, rng);
    const Eigen::VectorXd Xd = random_vector(n, rng, 0.5);
    const Eigen::VectorXd tau = 0.05 * random_vector(r.num_cables(), rng);
    const double payload = 1.0;
    const Eigen::VectorXd Xdd = r.forward_dynamics(X, Xd, tau, payload);
    ModelEvaluation ev = r.make_workspace();
    r.evaluate(X, Xd, payload, ev);
    Eigen::VectorXd T(r.num_cables());
    for (int k = 0; k < r.num_cables(); ++k) {
      const Motor& mo = r.description().cables[k].motor;
      const double beta_d = -ev.L.row(k).dot(Xd) / mo.drum_radius;
      const double beta_dd = -(ev.L.row(k).dot(Xdd) + ev.Ldot.row(k).dot(Xd)) / mo.drum_radius;
      T[k] = (tau[k] - mo.rotor_inertia * beta_dd - mo.damping * beta_d) / mo.drum_radius;
    }
    const Eigen::VectorXd residual = ev.M * Xdd + ev.h + ev.D + ev.L.transpose() * T;
    EXPECT_LT(residual.cwiseAbs().maxCoeff(), 1e-10 * (1 + (ev.M * Xdd).cwiseAbs().maxCoeff()));
    // Mt is positive definite (the sign of the motor term, docs/model.md).
    EXPECT_EQ(ev.Mt_llt.info(), Eigen::Success);
    EXPECT_GT((ev.Mt - ev.M).trace(), 0.0);
  }
}

TEST_P(DynamicsOfRobot, GravityTermIsTheGradientOfThePotential) {
  // D = dV/dX with V = -g . (sum of mass times world centre of mass), bodies and payload.
  const Robot r = by_name(GetParam());
  std::mt19937 rng(18);
  const int n = r.num_coordinates();
  const double payload = 1.3, eps = 1e-6;
  const auto& d = r.description();
  auto potential = [&](const Eigen::VectorXd& X) {
    double V = 0.0;
    for (int b = 0; b < r.num_bodies(); ++b) {
      const Eigen::Matrix3d Rb = testing::reference_rotation(X.segment<3>(6 * b + 3));
      V -= d.bodies[b].mass * d.gravity.dot(X.segment<3>(6 * b) + Rb * d.bodies[b].com);
      if (b == d.payload.body) {
        V -= payload * d.gravity.dot(X.segment<3>(6 * b) + Rb * d.payload.position);
      }
    }
    return V;
  };
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::VectorXd X = random_pose(r, rng);
    Eigen::VectorXd grad(n);
    for (int j = 0; j < n; ++j) grad[j] = testing::central_difference(potential, X, j, eps);
    ModelEvaluation ev = r.make_workspace();
    r.evaluate(X, Eigen::VectorXd::Zero(n), payload, ev);
    EXPECT_LT((ev.D - grad).cwiseAbs().maxCoeff(), 1e-7 * (1 + grad.cwiseAbs().maxCoeff()));
  }
}

TEST_P(DynamicsOfRobot, FreeFallUnderGravityConservesEnergy) {
  // No cables: M X'' + h + D = 0 from a tumbling start; RK4 for 0.3 s, E = K + V conserved.
  // With the centre of mass away from the origin this checks M, h and D together.
  const Robot r = by_name(GetParam());
  const int n = r.num_coordinates();
  std::mt19937 rng(19);
  const double payload = 0.4;
  const auto& d = r.description();
  ModelEvaluation ev = r.make_workspace();
  const Eigen::VectorXd zero_T = Eigen::VectorXd::Zero(r.num_cables());
  auto accel = [&](const Eigen::VectorXd& X, const Eigen::VectorXd& Xd) {
    r.evaluate(X, Xd, payload, ev);
    Eigen::VectorXd Xdd(n);
    r.forward_dynamics_tensions(ev, zero_T, Xdd);
    return Xdd;
  };
  auto energy = [&](const Eigen::VectorXd& X, const Eigen::VectorXd& Xd) {
    r.evaluate(X, Xd, payload, ev);
    double V = 0.0;
    for (int b = 0; b < r.num_bodies(); ++b) {
      const Eigen::Matrix3d Rb = testing::reference_rotation(X.segment<3>(6 * b + 3));
      V -= d.bodies[b].mass * d.gravity.dot(X.segment<3>(6 * b) + Rb * d.bodies[b].com);
      if (b == d.payload.body)
        V -= payload * d.gravity.dot(X.segment<3>(6 * b) + Rb * d.payload.position);
    }
    return 0.5 * Xd.dot(ev.M * Xd) + V;
  };
  Eigen::VectorXd X = r.home(), Xd = random_vector(n, rng, 1.0);
  for (int b = 0; b < r.num_bodies(); ++b) X[6 * b + 4] = 0.2;  // away from gimbal lock
  const double E0 = energy(X, Xd);
  const double dt = 1e-4;
  double scale = 0.0;
  for (int step = 0; step < 3000; ++step) {
    const Eigen::VectorXd a1 = accel(X, Xd);
    const Eigen::VectorXd v2 = Xd + 0.5 * dt * a1, x2 = X + 0.5 * dt * Xd;
    const Eigen::VectorXd a2 = accel(x2, v2);
    const Eigen::VectorXd v3 = Xd + 0.5 * dt * a2, x3 = X + 0.5 * dt * v2;
    const Eigen::VectorXd a3 = accel(x3, v3);
    const Eigen::VectorXd v4 = Xd + dt * a3, x4 = X + dt * v3;
    const Eigen::VectorXd a4 = accel(x4, v4);
    X += dt / 6 * (Xd + 2 * v2 + 2 * v3 + v4);
    Xd += dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4);
    scale = std::max(scale, 0.5 * Xd.dot(ev.M * Xd));
    bool near_lock = false;
    for (int b = 0; b < r.num_bodies(); ++b) near_lock |= std::abs(std::cos(X[6 * b + 4])) < 0.2;
    if (near_lock) break;  // Euler-angle coordinates: stop before gimbal lock
  }
  EXPECT_LT(std::abs(energy(X, Xd) - E0), 1e-9 * (std::abs(E0) + scale));
}

INSTANTIATE_TEST_SUITE_P(Robots, DynamicsOfRobot,
                         ::testing::Values("dual_stage", "single_stage", "twisted",
                                           "twisted_offset", "eight_offset"));

TEST(Dynamics, FreeSpinningBodyConservesEnergyAndAngularMomentum) {
  // No cables, no gravity: M X'' + h = 0. RK4 over about 50 revolutions of a body with an
  // asymmetric inertia spinning mostly about its major axis z (theta stays small).
  RobotDescription d;
  d.name = "free body";
  Body body;
  body.name = "F";
  body.mass = 2.0;
  body.inertia = Eigen::Vector3d(0.011, 0.017, 0.023).asDiagonal();
  body.inertia(0, 1) = body.inertia(1, 0) = 0.001;  // not principal axes either
  d.bodies.push_back(body);
  d.gravity.setZero();
  const Robot r(d);
  Eigen::VectorXd X = Eigen::VectorXd::Zero(6), Xd(6);
  X.segment<3>(3) << 0.05, -0.03, 0.2;
  Xd << 0.1, -0.2, 0.05, 0.4, -0.3, 10.0;
  ModelEvaluation ev = r.make_workspace();
  const Eigen::VectorXd none(0);
  auto f = [&](const Eigen::VectorXd& x, const Eigen::VectorXd& v) {
    Eigen::VectorXd a(6);
    r.evaluate(x, v, 0.0, ev);
    r.forward_dynamics_tensions(ev, none, a);
    return a;
  };
  auto invariants = [&](const Eigen::VectorXd& x, const Eigen::VectorXd& v, double& energy,
                        Eigen::Vector3d& momentum) {
    const Eigen::Vector3d a = x.segment<3>(3);
    const Eigen::Vector3d w = angular_velocity_matrix(a) * v.segment<3>(3);
    energy = 0.5 * body.mass * v.head<3>().squaredNorm() + 0.5 * w.dot(body.inertia * w);
    momentum = testing::reference_rotation(a) * (body.inertia * w);
  };
  double e0, e1;
  Eigen::Vector3d h0, h1;
  invariants(X, Xd, e0, h0);
  const Eigen::Vector3d v0 = Xd.head<3>();
  const double dt = 5e-4;
  const int steps = 60000;  // 30 s, about 48 turns
  double max_theta = 0.0;
  for (int s = 0; s < steps; ++s) {
    const Eigen::VectorXd k1x = Xd, k1v = f(X, Xd);
    const Eigen::VectorXd k2x = Xd + 0.5 * dt * k1v, k2v = f(X + 0.5 * dt * k1x, k2x);
    const Eigen::VectorXd k3x = Xd + 0.5 * dt * k2v, k3v = f(X + 0.5 * dt * k2x, k3x);
    const Eigen::VectorXd k4x = Xd + dt * k3v, k4v = f(X + dt * k3x, k4x);
    X += dt / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
    Xd += dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    max_theta = std::max(max_theta, std::abs(X[4]));
  }
  invariants(X, Xd, e1, h1);
  EXPECT_GT(X[5], 2 * M_PI * 40);  // it did spin
  EXPECT_LT(max_theta, 0.6);       // far from gimbal lock
  EXPECT_NEAR(e1, e0, 1e-9 * e0);
  EXPECT_LT((h1 - h0).norm(), 1e-9 * h0.norm());
  EXPECT_LT((Xd.head<3>() - v0).norm(), 1e-12);
}

Eigen::MatrixXd reference_wrench_matrix_at_zero_angles(const Robot& r, const Eigen::VectorXd& X) {
  // Columns: the wrench of one newton in each cable (unit vectors to the neighbouring
  // waypoints, moments r x F about the body origins); valid at zero angles (R = P = I).
  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(r.num_coordinates(), r.num_cables());
  Eigen::VectorXd unit = Eigen::VectorXd::Zero(r.num_cables());
  for (int k = 0; k < r.num_cables(); ++k) {
    unit.setZero();
    unit[k] = 1.0;
    W.col(k) = reference_cable_force(r, X, unit);
  }
  return W;
}

TEST(Dynamics, DualStageStaticTensionsAtHome) {
  const Robot r = load_robot("dual_stage");
  const Eigen::VectorXd X = r.home();
  const Eigen::MatrixXd W = reference_wrench_matrix_at_zero_angles(r, X);
  Eigen::VectorXd weight = Eigen::VectorXd::Zero(12);
  weight[2] = 0.1 * 9.81;   // B
  weight[8] = 1.09 * 9.81;  // C
  const Eigen::VectorXd T_ref = W.fullPivLu().solve(weight);
  const Eigen::VectorXd T = r.static_tensions(X);
  EXPECT_LT((T - T_ref).cwiseAbs().maxCoeff(), 1e-12);
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(T[k], 4.36, 0.01) << k;
  for (int k = 6; k < 12; ++k) EXPECT_NEAR(T[k], 1.169, 0.001) << k;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(W);
  const double cond = svd.singularValues()[0] / svd.singularValues()[11];
  EXPECT_NEAR(r.wrench_condition_number(X), cond, 1e-9 * cond);
  EXPECT_NEAR(cond, 211.4, 0.1);
  // A payload raises the tensions of the cables holding C, and static = inverse at rest.
  const Eigen::VectorXd T3 = r.static_tensions(X, 3.4);
  EXPECT_GT(T3.minCoeff(), 0.0);
  const InverseDynamicsResult id =
      r.inverse_dynamics(X, Eigen::VectorXd::Zero(12), Eigen::VectorXd::Zero(12), 3.4);
  EXPECT_LT((id.tensions - T3).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((id.torques - 0.015 * T3).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Dynamics, SingleStageStaticTensionsAtHome) {
  const Robot r = load_robot("single_stage");
  const Eigen::MatrixXd W = reference_wrench_matrix_at_zero_angles(r, r.home());
  Eigen::VectorXd weight = Eigen::VectorXd::Zero(6);
  weight[2] = 1.09 * 9.81;
  const Eigen::VectorXd T = r.static_tensions(r.home());
  EXPECT_LT((T - W.fullPivLu().solve(weight)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_GT(T.minCoeff(), 0.0);
}

TEST(Dynamics, MiddlePlatformJustAboveTheEndEffector) {
  // The paper's validation lets B shrink onto C; 1 mm apart must stay well defined.
  const Robot r = load_robot("dual_stage");
  Eigen::VectorXd X = r.home();
  X[2] = X[8] + 0.001;
  const Eigen::VectorXd T = r.static_tensions(X);
  EXPECT_TRUE(T.allFinite());
  EXPECT_GT(T.minCoeff(), 0.0);
  const double cond = r.wrench_condition_number(X);
  EXPECT_TRUE(std::isfinite(cond));
  EXPECT_LT(cond, 1e4);
  std::mt19937 rng(16);
  const Eigen::VectorXd Xd = random_vector(12, rng, 0.1), Xdd = random_vector(12, rng, 1.0);
  const InverseDynamicsResult id = r.inverse_dynamics(X, Xd, Xdd, 0.5);
  EXPECT_LT((r.forward_dynamics(X, Xd, id.torques, 0.5) - Xdd).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Dynamics, RedundantRobotTakesTheDistributionClosestToMinimumPlusOne) {
  // Eight cables on one body: T = T0 + pinv(L^T) (w - L^T T0), T0 = (T_min + 1) 1, computed
  // here with a complete orthogonal decomposition.
  const std::string text = testing::eight_cable_robot_toml();
  const Robot r(parse_robot_toml(text, "eight"));
  ASSERT_EQ(r.num_cables(), 8);
  std::mt19937 rng(17);
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::VectorXd X = random_pose(r, rng, 0.02, 0.1);
    const Eigen::VectorXd Xd = random_vector(6, rng, 0.3), Xdd = random_vector(6, rng, 1.0);
    const InverseDynamicsResult id = r.inverse_dynamics(X, Xd, Xdd);
    ModelEvaluation ev = r.make_workspace();
    r.evaluate(X, Xd, 0.0, ev);
    const Eigen::VectorXd w = -(ev.M * Xdd + ev.h + ev.D);
    const Eigen::VectorXd T0 = Eigen::VectorXd::Constant(8, 3.0);
    const Eigen::MatrixXd Lt = ev.L.transpose();
    const Eigen::VectorXd T_ref = T0 + Lt.completeOrthogonalDecomposition().solve(w - Lt * T0);
    EXPECT_LT((id.tensions - T_ref).cwiseAbs().maxCoeff(), 1e-10);
    EXPECT_LT((Lt * id.tensions - w).cwiseAbs().maxCoeff(), 1e-10);
    EXPECT_LT((r.forward_dynamics(X, Xd, id.torques) - Xdd).cwiseAbs().maxCoeff(), 1e-9);
  }
}

TEST(Dynamics, SingularOrUnderActuatedInverseDynamicsIsAnError) {
  // All six cables on C's centre: no moment can be produced, L has rank 3.
  const std::string text = "\nname = \"centre\"" + testing::body_under_ring_toml(6) + R"([[points]]
name = "O"
body = "C"
position = [0.0, 0.0, 0.0]
)" + testing::kSmallMotorToml +
                           testing::cables_to_point_toml(6, "c", "A", "O");
  const Robot r(parse_robot_toml(text, "centre"));
  try {
    r.static_tensions(r.home());
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("static_tensions fails: the cable Jacobian L is singular"),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("condition number"), std::string::npos);
  }
  EXPECT_TRUE(std::isinf(r.wrench_condition_number(r.home())) ||
              r.wrench_condition_number(r.home()) > 1e12);
  // Fewer cables than coordinates.
  RobotDescription d = r.description();
  d.cables.resize(4);
  const Robot few(d);
  try {
    few.inverse_dynamics(few.home(), Eigen::VectorXd::Zero(6), Eigen::VectorXd::Zero(6));
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("inverse_dynamics fails: the robot has 4 cables for 6 "
                                         "coordinates"),
              std::string::npos)
        << e.what();
  }
  EXPECT_TRUE(std::isinf(few.wrench_condition_number(few.home())));
}

// Issue 9, item 9: 1e-9 from theta = pi/2 the result was finite but wrong (a forward-of-
// inverse round trip off by 12 for 0.1); such a pose is refused with its condition number.
TEST(Dynamics, NearGimbalLockIsRefusedWithTheConditionNumber) {
  const Robot r = load_robot("single_stage");
  Eigen::VectorXd X = r.home();
  X[4] = M_PI / 2 - 1e-9;
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(6);
  try {
    r.forward_dynamics(X, zero, Eigen::VectorXd::Zero(r.num_cables()));
    ADD_FAILURE() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("too near gimbal lock"), std::string::npos) << what;
    EXPECT_NE(what.find("condition number of about 1/cos^2(theta) = 1e+18"), std::string::npos)
        << what;
    EXPECT_NE(what.find("limit 1e+10"), std::string::npos) << what;
  }
  // Just inside the bound the round trip still holds to the digits the condition leaves.
  X[4] = M_PI / 2 - 1e-3;
  const Eigen::VectorXd Xdd = Eigen::VectorXd::Constant(6, 0.1);
  const InverseDynamicsResult id = r.inverse_dynamics(X, zero, Xdd);
  const Eigen::VectorXd back = r.forward_dynamics(X, zero, id.torques);
  EXPECT_LT((back - Xdd).cwiseAbs().maxCoeff(), 1e-6);
}

// Issue 9, item 9: finite but huge torques gave NaN accelerations, silently.
TEST(Dynamics, NonFiniteResultsRaise) {
  const Robot r = load_robot("dual_stage");
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(r.num_coordinates());
  const Eigen::VectorXd huge = Eigen::VectorXd::Constant(r.num_cables(), 1e308);
  try {
    r.forward_dynamics(r.home(), zero, huge);
    ADD_FAILURE() << "expected std::runtime_error";
  } catch (const std::invalid_argument& e) {
    ADD_FAILURE() << "a numerical failure, not a bad argument: " << e.what();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(
        std::string(e.what()).find("forward_dynamics fails: the accelerations are not finite"),
        std::string::npos)
        << e.what();
  }
}

TEST(Dynamics, GimbalLockIsReportedNotSolved) {
  const Robot r = load_robot("single_stage");
  Eigen::VectorXd X = r.home();
  X[4] = M_PI / 2;
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(6);
  const std::string body =
      "fails: body '" + r.description().bodies[0].name + "' is too near gimbal lock (cos(theta) = ";
  try {
    r.forward_dynamics(X, zero, zero);
    ADD_FAILURE() << "forward_dynamics: expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("forward_dynamics " + body), std::string::npos)
        << e.what();
  }
  try {
    r.forward_dynamics_tensions(X, zero, zero);
    ADD_FAILURE() << "forward_dynamics_tensions: expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("forward_dynamics_tensions " + body), std::string::npos)
        << e.what();
  }
}

TEST(Dynamics, RejectsBadArguments) {
  const Robot r = load_robot("dual_stage");
  const Eigen::VectorXd z = Eigen::VectorXd::Zero(12);
  try {
    r.forward_dynamics(r.home(), z, Eigen::VectorXd::Zero(11));
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "forward_dynamics fails: tau has size 11, expected 12");
  }
  EXPECT_THROW(r.inverse_dynamics(r.home(), z, Eigen::VectorXd::Zero(13)), std::invalid_argument);
  EXPECT_THROW(r.static_tensions(r.home(), std::nan("")), std::invalid_argument);
  EXPECT_THROW(r.mass_matrix(r.home(), -0.1), std::invalid_argument);
  Eigen::VectorXd bad = z;
  bad[5] = INFINITY;
  EXPECT_THROW(r.forward_dynamics_tensions(r.home(), bad, z), std::invalid_argument);
  ModelEvaluation ev = r.make_workspace();
  r.evaluate(r.home(), z, 0.0, ev);
  Eigen::VectorXd out(11);
  EXPECT_THROW(r.forward_dynamics(ev, z, out), std::invalid_argument);
  Eigen::VectorXd T(12), tau(11);
  EXPECT_THROW(r.inverse_dynamics(ev, z, T, tau), std::invalid_argument);
}

TEST(Robot, ConstructorValidatesDescriptions) {
  RobotDescription d = load_robot("dual_stage").description();
  d.bodies[1].mass = -1.0;
  try {
    Robot{d};
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("bodies[1].mass"), std::string::npos) << e.what();
  }
  d = load_robot("dual_stage").description();
  d.cables[3].route.resize(1);
  EXPECT_THROW(Robot{d}, std::invalid_argument);
  d = load_robot("dual_stage").description();
  d.cables[3].route[0].body = 0;
  EXPECT_THROW(Robot{d}, std::invalid_argument);
  d = load_robot("dual_stage").description();
  d.bodies[0].inertia(0, 1) = 1e-3;
  EXPECT_THROW(Robot{d}, std::invalid_argument);
  d = load_robot("dual_stage").description();
  d.payload.body = 2;
  EXPECT_THROW(Robot{d}, std::invalid_argument);
}

}  // namespace
}  // namespace cablerobot
