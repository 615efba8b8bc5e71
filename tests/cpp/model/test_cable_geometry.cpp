// Cable geometry: waypoint positions against the model's, cable-interference pairs and
// distances against a brute-force search.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <set>
#include <string>

#include "cablerobot/model/cable_geometry.hpp"
#include "cablerobot/model/robot_file.hpp"

namespace cablerobot {
namespace {

using Eigen::Vector3d;
using Eigen::VectorXd;

VectorXd random_pose(const Robot& robot, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  VectorXd X = robot.home();
  for (int i = 0; i < X.size(); ++i) X(i) += (i % 6 < 3 ? 0.05 : 0.3) * u(rng);
  return X;
}

TEST(CableGeometry, WaypointPositionsAreTheModels) {
  for (const std::string name : {"dual_stage", "single_stage"}) {
    const Robot robot = load_robot(name);
    CableInterference interference(robot.description());
    std::vector<Vector3d> points(interference.num_points());
    for (unsigned seed = 0; seed < 5; ++seed) {
      const VectorXd X = random_pose(robot, seed);
      waypoint_positions(robot.description(), X, points);
      const auto expected = robot.cable_points(X);
      std::size_t k = 0;
      for (const auto& cable : expected)
        for (Eigen::Index j = 0; j < cable.cols(); ++j)
          EXPECT_LT((points[k++] - cable.col(j)).norm(), 1e-14) << name << " seed " << seed;
      EXPECT_EQ(k, points.size());
    }
  }
}

TEST(CableGeometry, SegmentPairsSharingAWaypointAreNotCompared) {
  // Independent count from the waypoint labels of the robot file.
  const Robot robot = load_robot("dual_stage");
  struct Segment {
    std::string a, b;
  };
  std::vector<Segment> segments;
  for (const Cable& cable : robot.description().cables)
    for (std::size_t s = 0; s + 1 < cable.route.size(); ++s)
      segments.push_back({cable.route[s].label, cable.route[s + 1].label});
  ASSERT_EQ(segments.size(), 18u);  // 6 q cables + 6 two-segment cables
  int expected = 0;
  for (std::size_t i = 0; i < segments.size(); ++i)
    for (std::size_t j = i + 1; j < segments.size(); ++j) {
      const std::set<std::string> ends{segments[i].a, segments[i].b};
      if (!ends.count(segments[j].a) && !ends.count(segments[j].b)) ++expected;
    }
  const CableInterference interference(robot.description());
  EXPECT_EQ(interference.num_pairs(), expected);
  EXPECT_LT(interference.num_pairs(), 153);  // 18 choose 2: some pairs are left out
}

TEST(CableGeometry, ClosestPairMatchesABruteForceSearch) {
  const Robot robot = load_robot("dual_stage");
  const CableInterference interference(robot.description());
  std::vector<Vector3d> points(interference.num_points());
  for (unsigned seed = 0; seed < 3; ++seed) {
    const VectorXd X = random_pose(robot, 100 + seed);
    waypoint_positions(robot.description(), X, points);
    const CableClearance found = interference.closest(points);
    // Brute force: sample every segment at 400 points, compare all pairs of cables' segments
    // that share no waypoint label.
    const auto& cables = robot.description().cables;
    double best = 1e300;
    std::size_t offset_a = 0;
    for (std::size_t ca = 0; ca < cables.size(); ++ca) {
      std::size_t offset_b = 0;
      for (std::size_t cb = 0; cb < cables.size(); ++cb) {
        for (std::size_t sa = 0; sa + 1 < cables[ca].route.size(); ++sa)
          for (std::size_t sb = 0; sb + 1 < cables[cb].route.size(); ++sb) {
            if (ca > cb || (ca == cb && sa >= sb)) continue;
            const std::set<std::string> ends{cables[ca].route[sa].label,
                                             cables[ca].route[sa + 1].label};
            if (ends.count(cables[cb].route[sb].label) ||
                ends.count(cables[cb].route[sb + 1].label))
              continue;
            const Vector3d p0 = points[offset_a + sa], p1 = points[offset_a + sa + 1];
            const Vector3d q0 = points[offset_b + sb], q1 = points[offset_b + sb + 1];
            for (int i = 0; i <= 400; ++i)
              for (int j = 0; j <= 400; j += 1) {
                const double d =
                    ((p0 + (i / 400.0) * (p1 - p0)) - (q0 + (j / 400.0) * (q1 - q0))).norm();
                best = std::min(best, d);
              }
          }
        offset_b += cables[cb].route.size();
      }
      offset_a += cables[ca].route.size();
    }
    EXPECT_LE(found.distance, best + 1e-12);
    EXPECT_GT(found.distance, best - 2e-3);  // grid of 400 points on < 0.8 m segments
    EXPECT_LE(found.cable_a, found.cable_b);
  }
}

TEST(CableGeometry, ContactsAreEveryComparedPairNearestFirst) {
  for (const std::string name : {"dual_stage", "single_stage"}) {
    const Robot robot = load_robot(name);
    const CableInterference interference(robot.description());
    std::vector<Vector3d> points(interference.num_points());
    for (unsigned seed = 0; seed < 3; ++seed) {
      waypoint_positions(robot.description(), random_pose(robot, 200 + seed), points);
      const auto all = interference.contacts(points, std::numeric_limits<double>::infinity());
      ASSERT_EQ(static_cast<int>(all.size()), interference.num_pairs()) << name;
      const CableClearance closest = interference.closest(points);
      EXPECT_EQ(all.front().distance, closest.distance);
      EXPECT_EQ(all.front().cable_a, closest.cable_a);
      EXPECT_EQ(all.front().cable_b, closest.cable_b);
      EXPECT_EQ(all.front().segment_a, closest.segment_a);
      EXPECT_EQ(all.front().segment_b, closest.segment_b);
      // Point offset of each cable's first waypoint, to find the segments' end points.
      std::vector<int> offset{0};
      for (const Cable& cable : robot.description().cables)
        offset.push_back(offset.back() + static_cast<int>(cable.route.size()));
      for (std::size_t i = 0; i < all.size(); ++i) {
        const CableContact& c = all[i];
        if (i > 0) EXPECT_LE(all[i - 1].distance, c.distance);
        // The closest points lie on their segments and are `distance` apart.
        EXPECT_NEAR((c.point_a - c.point_b).norm(), c.distance, 1e-14);
        const Vector3d a0 = points[offset[c.cable_a] + c.segment_a];
        const Vector3d a1 = points[offset[c.cable_a] + c.segment_a + 1];
        const Vector3d b0 = points[offset[c.cable_b] + c.segment_b];
        const Vector3d b1 = points[offset[c.cable_b] + c.segment_b + 1];
        EXPECT_NEAR((c.point_a - a0).norm() + (a1 - c.point_a).norm(), (a1 - a0).norm(), 1e-12);
        EXPECT_NEAR((c.point_b - b0).norm() + (b1 - c.point_b).norm(), (b1 - b0).norm(), 1e-12);
      }
      // A threshold keeps exactly the pairs below it.
      const double threshold = all[all.size() / 2].distance;
      const auto near = interference.contacts(points, threshold);
      const auto below = std::count_if(
          all.begin(), all.end(), [&](const CableContact& c) { return c.distance < threshold; });
      EXPECT_EQ(static_cast<long>(near.size()), static_cast<long>(below));
    }
  }
}

}  // namespace
}  // namespace cablerobot
