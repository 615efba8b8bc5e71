// The gain-update policy of the SDRE (GainUpdatePolicy, issue 30): the skip rule against an
// independent cold CARE solve at every update (tolerance 0 solves every update; a skipped
// update's gain is within the tolerance and the estimate the rule used; a faster motion
// skips fewer solves), and
// the first-order hold's torques against the extrapolated gain computed here.
#include <gtest/gtest.h>

#include <cmath>

#include "cablerobot/control/sdre.hpp"
#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/solvers/care.hpp"
#include "cablerobot/trajectory/trajectory.hpp"

namespace cablerobot {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

struct PaperStates {
  Robot robot = load_robot("dual_stage");
  TrajectoryPtr path = make_paper_path(robot, PaperPathSettings{});
  int n = robot.num_coordinates();
  MatrixXd Q = 100.0 * MatrixXd::Identity(2 * n, 2 * n);
  MatrixXd R = 0.1 * MatrixXd::Identity(robot.num_cables(), robot.num_cables());
  // The desired state at t (a state along the paper's path).
  VectorXd state(double t) const {
    VectorXd X(n), Xd(n), Xdd(n), x(2 * n);
    path->evaluate(t, X, Xd, Xdd);
    x << X, Xd;
    return x;
  }
};

// The stabilising solution and gain at x by the Schur method (no warm start).
std::pair<MatrixXd, MatrixXd> cold_gain(const PaperStates& p, const VectorXd& x, double payload) {
  const auto [A, B] = sdre_matrices(p.robot, x, payload);
  const MatrixXd P = solve_care(A, B, p.Q, p.R);
  return {P, p.R.llt().solve(B.transpose() * P)};
}

// Updates along the path every `dt` s from t0 with the given tolerance; returns the
// controller's diagnostics and checks every update against a cold solve.
ControllerDiagnostics run_updates(const PaperStates& p, double tolerance, double t0, double dt,
                                  int count, double* worst_gain_error = nullptr) {
  SdreController sdre(p.robot, 0.25, p.Q, p.R);
  GainUpdatePolicy policy;
  policy.reuse_tolerance = tolerance;
  sdre.set_gain_update_policy(policy);
  double worst = 0.0;
  for (int k = 0; k < count; ++k) {
    const double t = t0 + k * dt;
    const VectorXd x = p.state(t);
    const long skipped_before = sdre.diagnostics().gain_solves_skipped;
    const double bound_before = sdre.diagnostics().max_skip_error_estimate;
    sdre.update_gain(t, x);
    const auto [P, K] = cold_gain(p, x, 0.25);
    const double gain_error = (sdre.gain() - K).norm() / K.norm();
    if (sdre.diagnostics().gain_solves_skipped > skipped_before) {
      // The gain of a kept solution is R^-1 B^T P_old at the new B; its error is the error
      // of P_old against the new solution, bounded by the rule's cond * residual.
      const double bound = std::max(sdre.diagnostics().max_skip_error_estimate, bound_before);
      const auto [A, B] = sdre_matrices(p.robot, x, 0.25);
      const MatrixXd kept = p.R.llt().solve(B.transpose() * P);  // at the exact P ...
      EXPECT_LT((kept - K).norm(), 1e-9 * K.norm());             // ... reproduces K
      // The relative error of the kept gain is within the tolerance that the rule's
      // first-order estimate promised (factor 2 for the second-order terms).
      EXPECT_LE(gain_error, 2.0 * bound + 1e-10) << "t = " << t;
      EXPECT_LE(gain_error, 2.0 * tolerance) << "t = " << t;
      EXPECT_LE(bound, tolerance);
      worst = std::max(worst, gain_error);
    } else {
      EXPECT_LT(gain_error, 1e-7) << "t = " << t;
    }
  }
  if (worst_gain_error != nullptr) *worst_gain_error = worst;
  return sdre.diagnostics();
}

TEST(GainPolicy, ZeroToleranceSolvesEveryUpdate) {
  const PaperStates p;
  const ControllerDiagnostics d = run_updates(p, 0.0, 1.0, 1e-3, 40);
  EXPECT_EQ(d.gain_updates, 40);
  EXPECT_EQ(d.gain_solves_skipped, 0);
  EXPECT_EQ(d.max_skip_error_estimate, 0.0);
}

TEST(GainPolicy, SkippedUpdatesAreWithinTheirErrorBound) {
  const PaperStates p;
  double worst = 0.0;
  const ControllerDiagnostics d = run_updates(p, 1e-4, 1.0, 1e-3, 200, &worst);
  EXPECT_GT(d.gain_solves_skipped, 0);
  EXPECT_GT(d.gain_updates, 0);  // the first one at least
  EXPECT_EQ(d.gain_updates + d.gain_solves_skipped, 200);
  EXPECT_GT(worst, 0.0);
  EXPECT_LE(worst, 2e-4);
}

TEST(GainPolicy, FasterPathSkipsFewerSolves) {
  // The same tolerance and update interval along the path at 1x and 10x its speed (states
  // 1 ms and 10 ms of path apart): the faster the state moves, the fewer solves are kept.
  const PaperStates p;
  const ControllerDiagnostics slow = run_updates(p, 2e-4, 2.0, 1e-3, 200);
  const ControllerDiagnostics fast = run_updates(p, 2e-4, 2.0, 1e-2, 200);
  EXPECT_GT(slow.gain_solves_skipped, 0);
  EXPECT_LT(fast.gain_solves_skipped, slow.gain_solves_skipped);
}

TEST(GainPolicy, NegativeToleranceIsRefused) {
  const PaperStates p;
  SdreController sdre(p.robot, 0.25, p.Q, p.R);
  GainUpdatePolicy policy;
  policy.reuse_tolerance = -1.0;
  EXPECT_THROW(sdre.set_gain_update_policy(policy), std::invalid_argument);
  policy.reuse_tolerance = std::nan("");
  EXPECT_THROW(sdre.set_gain_update_policy(policy), std::invalid_argument);
}

TEST(GainPolicy, FirstOrderHoldExtrapolatesTheLastTwoGains) {
  const PaperStates p;
  SdreController sdre(p.robot, 0.25, p.Q, p.R);
  GainUpdatePolicy policy;
  policy.first_order_hold = true;
  sdre.set_gain_update_policy(policy);
  const double t0 = 3.0, t1 = 3.004;
  sdre.update_gain(t0, p.state(t0));
  const MatrixXd K0 = sdre.gain();
  sdre.update_gain(t1, p.state(t1));
  const MatrixXd K1 = sdre.gain();
  const VectorXd ff_state = p.state(t1 + 0.001);
  VectorXd x = ff_state;
  x(0) += 1e-3;  // a tracking error
  x(p.n + 2) -= 2e-3;
  for (double dt : {0.0, 0.001, 0.004, 0.010}) {
    DesiredMotion d(p.n);
    d.t = t1 + dt;
    p.path->evaluate(d.t, d.X, d.Xd, d.Xdd);
    VectorXd at_desired(p.robot.num_cables()), tau(p.robot.num_cables());
    VectorXd xd(2 * p.n);
    xd << d.X, d.Xd;
    sdre.torques(d, xd, at_desired);  // the feedforward alone (no error)
    sdre.torques(d, x, tau);
    // extrapolated for at most the last interval (4 ms), then held
    const double reach = std::min(dt, t1 - t0);
    const MatrixXd K = K1 + reach / (t1 - t0) * (K1 - K0);
    const VectorXd expected = at_desired - K * (x - xd);
    EXPECT_LT((tau - expected).norm(), 1e-10 * (1.0 + expected.norm())) << "dt = " << dt;
  }
  // Zero-order hold: the gain of the last update, whatever the time.
  policy.first_order_hold = false;
  sdre.set_gain_update_policy(policy);
  DesiredMotion d(p.n);
  d.t = t1 + 0.003;
  p.path->evaluate(d.t, d.X, d.Xd, d.Xdd);
  VectorXd xd(2 * p.n), at_desired(p.robot.num_cables()), tau(p.robot.num_cables());
  xd << d.X, d.Xd;
  sdre.torques(d, xd, at_desired);
  sdre.torques(d, x, tau);
  EXPECT_LT((tau - (at_desired - K1 * (x - xd))).norm(), 1e-10 * (1.0 + tau.norm()));
}

}  // namespace
}  // namespace cablerobot
