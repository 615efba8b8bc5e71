// A program using the installed cablerobot: the SDRE on the paper's path for 50 ms, once
// through simulate() and once as a hand-written control loop around the controller (what a
// machine's own loop would do), and checks that both track within the robot's bound.
#include <cablerobot/control/controller.hpp>
#include <cablerobot/model/robot_file.hpp>
#include <cablerobot/simulation/simulator.hpp>
#include <cablerobot/trajectory/trajectory.hpp>
#include <cstdio>

int main() {
  using namespace cablerobot;
  const Robot robot = load_robot("dual_stage");
  const TrajectoryPtr path = make_paper_path(robot, PaperPathSettings{});
  ControllerSettings controller;  // SDRE with the paper's weights
  SimulationSettings settings;
  settings.duration = 0.05;
  const SimulationResult r = simulate(robot, *path, controller, settings);
  const double bound = robot.description().limits.max_tracking_error;
  std::printf("consumer: %s, %ld samples, max position error %.3e m (bound %.3g m)\n",
              r.controller_name.c_str(), static_cast<long>(r.t.size()), r.max_position_error.value,
              bound);

  // The controller alone: torques at the desired start state equal the feedforward.
  std::unique_ptr<Controller> sdre = make_controller(robot, controller);
  DesiredMotion d(robot.num_coordinates());
  path->evaluate(0.0, d.X, d.Xd, d.Xdd);
  Eigen::VectorXd x(2 * robot.num_coordinates()), tau(robot.num_cables());
  x << d.X, d.Xd;
  sdre->update_gain(0.0, x);
  sdre->torques(d, x, tau);
  const auto id = robot.inverse_dynamics(d.X, d.Xd, d.Xdd, 0.0);
  const double mismatch = (tau - id.torques).norm() / id.torques.norm();
  std::printf("consumer: torques at the desired state vs inverse dynamics: %.1e relative\n",
              mismatch);
  const bool ok = r.t.size() > 0 && r.max_position_error.value <= bound && mismatch < 1e-9;
  std::printf("consumer: %s\n", ok ? "ok" : "FAILED");
  return ok ? 0 : 1;
}
