// Irvine's elastic catenary (model/catenary.hpp) against computations made here: a shooting
// solution of the cable's equilibrium ODE (RK4 in the Lagrangian coordinate, Newton with
// finite differences), the massless elastic cable, the vertical force balance, the small-weight
// branch against the closed form in long double, the Jacobian and the stiffness against central
// differences, and bad input.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <random>
#include <string>

#include "cablerobot/model/catenary.hpp"

namespace cablerobot {
namespace {

// The equilibrium ODE in the unstrained coordinate s: the tension vector F = (F_x, F_z)
// obeys dF/ds = (0, w) (the weight), the position dr/ds = F / EA + F / |F| (Hooke, the tangent
// along F). Integrated by RK4 from s = 0 with F(0) = (H, V_a); returns r(L0).
Eigen::Vector2d shoot(double H, double Va, double L0, double EA, double w, int steps = 4000) {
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

struct Case {
  double l, h, L0, EA, w;
};

Case random_case(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Case c;
  c.l = 1.0 + 14.0 * u(rng);
  c.h = -5.0 + 10.0 * u(rng);
  c.L0 = std::hypot(c.l, c.h) * (0.997 + 0.05 * u(rng));  // taut to 5 % slack
  c.EA = 2e5 + 2e6 * u(rng);                              // ropes of 2-6 mm
  c.w = 0.1 + 2.0 * u(rng);                               // N/m
  return c;
}

TEST(ElasticCatenary, MatchesAShootingSolutionOfTheEquilibriumOde) {
  std::mt19937 rng(12);
  for (int trial = 0; trial < 40; ++trial) {
    const Case c = random_case(rng);
    const CatenaryResult r = elastic_catenary(c.l, c.h, c.L0, c.EA, c.w);
    const double scale = c.l + std::abs(c.h);
    // The kernel's forces carry the integrated cable to the end point.
    const Eigen::Vector2d end = shoot(r.H, r.V_start, c.L0, c.EA, c.w);
    EXPECT_LT((end - Eigen::Vector2d(c.l, c.h)).norm(), 1e-9 * scale) << trial;
    // An independent shooting solve (Newton on the RK4 map, difference Jacobian) from 3 % off.
    Eigen::Vector2d x(1.03 * r.H, r.V_start + 0.03 * r.T_start);
    for (int it = 0; it < 30; ++it) {
      const Eigen::Vector2d res =
          shoot(x(0), x(1), c.L0, c.EA, c.w, 1000) - Eigen::Vector2d(c.l, c.h);
      if (res.norm() < 1e-12 * scale) break;
      Eigen::Matrix2d J;
      for (int j = 0; j < 2; ++j) {
        Eigen::Vector2d dx = Eigen::Vector2d::Zero();
        dx(j) = 1e-6 * r.T_start;
        J.col(j) = (shoot(x(0) + dx(0), x(1) + dx(1), c.L0, c.EA, c.w, 1000) -
                    shoot(x(0) - dx(0), x(1) - dx(1), c.L0, c.EA, c.w, 1000)) /
                   (2 * dx(j));
      }
      x -= J.partialPivLu().solve(res);
    }
    EXPECT_NEAR(x(0), r.H, 1e-7 * r.T_start) << trial;
    EXPECT_NEAR(x(1), r.V_start, 1e-7 * r.T_start) << trial;
  }
}

TEST(ElasticCatenary, VerticalForcesBalanceTheWeight) {
  std::mt19937 rng(13);
  for (int trial = 0; trial < 40; ++trial) {
    const Case c = random_case(rng);
    const CatenaryResult r = elastic_catenary(c.l, c.h, c.L0, c.EA, c.w);
    EXPECT_NEAR(r.V_end - r.V_start, c.w * c.L0, 1e-12 * r.T_end) << trial;
    EXPECT_NEAR(r.T_start, std::hypot(r.H, r.V_start), 1e-12 * r.T_start);
    EXPECT_NEAR(r.T_end, std::hypot(r.H, r.V_end), 1e-12 * r.T_end);
    EXPECT_GT(r.H, 0.0);
  }
}

TEST(ElasticCatenary, MasslessLimitIsTheStraightElasticCable) {
  const double l = 4.0, h = -3.0, chord = 5.0, EA = 1e6, L0 = 4.99;
  const double T = EA * (chord / L0 - 1.0);
  const CatenaryResult r = elastic_catenary(l, h, L0, EA, 0.0);
  EXPECT_NEAR(r.H, T * l / chord, 1e-10 * T);
  EXPECT_NEAR(r.V_start, T * h / chord, 1e-10 * T);
  EXPECT_EQ(r.V_end, r.V_start);
  // Continuity: a weight of 1e-9 N/m changes the forces by about w L0.
  const CatenaryResult rw = elastic_catenary(l, h, L0, EA, 1e-9);
  EXPECT_NEAR(rw.H, r.H, 1e-8);
  EXPECT_NEAR(rw.V_start, r.V_start, 1e-8);
  // The stiffness of the straight cable along the chord is EA / L0 axially plus T / c
  // transversally: K = (EA/L0 - T/c) n n^T + (T/c) I with n the chord's direction, in
  // d(H, V)/d(l, h) (the spans are the end's coordinates relative to the start).
  const Eigen::Vector2d n(l / chord, h / chord);
  // Axial: Hooke on the stretched length c with T = EA (c / L0 - 1): dT/dc = EA / L0.
  const Eigen::Matrix2d K =
      (EA / L0 - T / chord) * n * n.transpose() + (T / chord) * Eigen::Matrix2d::Identity();
  EXPECT_LT((r.stiffness - K).norm(), 1e-8 * K.norm());
  // A massless slack cable has no equilibrium.
  EXPECT_THROW(elastic_catenary(l, h, 5.0, EA, 0.0), CatenaryError);
}

// The closed form of the spans, evaluated naively in long double: for small weight its
// brackets cancel, so in double it would lose about log10(T / (w L0)) digits.
Eigen::Vector2d naive_spans(long double H, long double Va, long double L0, long double EA,
                            long double w) {
  const long double Vb = Va + w * L0;
  const long double l = H * L0 / EA + H / w * (std::asinh(Vb / H) - std::asinh(Va / H));
  const long double h = (Va * L0 + w * L0 * L0 / 2) / EA +
                        (std::sqrt(H * H + Vb * Vb) - std::sqrt(H * H + Va * Va)) / w;
  return {static_cast<double>(l), static_cast<double>(h)};
}

TEST(ElasticCatenary, SmallWeightBranchMatchesTheClosedFormAndTheOde) {
  const double H = 400.0, L0 = 5.0, EA = 1e6;
  for (const double w : {1e-2, 1e-4, 1e-6, 1e-9}) {
    for (const double Va : {-300.0, 150.0, 0.0}) {
      const Eigen::Vector2d s = catenary_spans(H, Va, L0, EA, w);
      // The ODE: nearly constant tension, so RK4 is exact to round-off.
      EXPECT_LT((s - shoot(H, Va, L0, EA, w)).norm(), 1e-13 * L0) << "w " << w << " Va " << Va;
      // long double keeps about 19 digits; the naive form loses log10(T / (w L0)) of them
      // (up to 5 here), in double it would keep about 11.
      if (w >= 1e-4) {
        EXPECT_LT((s - naive_spans(H, Va, L0, EA, w)).norm(), 1e-13 * L0)
            << "w " << w << " Va " << Va;
      }
    }
  }
}

TEST(ElasticCatenary, JacobianAndStiffnessMatchCentralDifferences) {
  std::mt19937 rng(14);
  for (int trial = 0; trial < 40; ++trial) {
    const Case c = random_case(rng);
    const CatenaryResult r = elastic_catenary(c.l, c.h, c.L0, c.EA, c.w);
    Eigen::Matrix2d J;
    catenary_spans(r.H, r.V_start, c.L0, c.EA, c.w, &J);
    EXPECT_LT((J - r.jacobian).norm(), 1e-12 * J.norm());
    const double dF = 1e-5 * r.T_start;
    Eigen::Matrix2d Jfd;
    Jfd.col(0) = (catenary_spans(r.H + dF, r.V_start, c.L0, c.EA, c.w) -
                  catenary_spans(r.H - dF, r.V_start, c.L0, c.EA, c.w)) /
                 (2 * dF);
    Jfd.col(1) = (catenary_spans(r.H, r.V_start + dF, c.L0, c.EA, c.w) -
                  catenary_spans(r.H, r.V_start - dF, c.L0, c.EA, c.w)) /
                 (2 * dF);
    EXPECT_LT((Jfd - J).norm(), 1e-6 * J.norm()) << trial;
    const double dx = 1e-6;
    Eigen::Matrix2d Kfd;
    for (int j = 0; j < 2; ++j) {
      const double dl = j == 0 ? dx : 0.0, dh = j == 1 ? dx : 0.0;
      const CatenaryResult p = elastic_catenary(c.l + dl, c.h + dh, c.L0, c.EA, c.w);
      const CatenaryResult m = elastic_catenary(c.l - dl, c.h - dh, c.L0, c.EA, c.w);
      Kfd.col(j) = Eigen::Vector2d(p.H - m.H, p.V_start - m.V_start) / (2 * dx);
    }
    EXPECT_LT((Kfd - r.stiffness).norm(), 1e-5 * r.stiffness.norm()) << trial;
  }
}

TEST(ElasticCatenary, SaggingStiffnessAgreesWithErnstsModulus) {
  // A shallow horizontal 4 mm steel rope over 10 m (sag / span below 1 %): the exact axial
  // stiffness dH/dl against Ernst's equivalent modulus E / (1 + (w l)^2 EA / (12 T^3)), a
  // parabolic approximation (agreement 0.04-0.07 % here, asserted to 0.5 %); at 100 N the
  // rope is about 5.5 times softer than EA / l.
  const double l = 10.0, EA = 1.5e6, w = 0.6;
  for (const double T : {100.0, 300.0, 1000.0}) {
    // The unstrained length that gives about T: the parabola's length shortened by T / EA.
    const double sag = w * l * l / (8 * T);
    const double L0 = (l + 8 * sag * sag / (3 * l)) / (1 + T / EA);
    const CatenaryResult r = elastic_catenary(l, 0.0, L0, EA, w);
    ASSERT_NEAR(r.H, T, 0.05 * T);
    const double ernst = (EA / l) / (1 + (w * l) * (w * l) * EA / (12 * std::pow(r.H, 3)));
    EXPECT_NEAR(r.stiffness(0, 0), ernst, 0.005 * ernst) << "T " << T;
    EXPECT_LT(r.stiffness(0, 0), EA / L0);  // softer than the straight cable
  }
}

TEST(ElasticCatenary, ConvergesForSlackAndTautCables) {
  // From 20 % slack to nearly rigid, spans of 1-15 m, steep both ways.
  for (const double factor : {0.99, 0.999, 1.0, 1.01, 1.2}) {
    for (const double h : {-8.0, 0.0, 3.0, 10.0}) {
      const double l = 6.0, L0 = factor * std::hypot(l, h);
      const CatenaryResult r = elastic_catenary(l, h, L0, 1e6, 0.6);
      const Eigen::Vector2d end = shoot(r.H, r.V_start, L0, 1e6, 0.6);
      EXPECT_LT((end - Eigen::Vector2d(l, h)).norm(), 1e-8) << factor << " " << h;
    }
  }
}

TEST(ElasticCatenary, BadArgumentsNameTheArgument) {
  auto expect = [](auto call, const std::string& word) {
    try {
      call();
      ADD_FAILURE() << "no exception for " << word;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(word), std::string::npos) << e.what();
    }
  };
  expect([] { elastic_catenary(0.0, 1.0, 2.0, 1e6, 1.0); }, "horizontal_span");
  expect([] { elastic_catenary(1.0, std::nan(""), 2.0, 1e6, 1.0); }, "vertical_span");
  expect([] { elastic_catenary(1.0, 1.0, -2.0, 1e6, 1.0); }, "unstrained_length");
  expect([] { elastic_catenary(1.0, 1.0, 2.0, 0.0, 1.0); }, "axial_stiffness");
  expect([] { elastic_catenary(1.0, 1.0, 2.0, 1e6, -1.0); }, "weight_per_length");
  expect([] { catenary_spans(0.0, 1.0, 2.0, 1e6, 1.0); }, "H must be");
}

}  // namespace
}  // namespace cablerobot
