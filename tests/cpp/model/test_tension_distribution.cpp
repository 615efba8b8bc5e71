// Tension distribution within bounds: the QP against an exhaustive active-set enumeration
// (an independent exact solution of the same QP), the closed form against its definition,
// feasibility agreement between the two, infeasibility reports, the robot-file method and the
// unchanged behaviour for m = n.
#include <gtest/gtest.h>

#include <Eigen/QR>
#include <cmath>
#include <functional>
#include <limits>
#include <random>

#include "cablerobot/model/tension_distribution.hpp"
#include "model/model_test_helpers.hpp"

namespace cablerobot {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
constexpr double kInf = std::numeric_limits<double>::infinity();

// Exact solution of min 1/2 |T - ref|_W^2, L^T T = w, lower <= T <= upper for m - n <= 2
// by enumerating every set of at most m - n bounds held active: each gives an equality-
// constrained least-squares problem (solved by a complete orthogonal decomposition); the
// feasible candidate of least cost is the optimum (the optimum of a generic QP has at most
// m - n active bounds). Returns false if no candidate is feasible.
bool brute_force_qp(const MatrixXd& L, const VectorXd& w, const VectorXd& lower,
                    const VectorXd& upper, const VectorXd& ref, const VectorXd& W, VectorXd& best) {
  const int m = static_cast<int>(L.rows()), n = static_cast<int>(L.cols());
  const int k_max = m - n;
  double best_cost = kInf;
  // choice[i]: 0 free, 1 at lower, 2 at upper
  std::vector<int> choice(m, 0);
  std::function<void(int, int)> recurse = [&](int start, int fixed) {
    // evaluate the current choice
    std::vector<int> free_idx;
    VectorXd rhs = w;
    VectorXd T(m);
    for (int i = 0; i < m; ++i) {
      if (choice[i] == 0) {
        free_idx.push_back(i);
      } else {
        T[i] = choice[i] == 1 ? lower[i] : upper[i];
        rhs -= L.row(i).transpose() * T[i];
      }
    }
    if (std::isfinite(rhs.sum())) {
      // min sum_free W (T - ref)^2 with A_F T_F = rhs; substitute s = sqrt(W) (T - ref).
      const int f = static_cast<int>(free_idx.size());
      MatrixXd A(n, f);
      VectorXd r = rhs;
      for (int j = 0; j < f; ++j) {
        const int i = free_idx[j];
        A.col(j) = L.row(i).transpose() / std::sqrt(W[i]);
        r -= L.row(i).transpose() * ref[i];
      }
      const auto cod = A.completeOrthogonalDecomposition();
      const VectorXd s = cod.solve(r);
      if ((A * s - r).norm() <= 1e-9 * (1.0 + r.norm())) {
        for (int j = 0; j < f; ++j)
          T[free_idx[j]] = ref[free_idx[j]] + s[j] / std::sqrt(W[free_idx[j]]);
        bool ok = true;
        for (int i = 0; i < m; ++i) ok = ok && T[i] >= lower[i] - 1e-9 && T[i] <= upper[i] + 1e-9;
        if (ok) {
          const double cost = (W.array() * (T - ref).array().square()).sum();
          if (cost < best_cost) {
            best_cost = cost;
            best = T;
          }
        }
      }
    }
    if (fixed == k_max) return;
    for (int i = start; i < m; ++i) {
      for (int c = 1; c <= 2; ++c) {
        if (c == 2 && !std::isfinite(upper[i])) continue;
        choice[i] = c;
        recurse(i + 1, fixed + 1);
        choice[i] = 0;
      }
    }
  };
  recurse(0, 0);
  return std::isfinite(best_cost);
}

// CoGiRo (eight cables, six coordinates, the built-in robot from its published geometry).
std::string eight_toml() { return builtin_robot_toml("cogiro"); }
Robot eight() { return Robot(parse_robot_toml(eight_toml(), "cogiro")); }

struct Problem {
  MatrixXd L;
  VectorXd w;
};

// A random pose of the eight-cable robot and a wrench: gravity with a random payload plus a
// random disturbance, scaled so that some problems are infeasible.
Problem random_problem(const Robot& robot, std::mt19937& rng, double disturbance) {
  ModelEvaluation ev = robot.make_workspace();
  VectorXd X = testing::random_pose(robot, rng, 0.0, 0.15);
  std::uniform_real_distribution<double> u(0.0, 1.0), v(-1.0, 1.0);
  X[0] += 5.5 * v(rng);
  X[1] += 4.0 * v(rng);
  X[2] += 1.5 * v(rng);
  robot.evaluate(X, VectorXd::Zero(6), 0.0, ev);
  VectorXd w = -ev.D * (1.0 + 3.0 * u(rng));
  w.head<3>() += testing::random_vector(3, rng, disturbance);
  w.tail<3>() += testing::random_vector(3, rng, 0.3 * disturbance);
  return {ev.L, w};
}

TEST(TensionDistribution, QpMatchesExhaustiveActiveSetEnumeration) {
  const Robot robot = eight();
  std::mt19937 rng(3);
  TensionDistributor solver(8, 6);
  const VectorXd& lower = robot.tension_lower();
  const VectorXd& upper = robot.tension_upper();
  ASSERT_DOUBLE_EQ(lower[0], 100.0);
  ASSERT_DOUBLE_EQ(upper[0], 5000.0);
  int feasible = 0, infeasible = 0, active = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const Problem p = random_problem(robot, rng, 600.0);
    VectorXd W = VectorXd::Ones(8) + testing::random_vector(8, rng, 0.5).cwiseAbs();
    const VectorXd ref =
        lower.array() + 1.0 + 2000.0 * testing::random_vector(8, rng).cwiseAbs().array();
    VectorXd T(8), T_ref(8);
    const TensionStatus status = solver.solve(TensionMethod::qp, p.L, p.w, lower, upper, ref, W, T);
    const bool exists = brute_force_qp(p.L, p.w, lower, upper, ref, W, T_ref);
    ASSERT_EQ(status.feasible, exists) << "trial " << trial << ": " << status.describe();
    // Whatever the outcome, T produces the wrench.
    EXPECT_LT((p.L.transpose() * T - p.w).cwiseAbs().maxCoeff(), 1e-9) << trial;
    if (exists) {
      ++feasible;
      EXPECT_LT((T - T_ref).cwiseAbs().maxCoeff(), 1e-7) << trial;
      EXPECT_GE((T - lower).minCoeff(), -1e-9);
      EXPECT_GE((upper - T).minCoeff(), -1e-9);
      if ((T - lower).minCoeff() < 1e-9 || (upper - T).minCoeff() < 1e-9) ++active;
    } else {
      ++infeasible;
      EXPECT_TRUE(status.proven);
      ASSERT_GE(status.cable, 0);
      EXPECT_DOUBLE_EQ(status.bound, status.upper ? upper[status.cable] : lower[status.cable]);
      EXPECT_DOUBLE_EQ(status.value, T[status.cable]);
      EXPECT_NE(status.describe().find("no tension distribution within the bounds exists"),
                std::string::npos);
    }
  }
  // The sample covers every case.
  EXPECT_GT(feasible, 50);
  EXPECT_GT(infeasible, 20);
  EXPECT_GT(active, 20);
}

TEST(TensionDistribution, ClosedFormIsWithinBoundsAndNeverClaimsMoreThanTheQp) {
  const Robot robot = eight();
  std::mt19937 rng(4);
  TensionDistributor solver(8, 6);
  const VectorXd& lower = robot.tension_lower();
  const VectorXd& upper = robot.tension_upper();
  const VectorXd W = VectorXd::Ones(8);
  const VectorXd mid = 0.5 * (lower + upper);
  int both = 0, clamped = 0, qp_only = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const Problem p = random_problem(robot, rng, 600.0);
    VectorXd T(8), Tq(8);
    const TensionStatus cf =
        solver.solve(TensionMethod::closed_form, p.L, p.w, lower, upper, mid, W, T);
    const TensionStatus qp = solver.solve(TensionMethod::qp, p.L, p.w, lower, upper, mid, W, Tq);
    EXPECT_LT((p.L.transpose() * T - p.w).cwiseAbs().maxCoeff(), 1e-9);
    if (cf.feasible) {
      ASSERT_TRUE(qp.feasible) << trial;
      ++both;
      EXPECT_GE((T - lower).minCoeff(), -1e-9);
      EXPECT_GE((upper - T).minCoeff(), -1e-9);
      // Its definition: the cables it did not fix are the nearest distribution around the
      // middle with the fixed ones held (checked by the enumeration restricted to T's
      // active set, i.e. a QP whose bounds are those of T's fixed cables only).
      VectorXd lo = VectorXd::Constant(8, -kInf), hi = VectorXd::Constant(8, kInf);
      int fixed = 0;
      for (int i = 0; i < 8; ++i) {
        if (std::abs(T[i] - lower[i]) < 1e-12 || std::abs(T[i] - upper[i]) < 1e-12) {
          lo[i] = hi[i] = T[i];
          ++fixed;
        }
      }
      if (fixed == 0) {
        EXPECT_LT((T - Tq).cwiseAbs().maxCoeff(), 1e-9)
            << "unclamped closed form = qp around the middle";
      } else {
        ++clamped;
        // Reduced least squares over the free cables.
        std::vector<int> free_idx;
        VectorXd rhs = p.w;
        for (int i = 0; i < 8; ++i) {
          if (lo[i] == hi[i]) {
            rhs -= p.L.row(i).transpose() * T[i];
          } else {
            free_idx.push_back(i);
          }
        }
        MatrixXd A(6, free_idx.size());
        VectorXd r = rhs;
        for (std::size_t j = 0; j < free_idx.size(); ++j) {
          A.col(j) = p.L.row(free_idx[j]).transpose();
          r -= A.col(j) * mid[free_idx[j]];
        }
        const VectorXd s = A.completeOrthogonalDecomposition().solve(r);
        for (std::size_t j = 0; j < free_idx.size(); ++j) {
          EXPECT_NEAR(T[free_idx[j]], mid[free_idx[j]] + s[j], 1e-9);
        }
      }
    } else {
      EXPECT_FALSE(cf.proven);
      if (qp.feasible) ++qp_only;
    }
  }
  EXPECT_GT(both, 50);
  EXPECT_GT(clamped, 5);
  std::printf("closed form feasible %d (clamped %d), feasible only for the QP %d\n", both, clamped,
              qp_only);
}

TEST(TensionDistribution, InverseDynamicsUsesTheRobotsMethodAndReportsInfeasibility) {
  const Robot robot = eight();
  EXPECT_EQ(robot.tension_method(), TensionMethod::qp);
  ModelEvaluation ev = robot.make_workspace();
  const VectorXd X = robot.home();
  robot.evaluate(X, VectorXd::Zero(6), 0.0, ev);
  VectorXd T(8), tau(8);
  // Falling faster than gravity would need negative tensions.
  VectorXd Xdd = VectorXd::Zero(6);
  Xdd[2] = -12.0;
  const TensionStatus status = robot.inverse_dynamics(ev, Xdd, T, tau);
  EXPECT_FALSE(status.feasible);
  EXPECT_TRUE(status.proven);
  EXPECT_FALSE(status.upper);
  EXPECT_LT(T[status.cable], robot.tension_lower()[status.cable]);
  // The returned tensions still produce the motion (reported, not fixed).
  EXPECT_LT((ev.L.transpose() * T + ev.M * Xdd + ev.h + ev.D).cwiseAbs().maxCoeff(), 1e-9);
  // A feasible motion: within bounds, and equal to the old nearest distribution when that
  // one is within bounds too.
  const InverseDynamicsResult qp = robot.inverse_dynamics(X, VectorXd::Zero(6), VectorXd::Zero(6));
  const InverseDynamicsResult nearest =
      robot.inverse_dynamics(X, VectorXd::Zero(6), VectorXd::Zero(6), 0.0, TensionMethod::nearest);
  ASSERT_TRUE(qp.status.feasible);
  EXPECT_GE((qp.tensions - robot.tension_lower()).minCoeff(), -1e-9);
  if (nearest.status.feasible) {
    EXPECT_LT((qp.tensions - nearest.tensions).cwiseAbs().maxCoeff(), 1e-9);
  } else {
    EXPECT_GT((qp.tensions - nearest.tensions).cwiseAbs().maxCoeff(), 1e-3);
  }
}

TEST(TensionDistribution, RobotFileChoosesMethodAndPerCableBounds) {
  std::string text = eight_toml();
  text += "[tensions]\nmethod = \"closed_form\"\n";
  // Per-cable bounds on the last cable: appended keys go to the last [[cables]] table... so
  // add them by rewriting the first cable's entry instead.
  const std::string first = "name = \"c1\"\n";
  const auto at = text.find(first);
  ASSERT_NE(at, std::string::npos);
  text.insert(at + first.size(), "min_tension = 150.0\nmax_tension = 4000.0\n");
  const Robot robot(parse_robot_toml(text, "eight-cf"));
  EXPECT_EQ(robot.tension_method(), TensionMethod::closed_form);
  EXPECT_DOUBLE_EQ(robot.tension_lower()[0], 150.0);
  EXPECT_DOUBLE_EQ(robot.tension_upper()[0], 4000.0);
  EXPECT_DOUBLE_EQ(robot.tension_lower()[1], 100.0);
  const VectorXd T = robot.static_tensions(robot.home());
  EXPECT_GE(T[0], 150.0 - 1e-9);
  EXPECT_LE(T[0], 4000.0 + 1e-9);
  EXPECT_THROW(parse_robot_toml(eight_toml() + "[tensions]\nmethod = \"lp\"\n", "bad"),
               RobotFileError);
  try {
    parse_robot_toml(eight_toml() + "[tensions]\nmethod = \"lp\"\n", "bad");
  } catch (const RobotFileError& e) {
    EXPECT_NE(std::string(e.what()).find("tensions.method"), std::string::npos) << e.what();
  }
  std::string inverted = eight_toml();
  inverted.insert(inverted.find(first) + first.size(), "min_tension = 6000.0\n");
  try {
    Robot bad(parse_robot_toml(inverted, "inverted"));
    FAIL() << "T_min > T_max accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("T_min <= T_max"), std::string::npos) << e.what();
  }
}

TEST(TensionDistribution, SquareRobotKeepsTheUniqueSolutionAndFlagsItsBounds) {
  // dual_stage (m = n): every method returns the unique solution, as before; a motion that
  // needs a negative tension is returned with the status naming the cable (the controllers
  // command it and the simulator reports it).
  const Robot robot = load_robot("dual_stage");
  EXPECT_DOUBLE_EQ(robot.tension_upper()[3], 0.3 / 0.015);  // default: the motor's static limit
  EXPECT_DOUBLE_EQ(robot.tension_lower()[3], 0.0);
  const VectorXd X = robot.home();
  VectorXd Xdd = VectorXd::Zero(12);
  Xdd[8] = -15.0;  // C falls faster than gravity
  const auto a = robot.inverse_dynamics(X, VectorXd::Zero(12), Xdd, 0.0, TensionMethod::qp);
  const auto b = robot.inverse_dynamics(X, VectorXd::Zero(12), Xdd, 0.0, TensionMethod::nearest);
  const auto c =
      robot.inverse_dynamics(X, VectorXd::Zero(12), Xdd, 0.0, TensionMethod::closed_form);
  EXPECT_EQ(a.tensions, b.tensions);
  EXPECT_EQ(a.tensions, c.tensions);
  EXPECT_FALSE(a.status.feasible);
  EXPECT_TRUE(a.status.proven);
  EXPECT_LT(a.tensions.minCoeff(), 0.0);
  EXPECT_NE(a.status.describe(std::vector<std::string>(12, "x")).find("cable 'x'"),
            std::string::npos);
  const auto home = robot.inverse_dynamics(X, VectorXd::Zero(12), VectorXd::Zero(12));
  EXPECT_TRUE(home.status.feasible);
}

TEST(TensionDistribution, BadArgumentsAreErrors) {
  TensionDistributor solver(8, 6);
  const MatrixXd L = MatrixXd::Random(8, 6);
  VectorXd T(8);
  const VectorXd ones = VectorXd::Ones(8);
  EXPECT_THROW(solver.solve(TensionMethod::qp, L, VectorXd::Zero(5), ones, 2 * ones, ones, ones, T),
               std::invalid_argument);
  EXPECT_THROW(solver.solve(TensionMethod::qp, L, VectorXd::Zero(6), 2 * ones, ones, ones, ones, T),
               std::invalid_argument);
  EXPECT_THROW(
      solver.solve(TensionMethod::qp, L, VectorXd::Zero(6), ones, 2 * ones, ones, -ones, T),
      std::invalid_argument);
  EXPECT_THROW(TensionDistributor(5, 6), std::invalid_argument);
  EXPECT_THROW(parse_tension_method("simplex", "here"), std::invalid_argument);
}

}  // namespace
}  // namespace cablerobot
