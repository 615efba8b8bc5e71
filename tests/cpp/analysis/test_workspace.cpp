// Workspace maps: the wrench-feasible region of a planar 4-cable point mass against its
// analytic boundary (a 2-D zonotope's facets), wrench closure inside/outside the anchors,
// the capacity of a square robot against its linear tensions, threads, cancellation.
#include "cablerobot/analysis/workspace.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "cablerobot/model/robot_file.hpp"
#include "model/model_test_helpers.hpp"

namespace cablerobot {
namespace {

using Eigen::MatrixXd;
using Eigen::Vector2d;
using Eigen::VectorXd;

// A point mass in the vertical x-z plane on four cables from the corners (+-a, +-a).
std::string planar_point_mass(double t_min, double t_max) {
  std::string text = R"(
name = "planar_point"
[[bodies]]
name = "P"
mass = 1.0
inertia = [0.01, 0.01, 0.01]
dofs = ["x", "z"]
home = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
[[points]]
name = "O"
body = "P"
position = [0.0, 0.0, 0.0]
)";
  const char* corners[] = {"[-1.0, 0.0, 1.0]", "[1.0, 0.0, 1.0]", "[1.0, 0.0, -1.0]",
                           "[-1.0, 0.0, -1.0]"};
  for (int k = 1; k <= 4; ++k) {
    text += "[[points]]\nname = \"A" + std::to_string(k) +
            "\"\nbody = \"ground\"\nposition = " + corners[k - 1] + "\n";
  }
  text += R"([motor]
drum_radius = 0.01
rotor_inertia = 0.0
damping = 0.0
stall_torque = 1.0
free_speed = 10.0
)" + testing::cables_to_point_toml(4, "c", "A", "O") +
          R"([limits]
min_cable_distance = 0.0
)";
  text +=
      "min_tension = " + std::to_string(t_min) + "\nmax_tension = " + std::to_string(t_max) + "\n";
  return text;
}

// Analytic test: the cables give sum_i T_i u_i (u_i the unit vector from anchor i to the
// point, in the x-z plane) with T_i in [t_min, t_max], a zonotope
// Z = t_min sum u_i + {sum s_i u_i, s_i in [0, t_max - t_min]}; the point is held iff the
// target (0, -m g) is in Z. Z's facets are normal to the generators: the target is inside iff
// n . (target - t_min sum u_i) <= (t_max - t_min) sum_i max(0, n . u_i) for n = +-perp(u_j).
// Returns the smallest slack (negative: outside).
double zonotope_slack(const Vector2d& p, double t_min, double t_max, double weight) {
  const Vector2d anchors[4] = {{-1, 1}, {1, 1}, {1, -1}, {-1, -1}};
  Vector2d u[4];
  Vector2d base = Vector2d::Zero();
  for (int i = 0; i < 4; ++i) {
    u[i] = (p - anchors[i]).normalized();
    base += t_min * u[i];
  }
  const Vector2d target = Vector2d(0.0, -weight) - base;
  double slack = INFINITY;
  for (int j = 0; j < 4; ++j) {
    for (double sign : {1.0, -1.0}) {
      const Vector2d n = sign * Vector2d(-u[j].y(), u[j].x());
      double support = 0.0;
      for (int i = 0; i < 4; ++i) support += (t_max - t_min) * std::max(0.0, n.dot(u[i]));
      slack = std::min(slack, support - n.dot(target));
    }
  }
  return slack;
}

TEST(Workspace, PlanarPointMassMatchesTheAnalyticBoundary) {
  for (const auto& [t_min, t_max] : {std::pair{0.0, 12.0}, std::pair{0.5, 8.0}}) {
    const Robot robot(parse_robot_toml(planar_point_mass(t_min, t_max), "planar_point"));
    ASSERT_EQ(robot.num_free_coordinates(), 2);
    const int k = 61;
    MatrixXd poses = MatrixXd::Zero(k * k, 6);
    for (int i = 0; i < k; ++i) {
      for (int j = 0; j < k; ++j) {
        poses(i * k + j, 0) = -0.95 + 1.9 * i / (k - 1);
        poses(i * k + j, 2) = -0.95 + 1.9 * j / (k - 1);
      }
    }
    WrenchSet set;
    WorkspaceOptions options;
    options.capacity = false;
    const WorkspaceResult r = analyse_workspace(robot, poses, set, options);
    int inside = 0, outside = 0, compared = 0;
    for (int p = 0; p < k * k; ++p) {
      const double slack = zonotope_slack(Vector2d(poses(p, 0), poses(p, 2)), t_min, t_max, 9.81);
      ASSERT_EQ(r.valid[p], 1);
      if (std::abs(slack) < 1e-6) continue;  // on the boundary to rounding
      ++compared;
      EXPECT_EQ(r.wrench_feasible[p], slack > 0 ? 1 : 0)
          << "x = " << poses(p, 0) << ", z = " << poses(p, 2) << ", slack " << slack;
      (slack > 0 ? inside : outside) += 1;
      // Inside the square of anchors the four cables span the plane positively.
      EXPECT_EQ(r.wrench_closure[p], 1);
    }
    EXPECT_GT(inside, 200);
    EXPECT_GT(outside, 200);
    EXPECT_GT(compared, k * k - 50);
  }
}

TEST(Workspace, CapacityOfASquareRobotFollowsItsLinearTensions) {
  // single_stage (m = n): T(p) = T0 + p T1 exactly, so the capacity is where the first cable
  // reaches a bound: min over cables of (bound - T0) / T1.
  const Robot robot = load_robot("single_stage");
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int N = 40;
  MatrixXd poses(N, 6);
  for (int i = 0; i < N; ++i) {
    poses.row(i) = robot.home().transpose();
    poses(i, 0) += 0.15 * u(rng);
    poses(i, 1) += 0.15 * u(rng);
    poses(i, 2) += 0.1 * u(rng);
  }
  WrenchSet set;
  WorkspaceOptions options;
  options.capacity_max = 50.0;
  options.capacity_tolerance = 1e-6;
  const WorkspaceResult r = analyse_workspace(robot, poses, set, options);
  for (int i = 0; i < N; ++i) {
    const VectorXd X = poses.row(i).transpose();
    const VectorXd T0 = robot.static_tensions(X, 0.0);
    const VectorXd T1 = robot.static_tensions(X, 1.0) - T0;
    double expected = 50.0;
    bool feasible0 = true;
    for (int c = 0; c < 6; ++c) {
      if (T0[c] < robot.tension_lower()[c] || T0[c] > robot.tension_upper()[c]) feasible0 = false;
      if (T1[c] > 0) expected = std::min(expected, (robot.tension_upper()[c] - T0[c]) / T1[c]);
      if (T1[c] < 0) expected = std::min(expected, (robot.tension_lower()[c] - T0[c]) / T1[c]);
    }
    if (!feasible0) expected = 0.0;
    EXPECT_NEAR(r.capacity[i], expected, 2e-6) << i;
    EXPECT_EQ(r.wrench_feasible[i], feasible0 ? 1 : 0);
    EXPECT_EQ(r.wrench_closure[i], 0);  // m = n: never
  }
}

TEST(Workspace, ThreadsGiveTheSameMapAndCancellationStops) {
  const Robot robot = load_robot("cogiro");
  const int N = 64;
  MatrixXd poses(N, 6);
  for (int i = 0; i < N; ++i) {
    poses.row(i) = robot.home().transpose();
    poses(i, 0) = -6.0 + 12.0 * (i % 8) / 7.0;
    poses(i, 1) = -4.0 + 8.0 * (i / 8) / 7.0;
  }
  WrenchSet set;
  set.payload_max = 50.0;
  WorkspaceOptions one;
  one.threads = 1;
  WorkspaceOptions two = one;
  two.threads = 2;
  const WorkspaceResult a = analyse_workspace(robot, poses, set, one);
  const WorkspaceResult b = analyse_workspace(robot, poses, set, two);
  EXPECT_EQ(a.wrench_feasible, b.wrench_feasible);
  EXPECT_EQ(a.capacity, b.capacity);
  EXPECT_GT(a.wrench_feasible.sum(), 0);
  EXPECT_LT(a.wrench_feasible.sum(), N);
  std::atomic<bool> cancel{true};
  two.cancel = &cancel;
  EXPECT_THROW(analyse_workspace(robot, poses, set, two), WorkspaceCancelled);
  EXPECT_THROW(analyse_workspace(robot, MatrixXd::Zero(3, 5), set, one), std::invalid_argument);
}

}  // namespace
}  // namespace cablerobot
