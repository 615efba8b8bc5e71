// The plant process for software in the loop: the project's robot model, integrated with
// CVODE in real time, exchanging datagrams with a controller process (docs/embedded.md).
//
// Every period h = 1/rate: send the state x(t_k) (sequence k + 1), wait for the torques that
// answer it (at most reply_timeout), hold them over [t_k, t_k + h] (zero-order hold; a missing
// reply keeps the previous torques and is counted), integrate, then sleep until the next
// period of the wall clock. This is the loop of simulate(..., timing = "sampled") with a
// network in the middle: with every reply on time and the deadline policy off, both give the
// same samples up to the integration tolerance.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <string>

#include "cablerobot/model/robot.hpp"
#include "cablerobot/realtime/udp.hpp"
#include "cablerobot/trajectory/trajectory.hpp"

namespace cablerobot::realtime {

struct PlantSettings {
  double rate = 1000.0;        ///< state rate [Hz]
  double duration = 1.0;       ///< plant time to run [s]
  double payload = 0.0;        ///< the plant's payload [kg]
  double reply_timeout = 0.0;  ///< a reply later than this is late [s]; 0: 0.9 / rate
  /// How long to wait for a reply before holding the previous torques [s]; 0: reply_timeout
  /// (a machine's behaviour). Longer (software-in-the-loop tests): a late reply is counted
  /// but still applied, so the loop stays the sampled-data loop whatever the machine's load.
  double reply_wait = 0.0;
  bool real_time = true;  ///< pace the periods by the wall clock (false: as fast as replies)
  double rtol = 1e-8, atol = 1e-10;  ///< CVODE tolerances (as SimulationSettings)
  double atol_velocity = 0.0;        ///< of the velocities; 0: atol / 1 ms
};

struct PlantResult {
  Eigen::VectorXd t;               ///< (N) sample times [s]
  Eigen::MatrixXd X, X_desired;    ///< (N x n)
  Eigen::MatrixXd torques;         ///< (N x m) torques held from t_k
  Eigen::VectorXd position_error;  ///< (N) end-effector position error [m]
  double max_position_error = 0.0, max_position_error_time = 0.0;
  long steps = 0;
  long missed_replies = 0;          ///< periods without a reply (previous torques held)
  long late_replies = 0;            ///< replies after reply_timeout (applied: reply_wait longer)
  long gain_held_replies = 0;       ///< replies flagged kTorqueGainHeld by the controller
  long stale_replies = 0;           ///< replies to an older state (ignored)
  long malformed = 0;               ///< datagrams that did not decode
  long overruns = 0;                ///< periods whose work ended after the next period began
  bool controller_stopped = false;  ///< a reply with kTorqueSafeStop came
};

/// Runs the plant against the controller at `controller`. Returns after `duration` s of
/// plant time, when the controller sends its safe stop, or when `stop` becomes true (the
/// last state then carries kStateFinal).
/// @throws std::invalid_argument for bad settings, SimulationError if CVODE fails.
PlantResult run_plant(const Robot& robot, const Trajectory& trajectory,
                      const PlantSettings& settings, UdpSocket& socket, const Endpoint& controller,
                      const std::atomic<bool>& stop);

/// Writes t, X, X_desired, torques and position_error as CSV, atomically (temp + rename).
/// @throws std::runtime_error if the file cannot be written.
void write_plant_csv(const Robot& robot, const PlantResult& result, const std::string& path);

}  // namespace cablerobot::realtime
