// What runs inside the ODE right-hand side allocates nothing: the controllers' torques (with
// and without a cached feedforward), the trajectories, the state-dependent matrices and the
// SDRE gain update (allocations counted by allocation_counter.hpp).
#include <gtest/gtest.h>

#include <cstddef>
#include <vector>

#include "cablerobot/control/baseline_controllers.hpp"
#include "cablerobot/control/sdre.hpp"
#include "cablerobot/model/cable_geometry.hpp"
#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/simulation/duration_recorder.hpp"
#include "cablerobot/trajectory/trajectory.hpp"

// Last: it replaces the allocation functions that the headers above declare.
#include "allocation_counter.hpp"

namespace cablerobot {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

TEST(ControlAllocation, CounterSeesAllocations) {
  long seen = 0;
  {
    CountAllocations counter;
    std::vector<double> v(10);
    seen = counter.count();
    v[0] = 1.0;
  }
  EXPECT_GE(seen, 1);
}

TEST(ControlAllocation, RightHandSidePiecesAllocateNothing) {
  const Robot robot = load_robot("dual_stage");
  const int n = robot.num_coordinates(), m = robot.num_cables();
  PaperPathSettings follow;
  follow.middle = MiddleMotion::kFollow;
  follow.rotation = true;
  const TrajectoryPtr path = make_paper_path(robot, follow);
  VectorXd ts = VectorXd::LinSpaced(5, 0.0, 1.0);
  MatrixXd samples(5, n);
  for (int i = 0; i < 5; ++i) samples.row(i) = robot.home().transpose();
  const SplineTrajectory spline(ts, samples);

  SdreController sdre(robot, 0.25, 100.0 * MatrixXd::Identity(2 * n, 2 * n),
                      0.1 * MatrixXd::Identity(m, m));
  LqrController lqr(robot, 0.25, 100.0 * MatrixXd::Identity(2 * n, 2 * n),
                    0.1 * MatrixXd::Identity(m, m));
  OpenLoopController open_loop(robot, 0.25);
  ComputedTorqueController ct(robot, 0.25, VectorXd::Constant(n, 2500.0),
                              VectorXd::Constant(n, 100.0));
  DesiredMotion d(n);
  VectorXd x(2 * n), tau(m);
  ModelEvaluation ws = robot.make_workspace();
  MatrixXd A(2 * n, 2 * n), B(2 * n, m);
  CableInterference interference(robot.description());
  std::vector<Eigen::Vector3d> points(interference.num_points());
  DurationRecorder recorder;

  path->evaluate(0.5, d.X, d.Xd, d.Xdd);
  x << d.X, d.Xd;
  sdre.update_gain(0.0, x);  // first solve (cold) may size workspaces
  sdre.torques(d, x, tau);
  for (int step = 1; step <= 20; ++step) {
    const double t = 0.5 + 1e-3 * step;
    CountAllocations counter;
    path->evaluate(t, d.X, d.Xd, d.Xdd);
    spline.evaluate(0.3, d.X, d.Xd, d.Xdd);
    path->evaluate(t, d.X, d.Xd, d.Xdd);
    d.t = t;
    x(0) += 1e-5;
    sdre.torques(d, x, tau);  // new time: the feedforward is recomputed
    sdre.torques(d, x, tau);  // cached feedforward
    lqr.torques(d, x, tau);
    open_loop.torques(d, x, tau);
    ct.torques(d, x, tau);
    robot.evaluate(x.head(n), x.tail(n), 0.25, ws);
    sdre_matrices(robot, ws, 0.01, A, B);
    waypoint_positions(robot.description(), x.head(n), points);
    interference.closest(points);
    recorder.add(1e-6 * step);
    EXPECT_EQ(counter.count(), 0) << "step " << step;
  }
  // The warm-started gain update (state-dependent matrices + CARE).
  long gain_allocations = 0;
  for (int step = 1; step <= 20; ++step) {
    x(1) += 1e-5;
    CountAllocations counter;
    sdre.update_gain(1e-3 * step, x);
    gain_allocations += counter.count();
  }
  EXPECT_EQ(gain_allocations, 0);
}

// The augmented controller's update: the integral, the payload estimate (two model
// evaluations, the envelope check), the augmented warm CARE and the torques.
TEST(ControlAllocation, IntegralActionAndEstimatorAllocateNothing) {
  const Robot robot = load_robot("dual_stage");
  const int n = robot.num_coordinates(), m = robot.num_cables();
  const TrajectoryPtr path = make_paper_path(robot, PaperPathSettings{});
  IntegralActionSettings integral;
  integral.enabled = true;
  PayloadEstimatorSettings estimator;
  estimator.enabled = true;
  SdreController sdre(robot, 0.25, 100.0 * MatrixXd::Identity(2 * n, 2 * n),
                      0.1 * MatrixXd::Identity(m, m), kDefaultGravityFactorMinHeight, integral,
                      estimator);
  DesiredMotion d(n);
  VectorXd x(2 * n), tau(m);
  path->evaluate(0.5, d.X, d.Xd, d.Xdd);
  d.t = 0.5;
  x << d.X, d.Xd;
  sdre.update_gain(0.5, x);  // first solve (cold) may size workspaces
  sdre.advance(0.5, d, x, 0.0);
  long allocations = 0;
  for (int step = 1; step <= 20; ++step) {
    const double t = 0.5 + 1e-3 * step;
    path->evaluate(t, d.X, d.Xd, d.Xdd);
    d.t = t;
    x(2) += 1e-5;
    CountAllocations counter;
    sdre.advance(t, d, x, 1e-3);
    sdre.update_gain(t, x);
    sdre.torques(d, x, tau);
    allocations += counter.count();
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(sdre.diagnostics().state_advances, 21);
}

}  // namespace
}  // namespace cablerobot
