// The controller process's checks of what comes in and what goes out (docs/embedded.md,
// "Refused states and the torque guard").
//
// Every decoded state (its numbers are finite: the decoder drops the others) is checked
// before the controller sees it:
//  - time: the first state's time in the desired motion's [0, duration()]; every later one
//    not earlier than the last accepted state's (a backward step) and at most
//    max_time_step after it (a jump);
//  - pose: every body's origin inside Robot::reach_box (the frame and the home pose with
//    one robot size around), every angle within [-pi, pi] (a cable robot's body cannot
//    turn half a turn without its cables wrapping it);
//  - speed: every motor speed beta' = -(L X')_k / r_k within speed_factor times the motor's
//    no-load speed omega_0 (Motor::free_speed: a motor turns faster only when the load
//    drives it, and then the envelope gives it no torque at all).
// The torque guard: no torque beyond Motor::torque_limit's envelope at the measured motor
// speeds (|tau_k| <= max(0, tau_s (1 - |beta_k'| / omega_0)), Robot::torque_limits) leaves
// the process: a command beyond it is replaced by the envelope's bound of its sign, and the
// caller flags and counts it. Nothing here allocates after construction.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>

#include "cablerobot/model/robot.hpp"

namespace cablerobot::realtime {

/// Why a state was refused (the index of its counter).
enum class Refusal : int {
  kTimeRange = 0,  ///< the first state's time is outside the desired motion [0, T]
  kTimeBackward,   ///< earlier than the last accepted state
  kTimeJump,       ///< more than max_time_step after the last accepted state
  kPose,           ///< a body outside the reach box, or an angle beyond pi
  kSpeed,          ///< a motor speed beyond speed_factor x its no-load speed
  kController,     ///< the model or the controller failed there (or gave non-finite torques)
};
inline constexpr int kRefusalKinds = 6;
/// Short name of a reason for the counters: "time range", "time backward", ...
const char* to_string(Refusal reason);

/// Defaults of the checks (ServerSettings, the executable's options).
inline constexpr double kDefaultMaxTimeStep = 0.1;  ///< [s]: 100 periods at 1 kHz
inline constexpr double kDefaultSpeedFactor = 2.0;

/// What a refused state broke, for the message (plain data: recording it allocates nothing).
struct RefusalRecord {
  Refusal reason = Refusal::kTimeRange;
  std::uint32_t sequence = 0;
  double time = 0.0;
  int index = -1;      ///< the coordinate (pose) or motor (speed); -1 for a time
  double value = 0.0;  ///< what came (a time, coordinate, speed)
  double bound = 0.0;  ///< the bound it broke (the last accepted time for a backward step)
};

class StateValidator {
 public:
  /// @throws std::invalid_argument for max_time_step or speed_factor not finite and > 0.
  StateValidator(const Robot& robot, double trajectory_duration, double max_time_step,
                 double speed_factor);

  /// Checks the state x = [X; X'] at plant time t against the bounds and the last accepted
  /// state (none before the first accept()). True if it can be used; otherwise `record`
  /// says why. The motor speeds of an accepted state are then in speeds(). Allocates
  /// nothing (a zero-length cable segment, an exception of the model, is refused as kPose).
  bool check(std::uint32_t sequence, double t, const Eigen::Ref<const Eigen::VectorXd>& x,
             RefusalRecord& record);
  /// Takes the state last checked (true) as the last accepted one.
  void accept(double t);
  bool has_accepted() const { return has_accepted_; }
  double last_accepted_time() const { return last_time_; }

  /// Motor speeds of the last checked state (valid after check() returned true) [rad/s].
  const Eigen::VectorXd& speeds() const { return speeds_; }
  /// The speeds of the last accepted state (zero before any) [rad/s].
  const Eigen::VectorXd& accepted_speeds() const { return accepted_speeds_; }

  /// The torque guard at motor speeds `speeds`: every |tau_k| beyond the envelope bound
  /// max(0, Motor::torque_limit(speed_k)) is replaced by the bound of its sign. Returns the
  /// number of torques replaced; `excess` is set to the largest |tau_k| - bound among them
  /// (0 if none) [N m]. Non-finite torques must be caught before (they are not replaced).
  int limit(const Eigen::Ref<const Eigen::VectorXd>& speeds, Eigen::Ref<Eigen::VectorXd> tau,
            double& excess);

  const Eigen::Vector3d& reach_lower() const { return lower_; }
  const Eigen::Vector3d& reach_upper() const { return upper_; }
  double max_time_step() const { return max_time_step_; }
  double speed_factor() const { return speed_factor_; }
  double trajectory_duration() const { return duration_; }
  /// The speed bound of motor k [rad/s].
  double max_speed(int k) const { return max_speed_(k); }
  const Robot& robot() const { return robot_; }

 private:
  const Robot& robot_;
  double duration_, max_time_step_, speed_factor_;
  Eigen::Vector3d lower_, upper_;
  Eigen::VectorXd max_speed_, speeds_, accepted_speeds_, limits_;
  ModelEvaluation ws_;
  bool has_accepted_ = false;
  double last_time_ = 0.0;
};

/// "its time is 1e+300 s, 1e+300 s after the last accepted state's (t = 0 s), more than the
/// largest step of 0.1 s" and so on (allocates: for the report, not for the cycle).
std::string describe(const RefusalRecord& record, const StateValidator& validator);

}  // namespace cablerobot::realtime
