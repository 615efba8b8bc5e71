// The swivelling pulley kernel (model/pulley.hpp) against computations made here: tangency at
// the leave point and the free length from it, wraps and swivels constructed by hand, the
// point model at r_p = 0 (exactly) and its continuity at r_p = 1e-9, every derivative against
// central finite differences at random configurations, the rates against finite differences in
// time along a smooth motion, and the degenerate poses and bad arguments.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <string>
#include <type_traits>

#include "cablerobot/model/pulley.hpp"

namespace cablerobot {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Vector3d random_unit(std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Vector3d v(g(rng), g(rng), g(rng));
  return v.normalized();
}

struct Config {
  SwivelPulley pulley;
  Eigen::Vector3d p;
};

// A random pulley (radius 5-50 mm) and a cable point 0.2-3 m away, off the axis by more than
// 5 cm and outside the circle by a margin, so finite differences stay in the smooth region.
Config random_config(std::mt19937& rng) {
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  for (;;) {
    const Eigen::Vector3d a = random_unit(rng);
    const Eigen::Vector3d s = uni(rng) < 0.5 ? a : Eigen::Vector3d(-a);
    Eigen::Vector3d e0 = random_unit(rng);
    e0 = (e0 - e0.dot(a) * a).normalized();
    const Eigen::Vector3d A = 2.0 * Eigen::Vector3d(uni(rng), uni(rng), uni(rng));
    const double r = 0.005 + 0.045 * uni(rng);
    const Eigen::Vector3d p = A + (0.2 + 2.8 * uni(rng)) * random_unit(rng);
    const Eigen::Vector3d q = p - A;
    if ((q - q.dot(a) * a).norm() < 0.05) continue;
    return {SwivelPulley(A, a, s, e0, r), p};
  }
}

double wrapped(double angle) { return std::remainder(angle, 2.0 * kPi); }

TEST(SwivelPulley, ErrorTypes) {
  static_assert(std::is_base_of_v<std::runtime_error, PulleyPoseError>);
  static_assert(!std::is_base_of_v<std::invalid_argument, PulleyPoseError>);
}

TEST(SwivelPulley, LeavePointIsTangentAndFreeLengthIsItsDistance) {
  std::mt19937 rng(2025);
  for (int trial = 0; trial < 200; ++trial) {
    const Config c = random_config(rng);
    const SwivelPulley& pl = c.pulley;
    const PulleyKinematics k = pl.evaluate(c.p);
    const double r = pl.radius();
    const Eigen::Vector3d& L = k.leave_point;
    const Eigen::Vector3d& M = k.centre;
    // On the circle, centre r_p from A normal to the axis, A on the circle with tangent s.
    EXPECT_NEAR((L - M).norm(), r, 1e-14) << trial;
    EXPECT_NEAR((M - pl.entry_point()).norm(), r, 1e-14) << trial;
    EXPECT_NEAR((M - pl.entry_point()).dot(pl.axis()), 0.0, 1e-15) << trial;
    // The plane of the pulley (through A, spanned by the axis and M - A) contains L and p.
    const Eigen::Vector3d normal = pl.axis().cross(M - pl.entry_point()).normalized();
    EXPECT_NEAR((L - pl.entry_point()).dot(normal), 0.0, 1e-14) << trial;
    // (the normal, from M - A of length r_p at coordinates of metres, carries ~1e-14 / r_p)
    EXPECT_NEAR((c.p - pl.entry_point()).dot(normal), 0.0,
                1e-15 * (c.p - pl.entry_point()).norm() / r)
        << trial;
    // Tangency: (L - p) . (L - M) = 0, relative to |L - p| |L - M|.
    EXPECT_LT(std::abs((L - c.p).dot(L - M)) / ((L - c.p).norm() * r), 1e-13) << trial;
    EXPECT_NEAR(k.free_length, (c.p - L).norm(), 1e-13) << trial;
    EXPECT_LT((k.direction - (c.p - L) / (c.p - L).norm()).norm(), 1e-13) << trial;
    EXPECT_NEAR(k.length, r * k.wrap + k.free_length, 1e-15);
    // The wrap sense: the cable leaves along the tangent that continues the motion from A in
    // direction s; the arc from A to L, walked with the entry tangent, ends on e. Check by
    // integrating the circle's tangent in small steps from A.
    Eigen::Vector3d pos = pl.entry_point(), t = pl.entry_tangent();
    const int steps = 100;
    const double dbeta = k.wrap / steps;
    for (int i = 0; i < steps; ++i) {  // rotate (pos - M, t) about the plane's normal
      const Eigen::Vector3d n_out = (pos - M) / r;
      const double cs = std::cos(dbeta), sn = std::sin(dbeta);
      const Eigen::Vector3d n_new = cs * n_out + sn * t;
      t = cs * t - sn * n_out;
      pos = M + r * n_new;
    }
    EXPECT_LT((pos - L).norm(), 1e-12) << trial;
    EXPECT_LT((t - k.direction).norm(), 1e-12) << trial;
  }
}

// Axis +x, the cable enters at A = 0 running along +x; p lies below, so the centre is at
// (0, 0, -r): A is the circle's top point.
class InPlaneByHand : public ::testing::Test {
 protected:
  const double r = 0.1, h = 0.7;
  const SwivelPulley pulley{Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX(),
                            Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), 0.1};
};

TEST_F(InPlaneByHand, StraightBelowTheRightmostPointWrapsNinetyDegrees) {
  const Eigen::Vector3d p(r, 0.0, -r - h);
  const PulleyKinematics k = pulley.evaluate(p);
  EXPECT_NEAR(k.wrap, kPi / 2, 1e-15);
  EXPECT_LT((k.centre - Eigen::Vector3d(0, 0, -r)).norm(), 1e-16);
  EXPECT_LT((k.leave_point - Eigen::Vector3d(r, 0, -r)).norm(), 1e-15);
  EXPECT_NEAR(k.free_length, h, 1e-15);
  EXPECT_NEAR(k.length, r * kPi / 2 + h, 1e-15);
  EXPECT_LT((k.direction - Eigen::Vector3d(0, 0, -1)).norm(), 1e-15);
}

TEST_F(InPlaneByHand, BehindTheBottomPointWrapsHalfATurn) {
  const Eigen::Vector3d p(-h, 0.0, -2 * r);
  const PulleyKinematics k = pulley.evaluate(p);
  EXPECT_NEAR(k.wrap, kPi, 1e-15);
  EXPECT_LT((k.leave_point - Eigen::Vector3d(0, 0, -2 * r)).norm(), 1e-15);
  EXPECT_NEAR(k.free_length, h, 1e-15);
  EXPECT_NEAR(k.length, r * kPi + h, 1e-15);
}

TEST_F(InPlaneByHand, TwoRadiiBelowTheCentreWrapsOneHundredTwentyDegrees) {
  // From a point 2 r below the centre the tangents touch 60 deg either side of the downward
  // direction (cos = r / 2r); the cable, coming over the top towards +x, takes the +x one.
  const Eigen::Vector3d p(0.0, 0.0, -3 * r);
  const PulleyKinematics k = pulley.evaluate(p);
  EXPECT_NEAR(k.wrap, 2 * kPi / 3, 1e-15);
  EXPECT_LT((k.leave_point - Eigen::Vector3d(r * std::sqrt(3.0) / 2, 0, -1.5 * r)).norm(), 1e-15);
  EXPECT_NEAR(k.free_length, std::sqrt(3.0) * r, 1e-15);
  // Reference +y, axis +x: the swivel is measured towards +z, and p is straight below.
  EXPECT_NEAR(k.swivel, -kPi / 2, 1e-15);
}

TEST(SwivelPulley, SwivelsOfNinetyAndOneEightyDegrees) {
  // Axis +z, the cable runs down the axis (s = -z) into A; reference +x, so +y is 90 deg.
  const double r = 0.025, h = 1.3;
  const Eigen::Vector3d A(0.4, -0.2, 2.0);
  const SwivelPulley pulley(A, Eigen::Vector3d::UnitZ(), -Eigen::Vector3d::UnitZ(),
                            Eigen::Vector3d::UnitX(), r);
  struct Case {
    Eigen::Vector3d out;  // horizontal direction of the cable's leaving
    double swivel;
  };
  for (const Case& c :
       {Case{Eigen::Vector3d::UnitY(), kPi / 2}, Case{-Eigen::Vector3d::UnitY(), -kPi / 2},
        Case{-Eigen::Vector3d::UnitX(), kPi}, Case{Eigen::Vector3d::UnitX(), 0}}) {
    // The cable leaves horizontally from the circle's lowest point after a quarter turn.
    const Eigen::Vector3d leave = A + r * c.out - r * Eigen::Vector3d::UnitZ();
    const PulleyKinematics k = pulley.evaluate(leave + h * c.out);
    EXPECT_NEAR(k.swivel, c.swivel, 1e-15);
    EXPECT_LT((k.centre - (A + r * c.out)).norm(), 1e-15);
    EXPECT_NEAR(k.wrap, kPi / 2, 1e-15);
    EXPECT_LT((k.leave_point - leave).norm(), 1e-15);
    EXPECT_NEAR(k.free_length, h, 1e-14);
    EXPECT_LT((k.direction - c.out).norm(), 1e-15);
  }
}

TEST(SwivelPulley, ZeroRadiusIsThePointModelExactly) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 100; ++trial) {
    const Config c = random_config(rng);
    const SwivelPulley& pl = c.pulley;
    const SwivelPulley point(pl.entry_point(), pl.axis(), pl.entry_tangent(), pl.reference(), 0.0);
    const PulleyKinematics k = point.evaluate(c.p);
    const Eigen::Vector3d v = c.p - pl.entry_point();
    EXPECT_EQ(k.length, v.norm());
    EXPECT_EQ(k.free_length, v.norm());
    EXPECT_TRUE(k.direction == v / v.norm());
    EXPECT_TRUE(k.dlength_dp == v / v.norm());
    const Eigen::Vector3d e = v / v.norm();
    EXPECT_LT(
        (k.ddirection_dp - (Eigen::Matrix3d::Identity() - e * e.transpose()) / v.norm()).norm(),
        1e-15);
    EXPECT_TRUE(k.leave_point == pl.entry_point());
    EXPECT_TRUE(k.centre == pl.entry_point());
    // The wrap of a point pulley is the cable's deflection from the entry tangent.
    EXPECT_NEAR(k.wrap, std::acos(pl.entry_tangent().dot(v.normalized())), 1e-7);
  }
}

TEST(SwivelPulley, TinyRadiusIsContinuousWithThePointModel) {
  std::mt19937 rng(8);
  const double tiny = 1e-9;
  for (int trial = 0; trial < 100; ++trial) {
    const Config c = random_config(rng);
    const SwivelPulley& pl = c.pulley;
    const PulleyKinematics k0 =
        SwivelPulley(pl.entry_point(), pl.axis(), pl.entry_tangent(), pl.reference(), 0.0)
            .evaluate(c.p);
    const PulleyKinematics k =
        SwivelPulley(pl.entry_point(), pl.axis(), pl.entry_tangent(), pl.reference(), tiny)
            .evaluate(c.p);
    // The differences are first order in r_p (distances 0.2-3 m, off the axis by >= 5 cm).
    EXPECT_LT(std::abs(k.length - k0.length), 10 * tiny) << trial;
    EXPECT_LT((k.leave_point - k0.leave_point).norm(), 3 * tiny) << trial;
    EXPECT_LT((k.direction - k0.direction).norm(), 100 * tiny) << trial;
    EXPECT_LT(std::abs(k.wrap - k0.wrap), 100 * tiny) << trial;
    EXPECT_LT((k.dwrap_dp - k0.dwrap_dp).norm(), 1e4 * tiny) << trial;
    EXPECT_EQ(k.swivel, k0.swivel);
  }
}

TEST(SwivelPulley, DerivativesMatchCentralDifferences) {
  std::mt19937 rng(99);
  const double step = 1e-6;
  for (int trial = 0; trial < 200; ++trial) {
    const Config c = random_config(rng);
    const PulleyKinematics k = c.pulley.evaluate(c.p);
    Eigen::Vector3d dl, dg, db;
    Eigen::Matrix3d de;
    for (int i = 0; i < 3; ++i) {
      const Eigen::Vector3d e = step * Eigen::Vector3d::Unit(i);
      const PulleyKinematics kp = c.pulley.evaluate(c.p + e), km = c.pulley.evaluate(c.p - e);
      dl(i) = (kp.length - km.length) / (2 * step);
      dg(i) = wrapped(kp.swivel - km.swivel) / (2 * step);
      db(i) = (kp.wrap - km.wrap) / (2 * step);
      de.col(i) = (kp.direction - km.direction) / (2 * step);
    }
    // dl/dp is the free segment's unit direction (the leave point's motion along the circle
    // does not change the length to first order): the finite difference proves it.
    EXPECT_LT((dl - k.direction).norm(), 1e-8) << trial;
    EXPECT_LT((dl - k.dlength_dp).norm(), 1e-8) << trial;
    EXPECT_LT((dg - k.dswivel_dp).norm(), 1e-7 * (1 + k.dswivel_dp.norm())) << trial;
    EXPECT_LT((db - k.dwrap_dp).norm(), 1e-7 * (1 + k.dwrap_dp.norm())) << trial;
    // The direction's derivative (the Jacobian's rate), and that it is the Hessian of l.
    EXPECT_LT((de - k.ddirection_dp).norm(), 1e-7 * (1 + k.ddirection_dp.norm())) << trial;
    EXPECT_LT((k.ddirection_dp - k.ddirection_dp.transpose()).norm(),
              1e-12 * k.ddirection_dp.norm());
  }
}

TEST(SwivelPulley, RatesMatchFiniteDifferencesInTime) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  const double dt = 1e-6;
  for (int trial = 0; trial < 20; ++trial) {
    const Config c = random_config(rng);
    const Eigen::Vector3d b(uni(rng), uni(rng), uni(rng)), w(uni(rng), uni(rng), uni(rng));
    // A smooth motion of 1-2 cm amplitude through the random configuration.
    auto p_of = [&](double t) -> Eigen::Vector3d {
      return c.p + 0.02 * Eigen::Vector3d(std::sin(3 * t + b.x()) - std::sin(b.x()),
                                          std::sin(2 * t + b.y()) - std::sin(b.y()),
                                          t * t * w.z() + t * w.x());
    };
    auto v_of = [&](double t) -> Eigen::Vector3d {
      return 0.02 * Eigen::Vector3d(3 * std::cos(3 * t + b.x()), 2 * std::cos(2 * t + b.y()),
                                    2 * t * w.z() + w.x());
    };
    for (double t = 0.0; t <= 0.5; t += 0.1) {
      const PulleyKinematics k = c.pulley.evaluate(p_of(t));
      const PulleyKinematics kp = c.pulley.evaluate(p_of(t + dt));
      const PulleyKinematics km = c.pulley.evaluate(p_of(t - dt));
      const Eigen::Vector3d v = v_of(t);
      EXPECT_NEAR(k.dlength_dp.dot(v), (kp.length - km.length) / (2 * dt), 1e-8) << trial;
      // The rate of the Jacobian row dl/dp = e.
      EXPECT_LT((k.ddirection_dp * v - (kp.direction - km.direction) / (2 * dt)).norm(),
                1e-7 * (1 + (k.ddirection_dp * v).norm()))
          << trial;
      const double swivel_rate = k.dswivel_dp.dot(v);
      EXPECT_NEAR(swivel_rate, wrapped(kp.swivel - km.swivel) / (2 * dt),
                  1e-7 * (1 + std::abs(swivel_rate)))
          << trial;
      const double wrap_rate = k.dwrap_dp.dot(v);
      EXPECT_NEAR(wrap_rate, (kp.wrap - km.wrap) / (2 * dt), 1e-7 * (1 + std::abs(wrap_rate)))
          << trial;
    }
  }
}

template <class Error, class F>
std::string message_of(F f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "no exception";
  return "";
}

TEST(SwivelPulley, PoseOnTheSwivelAxisIsAPoseError) {
  const SwivelPulley pulley(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(),
                            -Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX(), 0.02);
  for (const double r : {0.02, 0.0}) {
    const SwivelPulley pl(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(),
                          -Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX(), r);
    const std::string what =
        message_of<PulleyPoseError>([&] { pl.evaluate(Eigen::Vector3d(0, 0, -1.5)); });
    EXPECT_NE(what.find("0 m from the swivel axis"), std::string::npos) << what;
    EXPECT_NE(what.find("limit"), std::string::npos) << what;
  }
  // Just off the axis is fine, and far enough off the length is continuous with it.
  const PulleyKinematics k = pulley.evaluate(Eigen::Vector3d(1e-9, 0, -1.5));
  EXPECT_NEAR(k.length, 1.5, 1e-8);
}

TEST(SwivelPulley, PoseInsideOrOnTheCircleIsAPoseError) {
  const double r = 0.02;
  const SwivelPulley pulley(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(),
                            -Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX(), r);
  // The centre is at (r, 0, 0) for p in the +x half plane: inside, and on the circle.
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(r, 0, -0.5 * r), Eigen::Vector3d(2 * r, 0, 0)}) {
    const std::string what = message_of<PulleyPoseError>([&] { pulley.evaluate(p); });
    EXPECT_NE(what.find("inside or on the pulley circle"), std::string::npos) << what;
    EXPECT_NE(what.find("limit > 0.02 m"), std::string::npos) << what;
  }
  const std::string what =
      message_of<PulleyPoseError>([&] { pulley.evaluate(Eigen::Vector3d(r, 0, -0.5 * r)); });
  EXPECT_NE(what.find("0.01 m from the pulley centre"), std::string::npos) << what;
}

TEST(SwivelPulley, BadArgumentsNameTheArgument) {
  const Eigen::Vector3d o = Eigen::Vector3d::Zero(), z = Eigen::Vector3d::UnitZ(),
                        x = Eigen::Vector3d::UnitX();
  const double nan = std::nan("");
  auto expect = [](auto make, const std::string& word) {
    const std::string what = message_of<std::invalid_argument>(make);
    EXPECT_NE(what.find(word), std::string::npos) << what;
  };
  expect([&] { SwivelPulley(Eigen::Vector3d(nan, 0, 0), z, z, x, 0.01); }, "entry_point");
  expect([&] { SwivelPulley(o, 1.01 * z, z, x, 0.01); }, "axis must be a unit vector");
  expect([&] { SwivelPulley(o, z, 2.0 * z, x, 0.01); }, "entry_tangent must be a unit");
  expect([&] { SwivelPulley(o, z, x, x, 0.01); }, "entry_tangent must be +axis or -axis");
  expect([&] { SwivelPulley(o, z, z, 0.5 * x, 0.01); }, "reference must be a unit");
  expect([&] { SwivelPulley(o, z, z, z, 0.01); }, "reference must be normal");
  expect([&] { SwivelPulley(o, z, z, x, -0.01); }, "radius must be finite and >= 0 m, got -0.01");
  expect([&] { SwivelPulley(o, z, z, x, nan); }, "radius");
  expect([&] { SwivelPulley(o, z, z, x, 0.01).evaluate(Eigen::Vector3d(1, nan, 0)); }, "p must");
}

}  // namespace
}  // namespace cablerobot
