// segment_segment_distance against an independent minimisation and closed-form cases.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include "cablerobot/model/segment_distance.hpp"

namespace cablerobot {
namespace {

using Eigen::Vector3d;

// Independent reference: ||p(s) - q(u)||^2 is a convex quadratic on the unit square, so its
// minimum is at the interior stationary point or on one of the four edges; each edge is a
// 1-D convex quadratic minimised by clamping its vertex. Also checked on a dense grid.
double point_segment(const Vector3d& x, const Vector3d& a, const Vector3d& b) {
  const Vector3d d = b - a;
  const double len2 = d.squaredNorm();
  const double t = len2 > 0 ? std::clamp((x - a).dot(d) / len2, 0.0, 1.0) : 0.0;
  return (a + t * d - x).norm();
}

double reference_distance(const Vector3d& p0, const Vector3d& p1, const Vector3d& q0,
                          const Vector3d& q1) {
  double best = std::min({point_segment(p0, q0, q1), point_segment(p1, q0, q1),
                          point_segment(q0, p0, p1), point_segment(q1, p0, p1)});
  const Vector3d d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  Eigen::Matrix2d H;
  H << d1.dot(d1), -d1.dot(d2), -d1.dot(d2), d2.dot(d2);
  const Eigen::Vector2d g(-d1.dot(r), d2.dot(r));
  if (std::abs(H.determinant()) > 1e-12 * H.norm() * H.norm()) {
    const Eigen::Vector2d su = H.inverse() * g;
    if (su(0) >= 0 && su(0) <= 1 && su(1) >= 0 && su(1) <= 1)
      best = std::min(best, ((p0 + su(0) * d1) - (q0 + su(1) * d2)).norm());
  }
  return best;
}

double grid_distance(const Vector3d& p0, const Vector3d& p1, const Vector3d& q0, const Vector3d& q1,
                     int n) {
  double best = 1e300;
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j) {
      const double s = double(i) / n, u = double(j) / n;
      best = std::min(best, ((p0 + s * (p1 - p0)) - (q0 + u * (q1 - q0))).norm());
    }
  return best;
}

TEST(SegmentDistance, RandomSegmentsMatchTheReference) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> coord(-1.0, 1.0);
  auto random_point = [&] { return Vector3d(coord(rng), coord(rng), coord(rng)); };
  for (int trial = 0; trial < 2000; ++trial) {
    const Vector3d p0 = random_point(), p1 = random_point(), q0 = random_point(),
                   q1 = random_point();
    const SegmentDistance d = segment_segment_distance(p0, p1, q0, q1);
    EXPECT_NEAR(d.distance, reference_distance(p0, p1, q0, q1), 1e-12) << trial;
    EXPECT_GE(d.s, 0.0);
    EXPECT_LE(d.s, 1.0);
    EXPECT_GE(d.u, 0.0);
    EXPECT_LE(d.u, 1.0);
    // The returned parameters realise the distance.
    EXPECT_NEAR(((p0 + d.s * (p1 - p0)) - (q0 + d.u * (q1 - q0))).norm(), d.distance, 1e-14);
    if (trial < 50) EXPECT_LE(d.distance, grid_distance(p0, p1, q0, q1, 200) + 1e-15);
  }
}

TEST(SegmentDistance, ClosedFormCases) {
  // Crossing segments in the z = 0 plane, one lifted by 0.3: distance 0.3 at the middles.
  SegmentDistance d = segment_segment_distance(Vector3d(-1, 0, 0), Vector3d(1, 0, 0),
                                               Vector3d(0, -1, 0.3), Vector3d(0, 1, 0.3));
  EXPECT_NEAR(d.distance, 0.3, 1e-15);
  EXPECT_NEAR(d.s, 0.5, 1e-15);
  EXPECT_NEAR(d.u, 0.5, 1e-15);
  // Segments p0-p1, q0-q1 and their distance: exactly crossing (zero); parallel and
  // overlapping (the perpendicular distance); anti-aligned; collinear and disjoint (the gap
  // between the ends); parallel, not overlapping (end to end).
  struct Case {
    const char* what;
    Vector3d p0, p1, q0, q1;
    double distance;
  };
  const Case cases[] = {
      {"crossing", {-1, 0, 0}, {1, 0, 0}, {0, -1, 0}, {0, 1, 0}, 0.0},
      {"parallel", {0, 0, 0}, {2, 0, 0}, {1, 0.002, 0}, {3, 0.002, 0}, 0.002},
      {"anti-aligned", {0, 0, 0}, {2, 0, 0}, {3, 0, 0.5}, {1, 0, 0.5}, 0.5},
      {"collinear", {0, 0, 0}, {1, 0, 0}, {1.5, 0, 0}, {4, 0, 0}, 0.5},
      {"end to end", {0, 0, 0}, {1, 0, 0}, {2, 1, 0}, {3, 1, 0}, std::sqrt(2.0)},
  };
  for (const Case& c : cases) {
    EXPECT_NEAR(segment_segment_distance(c.p0, c.p1, c.q0, c.q1).distance, c.distance, 1e-15)
        << c.what;
  }
  // Degenerate: point to segment, and point to point.
  d = segment_segment_distance(Vector3d(0.5, 1, 0), Vector3d(0.5, 1, 0), Vector3d(0, 0, 0),
                               Vector3d(1, 0, 0));
  EXPECT_NEAR(d.distance, 1.0, 1e-15);
  EXPECT_NEAR(d.u, 0.5, 1e-15);
  d = segment_segment_distance(Vector3d(1, 2, 3), Vector3d(1, 2, 3), Vector3d(1, 2, 5),
                               Vector3d(1, 2, 5));
  EXPECT_NEAR(d.distance, 2.0, 1e-15);
  // Nearly parallel long cables (the case that breaks naive formulas).
  d = segment_segment_distance(Vector3d(0, 0, 0), Vector3d(0.68, 0, -0.45), Vector3d(0, 0.001, 0),
                               Vector3d(0.68, 0.001 + 1e-12, -0.45));
  EXPECT_NEAR(d.distance, 0.001, 1e-12);
}

}  // namespace
}  // namespace cablerobot
