// The controller process: a controller answering a plant's states with torques over UDP,
// every cycle, within a deadline (docs/embedded.md).
//
// Each cycle starts when a state datagram arrives: decode, check the sequence number
// (lost / out-of-order / duplicate states are counted; an old state is dropped), evaluate the
// desired motion at the state's time, compute the torques with the gain in use, send them
// back. Nothing in the cycle allocates (buffers and the controllers' workspaces are kept).
//
// The SDRE re-solves its gain from the state (a CARE: ~22 us median, ms in the worst case on
// a busy machine). Two policies:
//  - deadline policy on (default): the gain is solved on a second controller in a worker
//    thread from the latest state while the cycle goes on with the gain it has. An update not
//    finished by the next cycle is late: that cycle keeps the previous gain, flags its reply
//    (kTorqueGainHeld) and is counted; the new gain is used from the first cycle after it is
//    ready. A cycle's time is then independent of the CARE.
//  - off: the gain is solved in the cycle before the torques (what the simulator does), so a
//    slow CARE makes the reply late.
// A cycle whose time (arrival of the state to the reply sent) exceeds the deadline is a
// deadline miss (counted). When no state comes for `plant_timeout` s, the plant is lost: the
// controller sends its safe torques with kTorqueSafeStop, says so and stops; it never waits
// forever.
//
// Every state is checked before the controller sees it (StateValidator: time monotone and
// within a bounded step, pose within the robot's reach, motor speeds within the no-load
// speeds). A refused state is answered with the safe torques and kTorqueRefused, counted by
// reason and not used (the last accepted state stays the reference); `max_refusals` refused
// states in a row stop the server as a lost plant (safe-stop message, kStatesRefused). The
// same happens when the controller fails at an accepted state or gives non-finite torques.
// No reply carries a torque beyond the motor envelope at the measured speeds: such a command
// is replaced by the envelope's bound, flagged (kTorqueLimited) and counted.
#pragma once

#include <Eigen/Core>
#include <array>
#include <atomic>
#include <cstdio>
#include <memory>
#include <string>

#include "cablerobot/control/controller.hpp"
#include "cablerobot/realtime/protocol.hpp"
#include "cablerobot/realtime/state_validator.hpp"
#include "cablerobot/realtime/udp.hpp"
#include "cablerobot/trajectory/trajectory.hpp"

namespace cablerobot::realtime {

/// What the controller sends when it stops without a plant.
enum class SafeTorques {
  kHold,  ///< the static torques that hold the last measured pose (the controller's model)
  kZero,  ///< zero torques (for machines whose brakes take over)
};

struct ServerSettings {
  double rate = 1000.0;               ///< the plant's state rate [Hz] (for the deadline default)
  double deadline = 0.0;              ///< per-cycle deadline [s]; 0: half a period
  bool deadline_policy = true;        ///< asynchronous gain update, keep the previous gain if late
  double first_state_timeout = 10.0;  ///< wait this long for the first state [s]
  double plant_timeout = 0.1;         ///< then: no state for this long = plant lost [s]
  SafeTorques safe_torques = SafeTorques::kHold;
  /// Largest plant-time step from the last accepted state to the next [s].
  double max_time_step = kDefaultMaxTimeStep;
  /// Motor speeds are accepted up to this times their no-load speed.
  double speed_factor = kDefaultSpeedFactor;
  /// This many refused states in a row stop the server (>= 1).
  int max_refusals = 10;
  /// Skip a gain update's CARE solve when the previous solution's gain is estimated within
  /// this relative error (GainUpdatePolicy::reuse_tolerance; 0: every update solves). The
  /// hold stays zero-order: the process applies each gain from the cycle after it is ready.
  double gain_tolerance = 0.0;
};

/// Why run() returned.
enum class StopReason {
  kPlantFinished,  ///< the plant sent a state with kStateFinal
  kPlantLost,      ///< no state for plant_timeout s (safe torques sent)
  kNoPlant,        ///< no first state within first_state_timeout s
  kInterrupted,    ///< the stop flag was set (Ctrl-C, SIGTERM)
  kStatesRefused,  ///< max_refusals states in a row refused (safe torques sent)
};
const char* to_string(StopReason reason);

/// Counters and timing of a session.
struct ServerStatistics {
  long cycles = 0;            ///< states answered
  long deadline_misses = 0;   ///< cycles longer than the deadline
  long late_gain_cycles = 0;  ///< cycles that kept the previous gain (update not ready)
  long gain_updates = 0;      ///< gains solved (and used)
  long gain_failures = 0;     ///< updates that found no stabilising gain (previous kept)
  long lost_states = 0;       ///< sequence numbers skipped
  long out_of_order = 0;      ///< states older than (or equal to) one already answered: dropped
  long malformed = 0;         ///< datagrams that did not decode (wrong size, magic, NaN, ...)
  long send_failures = 0;     ///< replies the kernel did not take
  long refused = 0;           ///< states refused (answered with the safe torques), all reasons
  std::array<long, kRefusalKinds> refused_by{};  ///< per Refusal
  int refused_in_a_row = 0;                      ///< refused since the last accepted state
  RefusalRecord last_refusal;                    ///< valid when refused > 0
  long limited_replies = 0;     ///< replies with a torque replaced by its envelope bound
  long limited_torques = 0;     ///< torques replaced
  double largest_excess = 0.0;  ///< largest |command| - bound among them [N m]
  double deadline_s = 0.0;
  double last_time = 0.0;               ///< plant time of the last state accepted [s]
  std::uint32_t last_sequence = 0;      ///< of the last state answered (accepted or refused)
  std::string last_failure;             ///< message of the last gain failure / malformed datagram
  std::string last_controller_failure;  ///< message of the last kController refusal

  /// Of gain_updates, those that kept the previous CARE solution (ServerSettings::gain_tolerance).
  long gain_solves_skipped = 0;
};

class ControllerServer {
 public:
  /// `make` builds a fresh controller (called twice for a state-dependent gain: one for the
  /// cycle, one for the worker thread). The robot and trajectory must outlive the server.
  /// @throws std::invalid_argument for bad settings, ControlError if the initial gain fails.
  ControllerServer(const Robot& robot, const Trajectory& trajectory,
                   const ControllerSettings& controller, const ServerSettings& settings,
                   UdpSocket& socket);
  ~ControllerServer();
  ControllerServer(const ControllerServer&) = delete;
  ControllerServer& operator=(const ControllerServer&) = delete;

  /// Serves states until the plant finishes, is lost, never comes, or `stop` becomes true
  /// (checked at least every 50 ms). `report` (if set) is checked after every cycle: when
  /// true, statistics are printed to stdout and it is reset (SIGUSR1 in the executable).
  StopReason run(const std::atomic<bool>& stop, std::atomic<bool>* report = nullptr);

  const ServerStatistics& statistics() const { return stats_; }
  const CycleTimes& cycle_times() const { return cycle_times_; }
  const CycleTimes& gain_times() const { return gain_times_; }
  /// The torques sent last (the safe torques after a stop).
  const Eigen::VectorXd& last_torques() const { return tau_; }
  /// Prints the counters and the timing (median, p99, max) to `out`.
  void print_statistics(std::FILE* out) const;
  /// The last refusal in words: "state #2 at t = 1e+300 s: its time ..." (allocates).
  std::string describe_last_refusal() const;
  const StateValidator& validator() const { return validator_; }

 private:
  struct Worker;
  bool serve_cycle(const sockaddr_in& from, const MessageHeader& header, double received,
                   RefusalRecord& record);
  bool refuse(const sockaddr_in& to, const MessageHeader& header, const RefusalRecord& record);
  void safe_torques(bool report);
  void guard(const Eigen::VectorXd& speeds, std::uint16_t& flags);
  void safe_stop(const sockaddr_in* to);

  const Robot& robot_;
  const Trajectory& trajectory_;
  ServerSettings settings_;
  UdpSocket& socket_;
  std::unique_ptr<Controller> controller_;
  std::unique_ptr<Worker> worker_;  // deadline policy with a state-dependent gain
  DesiredMotion desired_;
  StateValidator validator_;
  Eigen::VectorXd x_;      // the last accepted state (before any: the desired start)
  Eigen::VectorXd state_;  // the state being checked / served
  Eigen::VectorXd tau_;
  Eigen::VectorXd zero_n_, hold_tensions_;
  ModelEvaluation hold_model_;  // for the holding torques (allocation-free)
  MessageBuffer in_, out_;
  ServerStatistics stats_;
  CycleTimes cycle_times_, gain_times_;
  bool have_plant_ = false;
  sockaddr_in plant_{};
};

}  // namespace cablerobot::realtime
