// Closed-loop simulation of a cable robot with a controller (docs/simulation.md).
//
// Plant: Mt X'' + Nt X' + h + D = -L^T diag(1/r) tau with the plant's payload, integrated by
// CVODE (BDF, dense Newton) on x = [X; X']. Timing of the controller:
//   continuous (default)  feedback tau(t, x) evaluated from the current state inside the
//                         right-hand side; the gain re-solved every 1/gain_rate s and held;
//                         CVODE stops at every gain update (the right-hand side jumps there).
//   exact                 the gain re-solved at every right-hand-side evaluation (the fidelity
//                         reference of the continuous law; slow).
//   sampled               torques computed at every 1/control_rate s and held (zero-order
//                         hold); the gain re-solved at the first control sample at or after
//                         each gain update. Before the run and at every gain update the
//                         linearised ZOH loop is checked: spectral radius > 1 is an error
//                         (with the measurement and computation delays in the loop).
// Plant options (all off by default; docs/simulation.md "Plant options"): motors that
// saturate at the torque-speed envelope, Gaussian noise on the state the controller sees, a
// measurement delay and a computation delay of one control sample (sampled timing).
// Monitors at every output sample: see SimulationResult.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "cablerobot/control/controller.hpp"
#include "cablerobot/model/robot.hpp"
#include "cablerobot/simulation/constraints.hpp"
#include "cablerobot/simulation/cvode_integrator.hpp"
#include "cablerobot/simulation/interrupt.hpp"
#include "cablerobot/simulation/simulation_error.hpp"
#include "cablerobot/trajectory/trajectory.hpp"

namespace cablerobot {

enum class TimingMode { kContinuous, kExact, kSampled };

/// "continuous" / "exact" / "sampled". @throws std::invalid_argument.
TimingMode parse_timing_mode(const std::string& name);
std::string to_string(TimingMode mode);

/// How a state-dependent gain (SDRE) behaves between its updates in continuous timing
/// (docs/simulation.md "Gain hold").
///   zero_order   held between updates every 1/gain_rate s; the integrator stops at every
///                update (the right-hand side jumps there): one step per gain period at least.
///   first_order  extrapolated linearly in time from the last two updates (continuous between
///                updates); the gain is updated at the integrator's own steps, at most
///                gain_rate times and at least once every max_gain_interval s, so the
///                integrator steps as the motion allows. Controllers with internal state and
///                runs with measurement noise need the events every 1/gain_rate s: they run
///                zero_order (SimulationResult::gain_hold says which ran).
enum class GainHold { kZeroOrder, kFirstOrder };

/// "zero_order" / "first_order". @throws std::invalid_argument.
GainHold parse_gain_hold(const std::string& name);
std::string to_string(GainHold hold);

/// Settings of one run (Python: the keyword arguments of cablerobot.simulate).
struct SimulationSettings {
  double payload = 0.0;    ///< the plant's payload [kg]
  double duration = -1.0;  ///< [s]; < 0: the trajectory's duration
  TimingMode timing = TimingMode::kContinuous;
  double gain_rate = 1000.0;     ///< gain updates per second [Hz]
  double control_rate = 1000.0;  ///< torque samples per second, sampled timing [Hz]
  double output_dt = 1e-3;       ///< monitor sample interval [s]
  double rtol = 1e-8;            ///< CVODE relative tolerance, every state
  double atol = 1e-10;           ///< CVODE absolute tolerance of the coordinates X [m, rad]
  /// CVODE absolute tolerance of the velocities X' [m/s, rad/s]; 0 (default): atol / 1 ms.
  /// A velocity error of atol / 1 ms held over one 1 kHz gain period moves a coordinate by
  /// atol, so both tolerances ask for the same accuracy of X. Tighter velocity tolerances
  /// make CVODE resolve the tiny fast transients that every gain update excites (poles near
  /// -1.6e4 rad/s) instead of stepping over them: several times the steps for no gain in X
  /// (docs/simulation.md, measured).
  double atol_velocity = 0.0;
  /// Which constraints apply and their limits (default: all four, the robot file's limits).
  Constraints constraints;
  /// Stop at the first sample that breaks an active constraint (and only an active one).
  bool stop_on_violation = false;
  /// CVodeReInit at every gain update (continuous/sampled) instead of continuing across
  /// the gain jump. Off by default: docs/simulation.md shows the measured difference.
  bool restart_at_gain_update = false;
  /// Continuous timing with a state-dependent gain: see GainHold.
  GainHold gain_hold = GainHold::kFirstOrder;
  /// first_order: the longest time between two gain updates, the integrator's largest step
  /// [s] (bounds how stale the gain and how far its extrapolation can get).
  double max_gain_interval = 0.02;
  /// Skip the CARE solve of a gain update when the previous solution's gain is estimated
  /// within this relative error of the new one (GainUpdatePolicy::reuse_tolerance); 0: every
  /// update solves. Skipped solves are counted in
  /// SimulationResult::controller.gain_solves_skipped.
  double gain_tolerance = 0.0;

  // ---- plant options (docs/simulation.md "Plant options"); all off by default ----------
  /// The motors deliver the commanded torque clipped to the torque-speed envelope
  /// Robot::torque_limits at their current speeds (0 beyond the free speed); the clipping
  /// is recorded (SimulationResult::torque_clipping). Off: the command is applied whatever it
  /// is (the torque constraint reports the excess).
  bool saturate_motors = false;
  /// Standard deviation of the Gaussian noise added to every coordinate X the controller
  /// sees [m for positions, rad for angles]; >= 0.
  double measurement_noise_position = 0.0;
  /// Standard deviation of the noise on every velocity X' the controller sees [m/s, rad/s].
  double measurement_noise_velocity = 0.0;
  /// Seed of the run's own noise generator (std::mt19937_64): a run is a pure function of
  /// its settings. The noise is drawn once per control sample (sampled timing) or per gain
  /// update (continuous timing, held in between); "exact" timing takes no noise.
  std::uint64_t noise_seed = 0;
  /// The controller sees the state measured this long ago [s]: sampled timing only, a
  /// whole number of control periods (at most kMaxLoopDelaySamples with the computation
  /// delay). Before t = delay it sees the state at t = 0.
  double measurement_delay = 0.0;
  /// Sampled timing: the torque computed from control sample k is applied from sample k+1
  /// (one sample of computation); over the first period the first sample's torque.
  bool computation_delay = false;
  /// x(0) = [X; X'] (2n); empty: the desired state at t = 0.
  Eigen::VectorXd initial_state;
  long max_steps = 500000;  ///< CVODE steps allowed between two stops
  /// CVODE's largest step [s] (CVodeSetMaxStep); 0: unlimited. With the first-order gain
  /// hold the smaller of this and max_gain_interval.
  double max_step = 0.0;
  /// Asked every few milliseconds of the run (between right-hand-side evaluations); true
  /// stops it with Interrupted (Ctrl-C). Empty: the run is never interrupted.
  InterruptCheck interrupt;
};

/// The first sample of a run that breaks an active constraint (with stop_on_violation, where
/// it stopped); within one sample the first in kAllConstraints order.
struct LimitViolation {
  Constraint constraint = Constraint::kTorque;
  /// The limit's name: "torque_envelope", "max_tracking_error", "min_tension",
  /// "min_cable_distance" (the constraints in that order).
  std::string limit;
  double time = 0.0;
  double value = 0.0;        ///< the monitored value (margin, tension, distance, error)
  double limit_value = 0.0;  ///< the limit it broke
  int index = -1;            ///< motor / cable
  int index2 = -1;           ///< second cable of a pair
};

/// The largest delay of a sampled loop, measurement plus computation [control samples]: the
/// stability check of the loop grows by m states per sample of delay.
constexpr int kMaxLoopDelaySamples = 50;

/// What saturating motors could not deliver (SimulationSettings::saturate_motors), over the
/// output samples of a run.
struct TorqueClippingSummary {
  /// The largest |commanded - applied| [N m], its time and motor (index); value 0 and index
  /// -1 when no motor saturated.
  WorstSample max;
  long clipped_samples = 0;  ///< output samples where some motor was clipped
  double first_time = -1.0;  ///< the first of them [s]; -1 if none
};

/// Median, 99th percentile and maximum of a duration [microseconds].
struct TimingStatistics {
  long count = 0;
  double median_us = 0.0;
  double p99_us = 0.0;
  double max_us = 0.0;
  double mean_us = 0.0;
};

/// Everything recorded by a run; N samples, every output_dt (and at the end).
struct SimulationResult {
  Eigen::VectorXd t;                  ///< (N) [s]
  Eigen::MatrixXd X, Xd;              ///< (N x n) state
  Eigen::MatrixXd X_desired;          ///< (N x n)
  Eigen::MatrixXd torques;            ///< (N x m) tau applied at the sample [N m]
  Eigen::MatrixXd tensions;           ///< (N x m) T = (tau - j beta'' - c beta') / r [N]
  Eigen::MatrixXd motor_speeds;       ///< (N x m) beta' [rad/s]
  Eigen::MatrixXd torque_margin;      ///< (N x m) tau_s (1 - |beta'|/omega_0) - |tau| [N m]
  Eigen::VectorXd min_tension;        ///< (N) [N]
  Eigen::VectorXi min_tension_cable;  ///< (N)
  Eigen::VectorXd
      min_cable_distance;          ///< (N) between segments sharing no waypoint [m]; inf if none
  Eigen::MatrixXi cable_pair;      ///< (N x 2) cables of the closest segment pair; -1 if none
  Eigen::VectorXd position_error;  ///< (N) ||p_ee - p_ee,desired|| [m]
  /// (N x m) commanded minus applied torque [N m] (saturate_motors; else zero). With
  /// saturation `torques` are the applied ones, inside the envelope: the torque constraint
  /// (torque_margin) then holds by construction and this is what binds instead.
  Eigen::MatrixXd torque_clipping;

  bool stopped_early = false;  ///< stop_on_violation stopped the run before its end
  bool has_violation = false;  ///< some sample broke an active constraint (the first: `violation`)
  LimitViolation violation;
  /// Per constraint (kAllConstraints order, active or not): worst value, first violation and
  /// the margin at each sample, against settings.constraints' limits.
  ConstraintReports constraints;

  WorstSample max_position_error, min_torque_margin, min_tension_worst, min_cable_distance_worst,
      max_abs_torque;
  TorqueClippingSummary torque_clipping_summary;

  TimingStatistics gain_update_time;  ///< per gain update (state-dependent matrices + CARE)
  TimingStatistics feedback_time;     ///< per feedback (torque) evaluation
  ControllerDiagnostics controller;
  CvodeStatistics integrator;
  double max_spectral_radius = 0.0;  ///< sampled timing: largest ZOH closed-loop radius seen
  double wall_time_s = 0.0;          ///< the whole run
  std::string controller_name;
  std::string timing;
  /// The gain hold that ran ("zero_order" / "first_order"; see GainHold; "zero_order" for
  /// runs without gain updates between stops).
  std::string gain_hold;
};

/// Runs `controller` (fresh or reset; reset() is called) on the plant `robot`.
/// @throws std::invalid_argument for bad settings (sizes, rates, durations, tolerances).
/// @throws SimulationError for a CVODE failure, a missing stabilising gain, or a sampled
///         loop found unstable at its rate (the message gives the spectral radius).
/// @throws Interrupted when settings.interrupt asks the run to stop.
SimulationResult simulate(const Robot& robot, const Trajectory& trajectory, Controller& controller,
                          const SimulationSettings& settings);

/// The same, with a controller built from `controller_settings` (a pure function of its
/// inputs: what Python and the executable call).
SimulationResult simulate(const Robot& robot, const Trajectory& trajectory,
                          const ControllerSettings& controller_settings,
                          const SimulationSettings& settings);

/// The same, with the controller built from `model` (the controller's nominal robot) while
/// the plant is `plant`: the plant may differ from the controller's model in any parameter
/// (masses, inertias, motors, points), not only in the payload. The two robots must have the
/// same numbers of bodies and cables.
/// @throws std::invalid_argument if they do not (the message gives both sizes).
SimulationResult simulate(const Robot& plant, const Robot& model, const Trajectory& trajectory,
                          const ControllerSettings& controller_settings,
                          const SimulationSettings& settings);

/// Column names of the sample table (CSV header; also Python's save_csv), e.g. "t",
/// "X[B.x]", ..., "tau[c1]", ..., "min_tension", "min_tension_cable", ...
std::vector<std::string> sample_column_names(const Robot& robot);

/// The sample table of a result, one row per sample, columns as sample_column_names.
Eigen::MatrixXd sample_table(const SimulationResult& result);

/// Writes the sample table as CSV (simulation/csv.hpp: RFC 4180, 17 significant digits),
/// atomically. @throws OutputError (a std::runtime_error) if the file cannot be written.
void write_samples_csv(const Robot& robot, const SimulationResult& result, const std::string& path);

}  // namespace cablerobot
