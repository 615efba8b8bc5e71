// Trajectories: the paper's formulas literally, analytic derivatives against finite
// differences, spline interpolation properties, the CSV reader and its errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>

#include "cablerobot/trajectory/trajectory.hpp"
#include "temp_path.hpp"

namespace cablerobot {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

struct Motion {
  VectorXd X, Xd, Xdd;
};

Motion at(const Trajectory& trajectory, double t) {
  const int n = trajectory.num_coordinates();
  Motion m{VectorXd(n), VectorXd(n), VectorXd(n)};
  trajectory.evaluate(t, m.X, m.Xd, m.Xdd);
  return m;
}

// Central differences of X and X' against the analytic X' and X''.
void expect_consistent_derivatives(const Trajectory& trajectory, double t, double tol) {
  const double h = 1e-5;
  const Motion plus = at(trajectory, t + h), minus = at(trajectory, t - h),
               here = at(trajectory, t);
  EXPECT_LT(((plus.X - minus.X) / (2 * h) - here.Xd).lpNorm<Eigen::Infinity>(), tol) << "t = " << t;
  EXPECT_LT(((plus.Xd - minus.Xd) / (2 * h) - here.Xdd).lpNorm<Eigen::Infinity>(), tol)
      << "t = " << t;
}

TEST(CirclePath, IsThePapersEquations29And30) {
  CirclePathSettings settings;
  settings.rotation_amplitude = 0.03;
  const CirclePath path(settings);
  EXPECT_EQ(path.duration(), 20.0);
  for (double t : {0.0, 1.3, 4.0, 7.77, 9.99, 10.0, 10.01, 12.5, 16.0, 19.9, 20.0}) {
    const Motion m = at(path, t);
    // Written out exactly as in the paper (Eq. 29 for t <= 10 s, Eq. 30 after).
    const double x = (t <= 10) ? 0.05 * std::cos(M_PI * t * t / 100)
                               : 0.05 * std::cos(M_PI * (t - 20) * (t - 20) / 100);
    const double y = (t <= 10) ? 0.05 * std::sin(M_PI * t * t / 100)
                               : -0.05 * std::sin(M_PI * (t - 20) * (t - 20) / 100);
    EXPECT_NEAR(m.X(0), x, 1e-15) << t;
    EXPECT_NEAR(m.X(1), y, 1e-15) << t;
    EXPECT_EQ(m.X(2), -0.45);
    EXPECT_NEAR(m.X(3), 0.03 * std::sin(M_PI * t / 2), 1e-15) << t;
    EXPECT_EQ(m.X(4), 0.0);
    EXPECT_EQ(m.X(5), 0.0);
    if (t > 0.01 && t < 19.99 && std::abs(t - 10) > 0.01)
      expect_consistent_derivatives(path, t, 1e-8);
  }
}

TEST(CirclePath, StartsAndEndsAtRestWithOneFullTurnAndAnAccelerationJumpInTheMiddle) {
  const CirclePath path(CirclePathSettings{});
  const Motion start = at(path, 0.0), end = at(path, 20.0);
  EXPECT_NEAR(start.Xd.norm(), 0.0, 1e-15);
  EXPECT_NEAR(end.Xd.norm(), 0.0, 1e-15);
  EXPECT_NEAR((start.X - end.X).norm(), 0.0, 1e-15);
  // Constant angular acceleration pi/50 rad/s^2, then the same deceleration: at rest the
  // acceleration is tangential, |X''| = r pi / 50.
  EXPECT_NEAR(start.Xdd.head<3>().norm(), 0.05 * M_PI / 50, 1e-15);
  // X and X' continuous at t = 10 s; the tangential part of X'' flips sign there.
  const Motion before = at(path, 10.0 - 1e-9), after = at(path, 10.0 + 1e-9);
  EXPECT_LT((before.X - after.X).norm(), 1e-10);
  EXPECT_LT((before.Xd - after.Xd).norm(), 1e-9);
  EXPECT_NEAR(before.Xdd(1), -0.05 * M_PI / 50, 1e-9);
  EXPECT_NEAR(after.Xdd(1), 0.05 * M_PI / 50, 1e-9);
  ASSERT_EQ(path.breakpoints().size(), 1u);
  EXPECT_EQ(path.breakpoints()[0], 10.0);
  // Halfway round at t = 10 s: the point opposite the start.
  EXPECT_NEAR(at(path, 10.0).X(0), -0.05, 1e-15);
  // A duration of 10 s is the same path twice as fast.
  CirclePathSettings fast;
  fast.duration = 10.0;
  const CirclePath quick(fast);
  EXPECT_NEAR((at(quick, 2.5).X - at(path, 5.0).X).norm(), 0.0, 1e-15);
  EXPECT_NEAR((at(quick, 2.5).Xd - 2.0 * at(path, 5.0).Xd).norm(), 0.0, 1e-15);
}

TEST(CirclePath, RejectsBadSettings) {
  CirclePathSettings s;
  s.duration = 0.0;
  EXPECT_THROW(CirclePath{s}, std::invalid_argument);
  s = CirclePathSettings{};
  s.radius = std::nan("");
  EXPECT_THROW(CirclePath{s}, std::invalid_argument);
}

TEST(Trajectories, FollowFixedAndStackedCompose) {
  auto circle = std::make_shared<CirclePath>(CirclePathSettings{});
  auto follow = std::make_shared<FollowHorizontal>(circle, 0.5, Eigen::Vector3d(0.01, -0.02, -0.3));
  Eigen::Matrix<double, 6, 1> pose;
  pose << 0.0, 0.0, -0.2, 0.0, 0.0, 0.0;
  auto fixed = std::make_shared<FixedPose>(pose, 20.0);
  const StackedTrajectory stacked({follow, circle});
  EXPECT_EQ(stacked.num_coordinates(), 12);
  EXPECT_EQ(stacked.breakpoints(), std::vector<double>({10.0}));
  for (double t : {0.5, 3.0, 12.0}) {
    const Motion m = at(stacked, t), c = at(*circle, t);
    EXPECT_NEAR(m.X(0), 0.5 * c.X(0) + 0.01, 1e-15);
    EXPECT_NEAR(m.X(1), 0.5 * c.X(1) - 0.02, 1e-15);
    EXPECT_EQ(m.X(2), -0.3);
    EXPECT_NEAR(m.Xd(1), 0.5 * c.Xd(1), 1e-15);
    EXPECT_NEAR(m.Xdd(0), 0.5 * c.Xdd(0), 1e-15);
    EXPECT_EQ(m.X.segment<3>(3).norm(), 0.0);
    EXPECT_EQ((m.X.tail(6) - c.X).norm(), 0.0);
    expect_consistent_derivatives(stacked, t, 1e-8);
    const Motion f = at(*fixed, t);
    EXPECT_EQ(f.X, pose);
    EXPECT_EQ(f.Xd.norm() + f.Xdd.norm(), 0.0);
  }
  VectorXd wrong(5), ok(12);
  EXPECT_THROW(stacked.evaluate(1.0, wrong, ok, ok), std::invalid_argument);
  EXPECT_THROW(StackedTrajectory({}), std::invalid_argument);
  EXPECT_THROW(FollowHorizontal(nullptr, 1.0, Eigen::Vector3d::Zero()), std::invalid_argument);
  EXPECT_THROW(FollowHorizontal(
                   std::make_shared<StackedTrajectory>(std::vector<TrajectoryPtr>{circle, circle}),
                   1.0, Eigen::Vector3d::Zero()),
               std::invalid_argument);
}

TEST(SplineTrajectory, InterpolatesWithC2ContinuityAndAccurateDerivatives) {
  // x0 = sin(2 pi t) (zero curvature at both ends: the natural spline's exact boundary),
  // x1 = 2 - 3 t (linear: reproduced exactly), on a non-uniform grid.
  const int N = 151;
  VectorXd t(N);
  for (int i = 0; i < N; ++i) {
    const double u = double(i) / (N - 1);
    t(i) = u + 0.02 * std::sin(2 * M_PI * u) / (2 * M_PI);  // still increasing
  }
  t(0) = 0.0;
  MatrixXd X(N, 2);
  for (int i = 0; i < N; ++i) X.row(i) << std::sin(2 * M_PI * t(i)), 2.0 - 3.0 * t(i);
  const SplineTrajectory spline(t, X);
  EXPECT_EQ(spline.num_coordinates(), 2);
  EXPECT_DOUBLE_EQ(spline.duration(), t(N - 1));
  for (int i = 0; i < N; ++i)
    EXPECT_NEAR((at(spline, t(i)).X - X.row(i).transpose()).norm(), 0.0, 1e-14);
  double worst[3] = {0, 0, 0};
  for (double s = 0.0; s <= 1.0; s += 0.00371) {
    const Motion m = at(spline, s);
    const double w = 2 * M_PI;
    worst[0] = std::max(worst[0], std::abs(m.X(0) - std::sin(w * s)));
    worst[1] = std::max(worst[1], std::abs(m.Xd(0) - w * std::cos(w * s)));
    worst[2] = std::max(worst[2], std::abs(m.Xdd(0) + w * w * std::sin(w * s)));
    EXPECT_NEAR(m.X(1), 2.0 - 3.0 * s, 1e-13);
    EXPECT_NEAR(m.Xd(1), -3.0, 1e-11);
    EXPECT_NEAR(m.Xdd(1), 0.0, 1e-9);
    if (s > 1e-4 && s < 1 - 1e-4) expect_consistent_derivatives(spline, s, 1e-6);
  }
  EXPECT_LT(worst[0], 1e-7);  // O(h^4)
  EXPECT_LT(worst[1], 1e-4);  // O(h^3)
  EXPECT_LT(worst[2], 2e-2);  // O(h^2)
  // X'' continuous across a knot.
  const Motion left = at(spline, t(40) - 1e-12), right = at(spline, t(40) + 1e-12);
  EXPECT_NEAR(left.Xdd(0), right.Xdd(0), 1e-8);
  EXPECT_NEAR(at(spline, 0.0).Xdd(0), 0.0, 1e-12);  // natural ends
}

TEST(SplineTrajectory, ClampedSplineStartsAndEndsAtRestAndIsExactForSuchCubics) {
  // 3 s^2 - 2 s^3 has zero slope at both ends: the clamped spline reproduces it exactly.
  const int N = 7;
  VectorXd t(N);
  t << 0.0, 0.1, 0.35, 0.4, 0.7, 0.9, 1.0;
  MatrixXd X(N, 1);
  for (int i = 0; i < N; ++i) X(i, 0) = 3 * t(i) * t(i) - 2 * t(i) * t(i) * t(i);
  const SplineTrajectory spline(t, X, SplineBoundary::kClamped);
  for (double s = 0.0; s <= 1.0; s += 0.013) {
    const Motion m = at(spline, s);
    EXPECT_NEAR(m.X(0), 3 * s * s - 2 * s * s * s, 1e-14);
    EXPECT_NEAR(m.Xd(0), 6 * s - 6 * s * s, 1e-13);
    EXPECT_NEAR(m.Xdd(0), 6 - 12 * s, 1e-12);
  }
  EXPECT_NEAR(at(spline, 0.0).Xd(0), 0.0, 1e-14);
  EXPECT_NEAR(at(spline, 1.0).Xd(0), 0.0, 1e-14);
}

TEST(SplineTrajectory, RejectsBadSamples) {
  VectorXd t(3);
  t << 0.0, 1.0, 1.0;
  EXPECT_THROW(SplineTrajectory(t, MatrixXd::Zero(3, 2)), std::invalid_argument);
  t << 0.5, 1.0, 2.0;
  EXPECT_THROW(SplineTrajectory(t, MatrixXd::Zero(3, 2)), std::invalid_argument);
  t << 0.0, 1.0, 2.0;
  EXPECT_THROW(SplineTrajectory(t, MatrixXd::Zero(4, 2)), std::invalid_argument);
  EXPECT_THROW(SplineTrajectory(t.head(1), MatrixXd::Zero(1, 2)), std::invalid_argument);
  MatrixXd bad = MatrixXd::Zero(3, 2);
  bad(1, 1) = INFINITY;
  EXPECT_THROW(SplineTrajectory(t, bad), std::invalid_argument);
  EXPECT_THROW(parse_spline_boundary("cubic"), std::invalid_argument);
  EXPECT_EQ(parse_spline_boundary("clamped"), SplineBoundary::kClamped);
}

std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = unique_temp_path(name);
  std::ofstream(path) << text;
  return path;
}

TEST(ReadTrajectoryCsv, ReadsHeaderCommentsAndRows) {
  const std::string path = write_temp("cablerobot_traj_ok.csv",
                                      "# a comment\n"
                                      "t, x, y\n"
                                      "0, 1.0, 2.0\n"
                                      "\n"
                                      "0.5, 1.5, 2.5\n"
                                      "1.0e0, 2.0, 3.0\r\n");
  const auto trajectory = read_trajectory_csv(path, SplineBoundary::kNatural);
  EXPECT_EQ(trajectory->num_coordinates(), 2);
  EXPECT_EQ(trajectory->duration(), 1.0);
  const Motion m = at(*trajectory, 0.25);
  EXPECT_NEAR(m.X(0), 1.25, 1e-15);
  EXPECT_NEAR(m.Xd(1), 1.0, 1e-14);
  std::remove(path.c_str());
}

TEST(ReadTrajectoryCsv, ErrorsNameTheFileAndLine) {
  auto expect_error = [](const std::string& text, const std::string& expected) {
    const std::string path = write_temp("cablerobot_traj_bad.csv", text);
    try {
      read_trajectory_csv(path, SplineBoundary::kNatural);
      ADD_FAILURE() << "no error for: " << text;
    } catch (const std::invalid_argument& error) {
      EXPECT_NE(std::string(error.what()).find(expected), std::string::npos) << error.what();
    }
    std::remove(path.c_str());
  };
  expect_error("0, 1\n1, 2, 3\n", ":2: 3 columns, expected 2");
  expect_error("t,x\n0, 1\n1, abc\n", ":3: 'abc' is not a number");
  expect_error("0, 1\n", "at least 2 rows");
  expect_error("0.1, 1\n1, 2\n", "t must start at 0");
  EXPECT_THROW(read_trajectory_csv("/nonexistent/file.csv", SplineBoundary::kNatural),
               std::invalid_argument);
}

}  // namespace
}  // namespace cablerobot
