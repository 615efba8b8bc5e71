// RetimedTrajectory: a path X(s) with s'' constant between grid points. The grid times
// against the closed form of constant acceleration, derivatives against finite differences,
// the uniform circle against the paper's circle, and the argument errors.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <stdexcept>

#include "cablerobot/trajectory/retimed_trajectory.hpp"
#include "cablerobot/trajectory/trajectory.hpp"

namespace cablerobot {
namespace {

using Eigen::VectorXd;

TrajectoryPtr uniform_circle() {
  CirclePathSettings c;
  c.duration = 1.0;
  c.uniform = true;
  return std::make_shared<CirclePath>(c);
}

TEST(RetimedTrajectory, UniformCircleHasConstantSpeedAndIsOnThePapersCircle) {
  CirclePathSettings paper;
  const CirclePath rest(paper);
  CirclePathSettings c = paper;
  c.uniform = true;
  const CirclePath uniform(c);
  VectorXd X(6), Xd(6), Xdd(6), Y(6), Yd(6), Ydd(6);
  for (double t : {0.0, 3.0, 7.5, 12.0, 19.0}) {
    uniform.evaluate(t, X, Xd, Xdd);
    EXPECT_NEAR(Xd.head<2>().norm(), 2.0 * M_PI * c.radius / c.duration, 1e-15);
    // the paper's circle passes through the same point when its angle is the same
    const double theta = 2.0 * M_PI * t / c.duration;
    const double tp = theta <= M_PI
                          ? c.duration * std::sqrt(theta / (4.0 * M_PI))
                          : c.duration * (1.0 - std::sqrt((2.0 * M_PI - theta) / (4.0 * M_PI)));
    rest.evaluate(tp, Y, Yd, Ydd);
    EXPECT_LT((X - Y).lpNorm<Eigen::Infinity>(), 1e-12) << t;
  }
  EXPECT_TRUE(uniform.breakpoints().empty());
}

TEST(RetimedTrajectory, TimesAndDerivativesOfPiecewiseConstantAcceleration) {
  const VectorXd s = VectorXd::LinSpaced(5, 0.0, 1.0);
  VectorXd v(5);
  v << 0.0, 0.4, 0.5, 0.3, 0.0;
  const RetimedTrajectory r(uniform_circle(), s, v);
  // interval times 2 ds / (v_i + v_{i+1})
  double t = 0.0;
  for (int i = 0; i < 4; ++i) {
    t += 2.0 * 0.25 / (v(i) + v(i + 1));
    EXPECT_NEAR(r.times()(i + 1), t, 1e-15);
    EXPECT_NEAR(r.accelerations()(i), (v(i + 1) * v(i + 1) - v(i) * v(i)) / 0.5, 1e-15);
  }
  EXPECT_NEAR(r.duration(), t, 1e-15);
  EXPECT_EQ(r.breakpoints().size(), 3u);
  // s(t) reaches every grid point at its time with its speed
  for (int i = 0; i < 5; ++i) {
    double si = 0, sd = 0, sdd = 0;
    r.parameter(r.times()(i), si, sd, sdd);
    EXPECT_NEAR(si, s(i), 1e-12);
    EXPECT_NEAR(sd, v(i), 1e-12);
  }
  // X_d' and X_d'' against central differences inside the intervals
  VectorXd X(6), Xd(6), Xdd(6), Xp(6), Xdp(6), Xddp(6), Xm(6), Xdm(6), Xddm(6);
  const double h = 1e-6;
  for (int i = 0; i < 4; ++i) {
    const double tm = 0.5 * (r.times()(i) + r.times()(i + 1));
    r.evaluate(tm, X, Xd, Xdd);
    r.evaluate(tm + h, Xp, Xdp, Xddp);
    r.evaluate(tm - h, Xm, Xdm, Xddm);
    EXPECT_LT(((Xp - Xm) / (2 * h) - Xd).lpNorm<Eigen::Infinity>(), 1e-8);
    EXPECT_LT(((Xdp - Xdm) / (2 * h) - Xdd).lpNorm<Eigen::Infinity>(), 1e-6);
  }
}

TEST(RetimedTrajectory, RefusesBadGrids) {
  const VectorXd s = VectorXd::LinSpaced(3, 0.0, 1.0);
  VectorXd zeros = VectorXd::Zero(3), neg(3), ok(3);
  neg << 0.0, -1.0, 0.0;
  ok << 0.0, 1.0, 0.0;
  EXPECT_THROW(RetimedTrajectory(nullptr, s, ok), std::invalid_argument);
  EXPECT_THROW(RetimedTrajectory(uniform_circle(), s, zeros), std::invalid_argument);
  EXPECT_THROW(RetimedTrajectory(uniform_circle(), s, neg), std::invalid_argument);
  EXPECT_THROW(RetimedTrajectory(uniform_circle(), VectorXd::LinSpaced(3, 0.0, 2.0), ok),
               std::invalid_argument);
  VectorXd back(3);
  back << 0.0, 0.6, 0.5;
  EXPECT_THROW(RetimedTrajectory(uniform_circle(), back, ok), std::invalid_argument);
}

}  // namespace
}  // namespace cablerobot
