// A step of the closed-loop stepper (simulation/stepper.hpp) allocates nothing of its own
// (allocations counted by allocation_counter.hpp): in torque mode it allocates exactly what
// the bare CVODE integration of the same held torques allocates (SUNDIALS itself allocates
// now and then inside CVode: 3 times in 39 periods here), and the quantities of its sample
// (model, tensions, envelope, clearance) allocate nothing. The SDRE's gain update and
// torques are counted by tests/cpp/control/test_control_allocation.cpp.
#include <gtest/gtest.h>

#include "cablerobot/model/cable_geometry.hpp"
#include "cablerobot/model/robot_file.hpp"
#include "cablerobot/simulation/stepper.hpp"
#include "cablerobot/trajectory/trajectory.hpp"

// Last: it replaces the allocation functions that the headers above declare.
#include "allocation_counter.hpp"

namespace cablerobot {
namespace {

constexpr int kSteps = 40;

TEST(StepperAllocation, AStepAllocatesWhatItsIntegrationAllocates) {
  const Robot robot = load_robot("dual_stage");
  const TrajectoryPtr path = make_paper_path(robot, PaperPathSettings{});
  const int n = robot.num_coordinates(), m = robot.num_cables();
  StepperSettings s;
  s.duration = 0.1;
  ControllerSettings c;
  c.R = 10.0 * Eigen::MatrixXd::Identity(m, m);
  ClosedLoopStepper stepper(robot, path, c, s);
  stepper.reset(Eigen::VectorXd(), 0.5, 0.5);
  const Eigen::VectorXd tau = Eigen::VectorXd::Constant(m, 0.05);
  stepper.step(tau, false);
  long steps = 0;
  for (int k = 1; k < kSteps; ++k) {
    CountAllocations counter;
    stepper.step(tau, false);
    steps += counter.count();
  }

  // The same periods integrated bare, with the stepper's options.
  HeldTorquePlant plant(robot, 0.5);
  CvodeOptions options;
  options.atol_per_state.resize(2 * n);
  options.atol_per_state.head(n).setConstant(s.atol);
  options.atol_per_state.tail(n).setConstant(s.atol / 1e-3);
  CvodeIntegrator integrator(plant, options);
  Eigen::VectorXd X(n), V(n), A(n), x(2 * n);
  path->evaluate(0.0, X, V, A);
  x << X, V;
  plant.tau = tau;
  integrator.restart(0.0, x);
  integrator.advance(1e-3, 1e-3);
  long bare = 0;
  for (int k = 1; k < kSteps; ++k) {
    CountAllocations counter;
    integrator.advance((k + 1) * 1e-3, (k + 1) * 1e-3);
    bare += counter.count();
  }
  EXPECT_EQ(steps, bare);
  EXPECT_LT(bare, kSteps / 4);  // CVODE's own, now and then
  EXPECT_NEAR((integrator.state() - stepper.state()).cwiseAbs().maxCoeff(), 0.0, 1e-12);
}

TEST(StepperAllocation, TheSampleAllocatesNothing) {
  const Robot robot = load_robot("dual_stage");
  const int n = robot.num_coordinates(), m = robot.num_cables();
  ModelEvaluation ws = robot.make_workspace();
  CableInterference interference(robot.description());
  std::vector<Eigen::Vector3d> points(interference.num_points());
  const Eigen::VectorXd X = robot.home(), V = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd tau = Eigen::VectorXd::Constant(m, 0.05), acceleration(n), speeds(m), tensions(m),
                  limits(m);
  ConstraintMonitor monitor(Constraints{}, robot.description().limits, kSteps);
  CountAllocations counter;
  for (int k = 0; k < kSteps; ++k) {
    robot.evaluate(X, V, 0.5, ws);
    robot.forward_dynamics(ws, tau, acceleration);
    robot.motor_speeds(ws, speeds);
    robot.tensions_from_torques(ws, acceleration, tau, tensions);
    robot.torque_limits(speeds, limits);
    waypoint_positions(robot.description(), X, points);
    ConstraintSample sample;
    sample.cable_distance = interference.closest(points).distance;
    sample.tension = tensions.minCoeff(&sample.cable);
    monitor.add(k, sample);
  }
  EXPECT_EQ(counter.count(), 0);
}

}  // namespace
}  // namespace cablerobot
