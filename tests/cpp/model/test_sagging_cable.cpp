// Cables with weight in statics (model/sagging_cable.hpp) against computations made here: a
// shooting integration of the cable's equilibrium ODE, the kernel solved for the unstrained
// length the statics report (a different unknown), the inextensible catenary's closed form,
// the balance of forces and moments on a body (the end forces along the tangents, computed
// here from the kernel), the straight cables as mu -> 0, the 3D stiffness against central
// differences of the end force, the straight cable's stiffness as w -> 0 and Ernst's
// equivalent modulus for the issue's 4 mm steel rope.
#include "cablerobot/model/sagging_cable.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "cablerobot/model/euler_angles.hpp"
#include "cablerobot/model/robot.hpp"
#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/model/stiffness.hpp"

namespace cablerobot {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr double kInf = std::numeric_limits<double>::infinity();

// The equilibrium ODE in the unstrained coordinate s (as in test_catenary.cpp): dF/ds = (0, w),
// dr/ds = F / EA + F / |F|, RK4 from F(0) = (H, V_a); returns r(L0).
Vector2d shoot(double H, double Va, double L0, double EA, double w, int steps = 4000) {
  Eigen::Vector4d y(0.0, 0.0, H, Va);
  auto f = [&](const Eigen::Vector4d& v) {
    const double T = std::hypot(v(2), v(3));
    return Eigen::Vector4d(v(2) / EA + v(2) / T, v(3) / EA + v(3) / T, 0.0, w);
  };
  const double ds = L0 / steps;
  for (int i = 0; i < steps; ++i) {
    const Eigen::Vector4d k1 = f(y), k2 = f(y + 0.5 * ds * k1), k3 = f(y + 0.5 * ds * k2),
                          k4 = f(y + ds * k3);
    y += ds / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  return y.head<2>();
}

// The force the cable exerts on its end B, from the kernel with a given unstrained length.
Vector3d end_force(const Vector3d& A, const Vector3d& B, double L0, double EA, double w) {
  const Vector3d up(0, 0, 1);
  const Vector3d d = B - A;
  const double h = d.z();
  const Vector3d horizontal(d.x(), d.y(), 0.0);
  const double l = horizontal.norm();
  const CatenaryResult r = elastic_catenary(l, h, L0, EA, w);
  return -(r.H * horizontal / l + r.V_end * up);
}

TEST(SaggingCable, FromTheHorizontalForceMatchesTheOdeAndTheKernel) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 30; ++trial) {
    const Vector3d A(0.0, 0.0, 0.0);
    const Vector3d B(1.0 + 14.0 * u(rng), -3.0 + 6.0 * u(rng), -8.0 + 10.0 * u(rng));
    const double EA = 2e5 + 2e6 * u(rng), w = 0.1 + 2.0 * u(rng), H = 20.0 + 2000.0 * u(rng);
    const CableSpan span = cable_span(A, B, Vector3d(0, 0, -9.81));
    const SaggingCable s = sagging_cable(span, H, EA, w);
    // The ODE from (H, V_a) over L0 reaches B.
    const Vector2d end = shoot(s.H, s.V_start, s.unstrained_length, EA, w);
    EXPECT_LT((end - Vector2d(span.horizontal_span, span.vertical_span)).norm(), 1e-9 * span.chord)
        << trial;
    // The kernel with that L0 gives back H (it solves for (H, V_a) instead).
    const CatenaryResult k =
        elastic_catenary(span.horizontal_span, span.vertical_span, s.unstrained_length, EA, w);
    EXPECT_NEAR(k.H, H, 1e-8 * s.T_end) << trial;
    EXPECT_NEAR(k.V_end, s.V_end, 1e-8 * s.T_end) << trial;
    // Vertical balance and the end force along the tangent.
    EXPECT_NEAR(s.V_end - s.V_start, w * s.unstrained_length, 1e-10 * s.T_end);
    EXPECT_LT((s.T_end * s.end_tangent + end_force(A, B, s.unstrained_length, EA, w)).norm(),
              1e-8 * s.T_end);
    // The sag: the ODE's largest distance from the chord, sampled finely.
    double sag = 0.0;
    const Vector2d chord = Vector2d(span.horizontal_span, span.vertical_span) / span.chord;
    for (int i = 1; i < 400; ++i) {
      const Vector2d p = shoot(s.H, s.V_start, s.unstrained_length * i / 400.0, EA, w, 200);
      sag = std::max(sag, std::abs(p.x() * chord.y() - p.y() * chord.x()));
    }
    EXPECT_GE(s.sag, sag * (1 - 1e-9)) << trial;
    EXPECT_LT(s.sag, sag * (1 + 1e-4) + 1e-12) << trial;
  }
}

TEST(SaggingCable, InextensibleCableIsTheClosedFormCatenary) {
  // z = (H/w) cosh(w (x - x0) / H) + c: through A = 0 and B = (l, h) the arc length between
  // them is L = (H/w) (sinh(w (l - x0)/H) + sinh(w x0 / H)), x0 from h.
  const double l = 12.0, h = -4.0, w = 1.5, H = 80.0;
  const CableSpan span = cable_span(Vector3d::Zero(), Vector3d(l, 0, h), Vector3d(0, 0, -9.81));
  const SaggingCable s = sagging_cable(span, H, kInf, w);
  const double a = H / w;
  // h = a (cosh((l - x0)/a) - cosh(x0/a)) = -2 a sinh((l - 2 x0) / (2a))... solve for x0.
  const double x0 = l / 2 - a * std::asinh(h / (2 * a * std::sinh(l / (2 * a))));
  const double L = a * (std::sinh((l - x0) / a) + std::sinh(x0 / a));
  EXPECT_NEAR(s.unstrained_length, L, 1e-10 * L);
  EXPECT_NEAR(s.V_start, -H * std::sinh(x0 / a), 1e-9 * H);
  EXPECT_NEAR(s.V_end, H * std::sinh((l - x0) / a), 1e-9 * H);
  EXPECT_NEAR(s.T_end - s.T_start, w * h, 1e-9 * H);  // T = H cosh: T_b - T_a = w h
}

TEST(SaggingCable, StiffnessMatchesCentralDifferencesOfTheEndForce) {
  std::mt19937 rng(22);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 30; ++trial) {
    const Vector3d A(0.3, -0.2, 5.0);
    const Vector3d B(A.x() + 1.0 + 12.0 * u(rng), A.y() - 4.0 + 8.0 * u(rng),
                     A.z() - 6.0 + 8.0 * u(rng));
    const double EA = 2e5 + 2e6 * u(rng), w = 0.1 + 2.0 * u(rng), H = 50.0 + 1500.0 * u(rng);
    const SaggingCable s = sagging_cable(cable_span(A, B, Vector3d(0, 0, -9.81)), H, EA, w);
    Eigen::Matrix3d K;
    const double dx = 1e-6;
    for (int j = 0; j < 3; ++j) {
      const Vector3d e = dx * Vector3d::Unit(j);
      K.col(j) = -(end_force(A, B + e, s.unstrained_length, EA, w) -
                   end_force(A, B - e, s.unstrained_length, EA, w)) /
                 (2 * dx);
    }
    EXPECT_LT((K - s.stiffness).norm(), 1e-5 * s.stiffness.norm()) << trial;
    EXPECT_LT((s.stiffness - s.stiffness.transpose()).norm(), 1e-9 * s.stiffness.norm());
  }
  // w -> 0: the straight cable's axial plus geometric stiffness.
  const Vector3d A(0, 0, 0), B(3.0, 4.0, -2.0);
  const double EA = 1e6, H = 500.0;
  const CableSpan span = cable_span(A, B, Vector3d(0, 0, -9.81));
  const SaggingCable s = sagging_cable(span, H, EA, 1e-9);
  const double T = s.T_end, c = span.chord;
  const Vector3d n = (B - A) / c;
  const Eigen::Matrix3d K = (EA / s.unstrained_length - T / c) * n * n.transpose() +
                            (T / c) * Eigen::Matrix3d::Identity();
  EXPECT_LT((s.stiffness - K).norm(), 1e-8 * K.norm());
  EXPECT_NEAR(T, EA * (c / s.unstrained_length - 1), 1e-6 * T);
}

TEST(SaggingCable, ErnstsModulusForTheIssuesSteelRope) {
  // A 4 mm steel wire rope: metallic area 7.5 mm^2 (fill factor 0.6 of the 12.6 mm^2 circle),
  // E = 200 GPa, density 7850 kg/m^3; over 10 m, horizontal, at 100 N. The issue says "about
  // 6 times softer than EA/l": the exact axial stiffness of the catenary, u^T K u, against
  // EA / l and against Ernst's E_eq = E / (1 + (w l)^2 EA / (12 T^3)).
  const double area = 0.6 * 3.14159265358979 * 0.002 * 0.002, E = 200e9, rho = 7850.0;
  const double EA = E * area, w = rho * area * 9.81, l = 10.0, T = 100.0;
  const CableSpan span = cable_span(Vector3d::Zero(), Vector3d(l, 0, 0), Vector3d(0, 0, -9.81));
  const SaggingCable s = sagging_cable(span, T, EA, w);
  const double axial = Vector3d::UnitX().dot(s.stiffness * Vector3d::UnitX());
  const double ernst = (EA / l) / (1 + (w * l) * (w * l) * EA / (12 * T * T * T));
  const double softer = (EA / l) / axial;
  std::printf(
      "4 mm rope, 10 m, 100 N: EA/l = %.0f N/m, catenary %.0f N/m (%.2f times softer), "
      "Ernst %.0f N/m, sag %.3f m\n",
      EA / l, axial, softer, ernst, s.sag);
  EXPECT_NEAR(axial, ernst, 0.01 * ernst);
  EXPECT_GT(softer, 4.5);
  EXPECT_LT(softer, 6.5);
  // The regime where Ernst holds is the shallow one: at 1000 N it is nearly EA / l.
  const SaggingCable taut = sagging_cable(span, 1000.0, EA, w);
  EXPECT_LT((EA / l) / Vector3d::UnitX().dot(taut.stiffness * Vector3d::UnitX()), 1.01);
}

std::string number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.17g", v);
  return text;
}

// A point mass on cables with weight (x, y, z held by the cables).
std::string point_mass_toml(double mass, const std::vector<Vector3d>& anchors, double mu,
                            const std::string& extra) {
  std::string t = "name = \"pm\"\ngravity = [0.0, 0.0, -9.81]\n[[bodies]]\nname = \"P\"\nmass = " +
                  std::to_string(mass) +
                  "\ninertia = [0.001, 0.001, 0.001]\ndofs = [\"x\", \"y\", \"z\"]\n"
                  "[[points]]\nname = \"p\"\nbody = \"P\"\nposition = [0.0, 0.0, 0.0]\n"
                  "[motor]\ndrum_radius = 0.02\nrotor_inertia = 0.001\ndamping = 0.0\n"
                  "stall_torque = 100.0\nfree_speed = 100.0\n";
  for (std::size_t k = 0; k < anchors.size(); ++k) {
    t += "[[points]]\nname = \"A" + std::to_string(k + 1) + "\"\nbody = \"ground\"\nposition = [" +
         std::to_string(anchors[k].x()) + ", " + std::to_string(anchors[k].y()) + ", " +
         std::to_string(anchors[k].z()) + "]\n";
  }
  for (std::size_t k = 0; k < anchors.size(); ++k) {
    t += "[[cables]]\nname = \"c" + std::to_string(k + 1) + "\"\nroute = [\"A" +
         std::to_string(k + 1) + "\", \"p\"]\nmu = " + number(mu) + "\n" + extra;
  }
  return t;
}

TEST(SaggingStatics, PointMassIsInEquilibriumUnderTheTangentForces) {
  const std::vector<Vector3d> anchors = {{-6, -5, 6}, {6, -5, 6}, {0, 7, 6}};
  const double mass = 20.0, mu = 0.3;  // 2.9 N/m: a heavy cable, sag of a few per cent
  for (const std::string& ea : {std::string("ea = 4e5\n"), std::string()}) {
    Robot robot(parse_robot_toml(point_mass_toml(mass, anchors, mu, ea), "pm"));
    const double EA = ea.empty() ? kInf : 4e5;
    for (const Vector3d& p : {Vector3d(0, 0, 2), Vector3d(2, -1, 0), Vector3d(-2, 0, 4)}) {
      Eigen::VectorXd X = Eigen::VectorXd::Zero(6);
      X.head<3>() = p;
      ModelEvaluation ev = robot.make_workspace();
      robot.evaluate(X, Eigen::VectorXd::Zero(6), 0.0, ev);
      Eigen::VectorXd T(3);
      const TensionStatus status = robot.static_tensions(ev, T);
      ASSERT_TRUE(status.feasible) << status.describe() << " at " << p.transpose();
      // The test's own forces: the kernel over each span with the reported L0 (elastic), or
      // the closed form with the inextensible kernel (EA = +inf through catenary_spans' check
      // is the statics' own; here a 1e14 N cable stands for it).
      Vector3d net = mass * Vector3d(0, 0, -9.81);
      double scale = mass * 9.81;
      for (int k = 0; k < 3; ++k) {
        const SaggingCable& s = ev.sag.cables[k];
        const Vector3d f =
            end_force(anchors[k], p, s.unstrained_length, std::isinf(EA) ? 1e14 : EA, mu * 9.81);
        net += f;
        scale = std::max(scale, f.norm());
        // The winch-end tension is the kernel's T_a; the ODE carries it to B.
        const Vector3d d = p - anchors[k];
        const double l = std::hypot(d.x(), d.y());
        const CatenaryResult r =
            elastic_catenary(l, d.z(), s.unstrained_length, std::isinf(EA) ? 1e14 : EA, mu * 9.81);
        EXPECT_NEAR(r.T_start, T[k], 1e-6 * T[k]);
        EXPECT_LT(
            (shoot(r.H, r.V_start, s.unstrained_length, std::isinf(EA) ? 1e14 : EA, mu * 9.81) -
             Vector2d(l, d.z()))
                .norm(),
            1e-8);
        EXPECT_GT(s.end_angle, 1e-3);  // the tangent is not the chord
      }
      EXPECT_LT(net.norm(), 1e-6 * scale) << p.transpose();
      // Against the straight cables: the tensions differ by about the cables' weight.
      Robot straight(parse_robot_toml(point_mass_toml(mass, anchors, 0.0, ea), "pm"));
      const Eigen::VectorXd T0 = straight.static_tensions(X);
      EXPECT_GT((T - T0).cwiseAbs().maxCoeff(), 1.0);
      std::printf(
          "p = (%g, %g, %g): straight %.2f %.2f %.2f N, sagging %.2f %.2f %.2f N, "
          "%d iterations\n",
          p.x(), p.y(), p.z(), T0[0], T0[1], T0[2], T[0], T[1], T[2], ev.sag.iterations);
    }
  }
}

TEST(SaggingStatics, VanishingWeightIsTheStraightCable) {
  const std::vector<Vector3d> anchors = {{-6, -5, 6}, {6, -5, 6}, {0, 7, 6}};
  Eigen::VectorXd X = Eigen::VectorXd::Zero(6);
  X.head<3>() = Vector3d(1, 0.5, 2);
  Robot straight(parse_robot_toml(point_mass_toml(20.0, anchors, 0.0, "ea = 4e5\n"), "pm"));
  const Eigen::VectorXd T0 = straight.static_tensions(X);
  for (const double mu : {1e-3, 1e-5, 1e-7}) {
    Robot robot(parse_robot_toml(point_mass_toml(20.0, anchors, mu, "ea = 4e5\n"), "pm"));
    const Eigen::VectorXd T = robot.static_tensions(X);
    // The cables' weight is mu g L: the tensions move by about that.
    EXPECT_LT((T - T0).cwiseAbs().maxCoeff(), 50 * mu * 9.81 * 10) << mu;
    EXPECT_GT((T - T0).cwiseAbs().maxCoeff(), 0.01 * mu * 9.81) << mu;
  }
  // mu = 0 is the straight path itself (bit for bit).
  Robot zero(parse_robot_toml(point_mass_toml(20.0, anchors, 0.0, "ea = 4e5\n"), "pm"));
  EXPECT_EQ(zero.static_tensions(X), T0);
}

// CoGiRo with 4 mm steel ropes (8 cables, 6 coordinates, the qp distribution): the platform's
// forces and moments about its origin balance, with the tangent forces computed here.
TEST(SaggingStatics, CogiroBalancesForcesAndMoments) {
  RobotDescription d = load_robot("cogiro").description();
  const double EA = 1.5e6, mu = 0.061;
  for (Cable& c : d.cables) {
    c.axial_stiffness = EA;
    c.mass_per_length = mu;
  }
  const Robot robot(d);
  const Robot straight(load_robot("cogiro").description());
  for (const Vector3d& p : {Vector3d(0, 0, 2), Vector3d(4, -3, 1), Vector3d(-5, 3, 3)}) {
    Eigen::VectorXd X = robot.home();
    X.head<3>() = p;
    for (const double payload : {0.0, 200.0}) {
      ModelEvaluation ev = robot.make_workspace();
      robot.evaluate(X, Eigen::VectorXd::Zero(6), payload, ev);
      Eigen::VectorXd T(8);
      const TensionStatus status = robot.static_tensions(ev, T);
      ASSERT_TRUE(status.feasible) << status.describe();
      const Eigen::Matrix3d R = ev.bodies[0].R;
      // Gravity on the platform (payload at the attachment) as a force and a moment.
      const double m = d.bodies[0].mass;
      const Vector3d g = d.gravity;
      Vector3d force = (m + payload) * g;
      Vector3d moment =
          (R * d.bodies[0].com).cross(m * g) + (R * d.payload.position).cross(payload * g);
      for (int k = 0; k < 8; ++k) {
        const Cable& c = d.cables[k];
        const Vector3d r = R * c.route.back().position;
        const Vector3d f = end_force(c.route.front().position, p + r,
                                     ev.sag.cables[k].unstrained_length, EA, mu * 9.81);
        force += f;
        moment += r.cross(f);
        EXPECT_GE(T[k], robot.tension_lower()[k] - 1e-6);
      }
      EXPECT_LT(force.norm(), 1e-6 * (m + payload) * 9.81) << p.transpose();
      EXPECT_LT(moment.norm(), 1e-6 * (m + payload) * 9.81) << p.transpose();
      const Eigen::VectorXd T0 = straight.static_tensions(X, payload);
      std::printf(
          "cogiro at (%g, %g, %g), %g kg: %d iterations, largest change %.2f N, "
          "largest end angle %.3f deg\n",
          p.x(), p.y(), p.z(), payload, ev.sag.iterations, (T - T0).cwiseAbs().maxCoeff(), [&] {
            double a = 0;
            for (const SaggingCable& s : ev.sag.cables) a = std::max(a, s.end_angle);
            return a * 180 / 3.14159265358979;
          }());
    }
  }
}

// The stiffness matrix of CoGiRo with sagging cables against central differences of the
// generalised force Q(X) = sum_k J_B^T f_k - D(X) at the unstrained lengths of the static
// equilibrium (the winches locked): f_k from the kernel with that L0, J_B = dB/dX by
// differences of B(X) = x + R(angles) r.
TEST(SaggingStiffness, MatchesDifferencesOfTheGeneralisedForce) {
  RobotDescription d = load_robot("cogiro").description();
  const double EA = 1.5e6, mu = 0.061, w = mu * 9.81;
  for (Cable& c : d.cables) {
    c.axial_stiffness = EA;
    c.mass_per_length = mu;
  }
  const Robot robot(d);
  Eigen::VectorXd X0 = robot.home();
  X0.head<3>() = Vector3d(3, -2, 1.5);
  X0.segment<3>(3) = Vector3d(0.05, -0.03, 0.1);
  ModelEvaluation ev = robot.make_workspace();
  robot.evaluate(X0, Eigen::VectorXd::Zero(6), 0.0, ev);
  Eigen::VectorXd T(8);
  ASSERT_TRUE(robot.static_tensions(ev, T).feasible);
  std::vector<double> L0;
  for (const SaggingCable& s : ev.sag.cables) L0.push_back(s.unstrained_length);
  auto body_point = [&](const Eigen::VectorXd& X, int k) {
    return Vector3d(X.head<3>() +
                    rotation_matrix(X.segment<3>(3)) * d.cables[k].route.back().position);
  };
  auto Q = [&](const Eigen::VectorXd& X) {
    ModelEvaluation e = robot.make_workspace();
    robot.evaluate(X, Eigen::VectorXd::Zero(6), 0.0, e);
    Eigen::VectorXd q = -e.D;
    for (int k = 0; k < 8; ++k) {
      const Vector3d f =
          end_force(d.cables[k].route.front().position, body_point(X, k), L0[k], EA, w);
      for (int i = 0; i < 6; ++i) {
        Eigen::VectorXd dX = Eigen::VectorXd::Zero(6);
        dX[i] = 1e-6;
        q[i] += f.dot((body_point(X + dX, k) - body_point(X - dX, k)) / 2e-6);
      }
    }
    return q;
  };
  // At the equilibrium Q vanishes (the statics' tangent forces hold the platform).
  EXPECT_LT(Q(X0).norm(), 1e-5 * d.bodies[0].mass * 9.81);
  const StiffnessMatrices s = stiffness_matrices(robot, X0, T, Eigen::VectorXd::Constant(8, EA));
  Eigen::MatrixXd K(6, 6);
  for (int j = 0; j < 6; ++j) {
    Eigen::VectorXd dX = Eigen::VectorXd::Zero(6);
    dX[j] = 1e-5;
    K.col(j) = -(Q(X0 + dX) - Q(X0 - dX)) / 2e-5;
  }
  EXPECT_LT((K - s.total).norm(), 1e-5 * s.total.norm()) << "\n" << K << "\n\n" << s.total;
  // The straight cables' stiffness is stiffer: the catenary's axial part is below (EA + T)/l.
  for (int k = 0; k < 8; ++k) EXPECT_LT(s.cable_stiffness[k], (EA + T[k]) / s.lengths[k]);
  // mu -> 0: the straight cables' total.
  for (Cable& c : d.cables) c.mass_per_length = 1e-9;
  const Robot nearly(d);
  for (Cable& c : d.cables) c.mass_per_length = 0.0;
  const Robot straight(d);
  const Eigen::VectorXd T0 = straight.static_tensions(X0);
  const StiffnessMatrices s0 =
      stiffness_matrices(straight, X0, T0, Eigen::VectorXd::Constant(8, EA));
  const StiffnessMatrices s1 = stiffness_matrices(nearly, X0, T0, Eigen::VectorXd::Constant(8, EA));
  EXPECT_LT((s1.total - s0.total).norm(), 1e-6 * s0.total.norm());
}

TEST(SaggingStatics, BadDescriptionsAreNamed) {
  RobotDescription d = load_robot("cogiro").description();
  d.cables[2].mass_per_length = -1.0;
  try {
    Robot robot(d);
    FAIL() << "negative mu accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("cables[2].mass_per_length"), std::string::npos)
        << e.what();
  }
  d.cables[2].mass_per_length = 0.1;
  d.cables[2].pulley = CablePulley{0.02, Vector3d(0, 0, 1)};
  EXPECT_THROW(Robot{d}, std::invalid_argument);
}

}  // namespace
}  // namespace cablerobot
