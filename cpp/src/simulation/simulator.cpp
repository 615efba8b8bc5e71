// The closed-loop simulator: validation of the settings, the events of a run and the run
// itself. Its parts, each with a private header in this directory: the closed loop as an ODE
// (closed_loop.cpp), what the controller sees (measurement.cpp), the times of events and
// samples (event_clock.cpp) and the records of a run (recorder.cpp).
#include "cablerobot/simulation/simulator.hpp"

#include "cablerobot/simulation/csv.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <new>
#include <sstream>
#include <stdexcept>

#include "cablerobot/base/format.hpp"
#include "closed_loop.hpp"
#include "event_clock.hpp"
#include "measurement.hpp"
#include "recorder.hpp"
#include "simulator_common.hpp"

namespace cablerobot {
using namespace simulator_detail;  // the simulator's parts (the private headers above)
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

constexpr double kMinPeriod = 1e-6;          // 1000 kTimeTolerance
constexpr double kMaxRecordedValues = 32e6;  // 256 MB of samples
constexpr long kMaxSteps = 1000000000;       // CVODE steps between two stops
// Default absolute tolerance of the velocities: atol / this [s] (see SimulationSettings).
constexpr double kVelocityTolerancePeriod = 1e-3;
// A sampled loop whose linearised spectral radius exceeds 1 by more than this is unstable.
constexpr double kSpectralRadiusTolerance = 1e-6;

void require_positive(const char* name, double value, const char* unit) {
  if (!(value > 0.0) || !std::isfinite(value))
    throw std::invalid_argument(std::string("simulate fails: ") + name +
                                " must be a positive number" + unit + ", got " +
                                format_number(value));
}

// What happens at time t in state x (before the integrator continues from t): a gain update
// (continuous timing), or a control sample with its torques held and, after a gain update,
// the stability check of the sampled loop (the largest spectral radius goes into
// max_spectral_radius). `tau` is scratch. Returns whether the right-hand side jumps at t
// so that the integrator is to be restarted there.
bool handle_events(double t, const VectorXd& x, const SimulationSettings& settings,
                   EventClock& clock, ClosedLoop& loop, Controller& controller, VectorXd& tau,
                   double& max_spectral_radius) {
  Measurement& measurement = loop.measurement();
  if (clock.take_continuous_gain_update(t)) {
    measurement.at_gain_update();
    loop.control_update(t, measurement.active() ? measurement.seen(x) : x, true);
    return settings.restart_at_gain_update;
  }
  if (!clock.take_control_sample(t)) return false;
  const VectorXd& seen = measurement.active() ? measurement.at_control_sample(x) : x;
  const bool gain_updated = clock.take_sampled_gain_updates(t);
  loop.control_update(t, seen, gain_updated, loop.close_interval(x));
  loop.feedback(t, seen, tau);
  loop.hold_computed_torques(tau);
  loop.open_interval(x);
  if (gain_updated && controller.has_feedback()) {
    const int delay = delay_samples(settings) + (settings.computation_delay ? 1 : 0);
    const double radius =
        zoh_spectral_radius(loop, controller, t, x, tau, 1.0 / settings.control_rate, delay);
    max_spectral_radius = std::max(max_spectral_radius, radius);
    if (radius > 1.0 + kSpectralRadiusTolerance)
      throw SimulationError(
          "simulate fails: the sampled-data loop is unstable at " +
          format_number(settings.control_rate) + " Hz: spectral radius " + format_number(radius) +
          " of the zero-order-hold closed loop linearised at t = " + format_number(t) + " s (" +
          controller.name() + " controller); raise control_rate or use timing='continuous'");
  }
  return settings.restart_at_gain_update;
}

// Per-sample vectors of record_due_sample (m each), kept for the run.
struct SampleScratch {
  explicit SampleScratch(int m)
      : commanded(VectorXd::Zero(m)), applied(VectorXd::Zero(m)), clipping(VectorXd::Zero(m)) {}
  VectorXd commanded, applied, clipping;
};

// Records the output sample due at t in state x, if one is: the torques applied there (held
// in sampled timing, else the feedback, with the gain re-solved first in exact timing) and
// the monitors. `tau` is scratch. Returns whether the sample broke an active constraint.
bool record_due_sample(double t, const VectorXd& x, const Robot& robot,
                       const SimulationSettings& settings, OutputSchedule& outputs,
                       ClosedLoop& loop, Recorder& recorder, SampleScratch& scratch) {
  if (!outputs.due(t)) return false;
  const int n = robot.num_coordinates();
  const DesiredMotion& d = loop.desired(t);
  VectorXd& tau = scratch.commanded;
  if (settings.timing == TimingMode::kSampled) {
    tau = loop.held_torques();
  } else {
    if (settings.timing == TimingMode::kExact) loop.update_gain(t, x);
    Measurement& measurement = loop.measurement();
    if (measurement.active())
      loop.feedback(t, measurement.seen(x), tau);
    else
      loop.feedback(t, x, tau);
  }
  robot.evaluate(x.head(n), x.tail(n), settings.payload, loop.plant());
  loop.apply(tau, scratch.applied, scratch.clipping);
  const bool broken = recorder.record(outputs.next_row(), outputs.next_time(), x, d,
                                      scratch.applied, scratch.clipping, loop.plant());
  outputs.advance();
  return broken;
}

// The first-order gain hold's run from t = 0 (state x, gain updated there) to T: one CVODE
// step at a time, never past the next breakpoint or the end; the output samples inside a
// step are CVODE's interpolation (recorded before the gain changes at the step's end); the
// gain updated at a step's end when 1/gain_rate has passed since the last update (the
// integrator's largest step is max_gain_interval). The right-hand side changes only at a
// step's end, where CVODE continues with its history (as at a zero-order update). At most
// max_steps steps between two breakpoints. Returns whether a sample stopped the run.
bool run_first_order(VectorXd& x, double T, const Robot& robot, const SimulationSettings& settings,
                     EventClock& clock, OutputSchedule& outputs, CvodeIntegrator& integrator,
                     ClosedLoop& loop, Recorder& recorder, SampleScratch& scratch, bool stop) {
  const bool stops = settings.stop_on_violation;
  const double gain_period = 1.0 / settings.gain_rate;
  double t = 0.0, last_gain = 0.0;
  long steps = 0;
  while (!stop && t < T - kTimeTolerance) {
    const double next_stop = clock.next_stop();
    integrator.step(next_stop);
    const double t_step = integrator.time();
    if (++steps > settings.max_steps)
      throw SimulationError(
          "simulate fails: CVODE CVode returned CV_TOO_MUCH_WORK at t = " + format_number(t_step) +
          " (more than max_steps = " + std::to_string(settings.max_steps) +
          " steps before t = " + format_number(next_stop) + ")");
    while (!stop && outputs.before(t_step)) {
      const double t_out = outputs.next_time();
      integrator.interpolate(t_out, x);
      stop =
          record_due_sample(t_out, x, robot, settings, outputs, loop, recorder, scratch) && stops;
    }
    if (stop) break;
    x = integrator.state();
    t = t_step;
    const bool at_stop = std::abs(t - next_stop) <= kTimeTolerance;
    const bool restart = at_stop && clock.pass_breakpoint(t);
    if (at_stop) steps = 0;
    if (t < T - kTimeTolerance && t - last_gain >= gain_period - kTimeTolerance) {
      loop.update_gain(t, x);
      last_gain = t;
    }
    if (restart) integrator.restart(t, x);
    stop = record_due_sample(t, x, robot, settings, outputs, loop, recorder, scratch) && stops;
  }
  return stop;
}

// What a run can resolve and hold: times closer than kTimeTolerance are one event, so
// durations and periods below kMinPeriod would silently drop samples or simulate nothing
// (duration = 1e-12, gain_rate = 1e9); the recorded table is bounded in memory.
void validate_resolution(const Robot& robot, const SimulationSettings& s, double duration) {
  // "at least" for a duration or period, "at most" for a rate: one phrase, the bound, the unit.
  const auto too_fine = [](const char* name, double value, const char* unit, const char* side,
                           double bound) {
    return std::invalid_argument(
        std::string("simulate fails: ") + name + " " + format_number(value) + unit +
        " is beyond what the run resolves (" + side + " " + format_number(bound) + unit +
        ": events closer than 1e-9 s are merged)");
  };
  if (duration < kMinPeriod) throw too_fine("duration", duration, " s", "at least", kMinPeriod);
  if (s.output_dt < kMinPeriod)
    throw too_fine("output_dt", s.output_dt, " s", "at least", kMinPeriod);
  if (s.gain_rate > 1.0 / kMinPeriod)
    throw too_fine("gain_rate", s.gain_rate, " Hz", "at most", 1.0 / kMinPeriod);
  if (s.control_rate > 1.0 / kMinPeriod)
    throw too_fine("control_rate", s.control_rate, " Hz", "at most", 1.0 / kMinPeriod);
  if (s.max_steps > kMaxSteps)
    throw std::invalid_argument("simulate fails: max_steps must be at most " +
                                format_number(kMaxSteps) + ", got " + std::to_string(s.max_steps));
  const double columns = 1.0 + 3.0 * robot.num_coordinates() + 5.0 * robot.num_cables() + 6.0;
  const double samples = std::floor(duration / s.output_dt) + 2.0;
  if (samples * columns > kMaxRecordedValues)
    throw std::invalid_argument(
        "simulate fails: output_dt " + format_number(s.output_dt) + " s over " +
        format_number(duration) + " s records " + format_number(samples) + " samples of " +
        format_number(columns) + " values, more than " + format_number(kMaxRecordedValues) +
        " values (" + format_number(kMaxRecordedValues * 8 / 1e6) + " MB); raise output_dt");
}

// The plant options: standard deviations >= 0; delays only where the loop has them (the
// measurement delay in sampled timing, a whole number of control periods: a delayed
// continuous feedback would be a delay differential equation, which CVODE does not
// integrate); noise not with "exact" timing (no instants to draw it at).
void validate_plant_options(const SimulationSettings& s) {
  const auto fail = [](const std::string& what) {
    return std::invalid_argument("simulate fails: " + what);
  };
  for (auto [name, value] :
       {std::pair<const char*, double>{"measurement_noise_position", s.measurement_noise_position},
        {"measurement_noise_velocity", s.measurement_noise_velocity},
        {"measurement_delay", s.measurement_delay}})
    if (!(value >= 0.0) || !std::isfinite(value))
      throw fail(std::string(name) + " must be a finite number >= 0, got " + format_number(value));
  const bool noisy = s.measurement_noise_position > 0.0 || s.measurement_noise_velocity > 0.0;
  if (noisy && s.timing == TimingMode::kExact)
    throw fail(
        "measurement noise needs timing 'continuous' (drawn at every gain update) or "
        "'sampled' (at every control sample), got timing 'exact'");
  if (s.computation_delay && s.timing != TimingMode::kSampled)
    throw fail("computation_delay needs timing 'sampled', got timing '" + to_string(s.timing) +
               "'");
  if (s.measurement_delay == 0.0) return;
  if (s.timing != TimingMode::kSampled)
    throw fail(
        "measurement_delay needs timing 'sampled' (a delayed continuous feedback is a "
        "delay differential equation), got " +
        format_number(s.measurement_delay) + " s with timing '" + to_string(s.timing) + "'");
  if (!(s.control_rate > 0.0) || !std::isfinite(s.control_rate)) return;  // reported elsewhere
  const double periods = s.measurement_delay * s.control_rate;
  const int limit = kMaxLoopDelaySamples - (s.computation_delay ? 1 : 0);
  if (!(periods <= limit + 0.5))
    throw fail("measurement_delay must be at most " + std::to_string(limit) + " control periods (" +
               format_number(limit / s.control_rate) + " s at " + format_number(s.control_rate) +
               " Hz), got " + format_number(s.measurement_delay) + " s (" + format_number(periods) +
               " periods)");
  if (std::abs(periods - std::round(periods)) > 1e-6 * std::max(1.0, periods))
    throw fail("measurement_delay must be a whole number of control periods (1/control_rate = " +
               format_number(1.0 / s.control_rate) + " s), got " +
               format_number(s.measurement_delay) + " s (" + format_number(periods) + " periods)");
}

void validate(const Robot& robot, const Trajectory& trajectory, const SimulationSettings& s,
              double duration) {
  const int n = robot.num_coordinates();
  if (trajectory.num_coordinates() != n)
    throw std::invalid_argument(
        "simulate fails: the trajectory has " + std::to_string(trajectory.num_coordinates()) +
        " coordinates, robot '" + robot.description().name + "' has " + std::to_string(n));
  if (!std::isfinite(s.payload) || s.payload < 0.0)
    throw std::invalid_argument("simulate fails: payload must be a finite mass >= 0 kg, got " +
                                format_number(s.payload));
  require_positive("duration", duration, " of seconds");
  if (duration > trajectory.duration() * (1.0 + 1e-12) + kTimeTolerance)
    throw std::invalid_argument("simulate fails: duration " + format_number(duration) +
                                " s is longer than the trajectory (" +
                                format_number(trajectory.duration()) + " s)");
  require_positive("gain_rate", s.gain_rate, " (Hz)");
  require_positive("control_rate", s.control_rate, " (Hz)");
  require_positive("output_dt", s.output_dt, " of seconds");
  require_positive("rtol", s.rtol, "");
  require_positive("atol", s.atol, "");
  if (!(s.atol_velocity >= 0.0) || !std::isfinite(s.atol_velocity))
    throw std::invalid_argument(
        "simulate fails: atol_velocity must be >= 0 (0: atol / 1 ms), got " +
        format_number(s.atol_velocity));
  if (s.max_steps <= 0) throw std::invalid_argument("simulate fails: max_steps must be > 0");
  require_positive("max_gain_interval", s.max_gain_interval, " of seconds");
  if (!(s.max_step >= 0.0) || !std::isfinite(s.max_step))
    throw std::invalid_argument(
        "simulate fails: max_step must be a finite number >= 0 (0: unlimited), got " +
        format_number(s.max_step));
  if (!(s.gain_tolerance >= 0.0) || !std::isfinite(s.gain_tolerance))
    throw std::invalid_argument(
        "simulate fails: gain_tolerance must be a finite number >= 0 (0: every gain update "
        "solves), got " +
        format_number(s.gain_tolerance));
  validate_resolution(robot, s, duration);
  validate_plant_options(s);
  if (s.initial_state.size() != 0) {
    if (s.initial_state.size() != 2 * n)
      throw std::invalid_argument("simulate fails: initial_state has size " +
                                  std::to_string(s.initial_state.size()) + ", expected " +
                                  std::to_string(2 * n) + " ([X; X'])");
    if (!s.initial_state.allFinite())
      throw std::invalid_argument("simulate fails: initial_state is not finite");
  }
}

}  // namespace

TimingMode parse_timing_mode(const std::string& name) {
  if (name == "continuous") return TimingMode::kContinuous;
  if (name == "exact") return TimingMode::kExact;
  if (name == "sampled") return TimingMode::kSampled;
  throw std::invalid_argument(
      "simulate fails: timing must be 'continuous', 'exact' or "
      "'sampled', got '" +
      name + "'");
}

std::string to_string(TimingMode mode) {
  switch (mode) {
    case TimingMode::kContinuous:
      return "continuous";
    case TimingMode::kExact:
      return "exact";
    case TimingMode::kSampled:
      return "sampled";
  }
  return "unknown";
}

GainHold parse_gain_hold(const std::string& name) {
  if (name == "zero_order") return GainHold::kZeroOrder;
  if (name == "first_order") return GainHold::kFirstOrder;
  throw std::invalid_argument(
      "simulate fails: gain_hold must be 'zero_order' or 'first_order', got '" + name + "'");
}

std::string to_string(GainHold hold) {
  return hold == GainHold::kFirstOrder ? "first_order" : "zero_order";
}

static SimulationResult run_closed_loop(const Robot& robot, const Trajectory& trajectory,
                                        Controller& controller,
                                        const SimulationSettings& settings) {
  const auto wall_start = Clock::now();
  if (&controller.robot() != &robot &&
      (controller.robot().num_coordinates() != robot.num_coordinates() ||
       controller.robot().num_cables() != robot.num_cables()))
    throw std::invalid_argument(
        "simulate fails: the controller was made for a robot with other "
        "sizes");
  const double T = settings.duration < 0.0 ? trajectory.duration() : settings.duration;
  validate(robot, trajectory, settings, T);
  const int n = robot.num_coordinates();
  const TimingMode mode = settings.timing;

  OutputSchedule outputs(T, settings.output_dt);
  // A controller with internal state is advanced at the gain-update events as well; noise
  // in continuous timing is drawn there: then they happen for any controller.
  const bool noisy =
      settings.measurement_noise_position > 0.0 || settings.measurement_noise_velocity > 0.0;
  const bool noise_updates = mode == TimingMode::kContinuous && noisy;
  // The first-order hold: gain updates at the integrator's steps, no stops (GainHold).
  const bool first_order =
      mode == TimingMode::kContinuous && settings.gain_hold == GainHold::kFirstOrder &&
      controller.has_state_dependent_gain() && !controller.has_internal_state() && !noise_updates;
  GainUpdatePolicy policy;
  policy.first_order_hold = first_order;
  policy.reuse_tolerance = settings.gain_tolerance;
  controller.set_gain_update_policy(policy);
  controller.reset();
  ClosedLoop loop(robot, trajectory, controller, settings);
  Recorder recorder(robot, settings.constraints, outputs.size());
  SimulationResult& result = recorder.result;
  result.controller_name = controller.name();
  result.timing = to_string(mode);
  result.gain_hold = to_string(first_order ? GainHold::kFirstOrder : GainHold::kZeroOrder);

  VectorXd x(2 * n);
  if (settings.initial_state.size() != 0) {
    x = settings.initial_state;
  } else {
    const DesiredMotion& d0 = loop.desired(0.0);
    x << d0.X, d0.Xd;
  }

  CvodeOptions options;
  options.rtol = settings.rtol;
  options.atol = settings.atol;
  options.atol_per_state.resize(2 * n);
  options.atol_per_state.head(n).setConstant(settings.atol);
  options.atol_per_state.tail(n).setConstant(settings.atol_velocity > 0.0
                                                 ? settings.atol_velocity
                                                 : settings.atol / kVelocityTolerancePeriod);
  options.max_steps = settings.max_steps;
  options.interrupt = settings.interrupt;
  options.max_step = settings.max_step;
  if (first_order && !(settings.max_step > 0.0 && settings.max_step < settings.max_gain_interval))
    options.max_step = settings.max_gain_interval;
  CvodeIntegrator integrator(loop, options);

  EventClock clock(settings,
                   !first_order && (controller.has_state_dependent_gain() ||
                                    controller.has_internal_state() || noise_updates),
                   trajectory, T);
  VectorXd tau(robot.num_cables());
  SampleScratch scratch(robot.num_cables());
  // A sample that breaks an active constraint ends the run with stop_on_violation.
  const bool stops = settings.stop_on_violation;

  double t = 0.0;
  handle_events(0.0, x, settings, clock, loop, controller, tau, result.max_spectral_radius);
  if (mode == TimingMode::kExact || first_order) loop.update_gain(0.0, x);
  integrator.restart(0.0, x);
  bool stop = record_due_sample(0.0, x, robot, settings, outputs, loop, recorder, scratch) && stops;

  if (first_order) {
    stop = run_first_order(x, T, robot, settings, clock, outputs, integrator, loop, recorder,
                           scratch, stop);
  }
  while (!first_order && !stop && t < T - kTimeTolerance) {
    const double next_stop = clock.next_stop();
    // Samples before it, interpolated by CVODE.
    while (!stop && outputs.before(next_stop)) {
      const double t_out = outputs.next_time();
      x = integrator.advance(t_out, next_stop);
      stop =
          record_due_sample(t_out, x, robot, settings, outputs, loop, recorder, scratch) && stops;
    }
    if (stop) break;
    x = integrator.advance(next_stop, next_stop);
    t = next_stop;
    bool restart = clock.pass_breakpoint(t);
    if (t < T - kTimeTolerance)
      restart =
          handle_events(t, x, settings, clock, loop, controller, tau, result.max_spectral_radius) ||
          restart;
    if (restart) integrator.restart(t, x);
    stop = record_due_sample(t, x, robot, settings, outputs, loop, recorder, scratch) && stops;
  }

  result.stopped_early = stop && !outputs.done();
  recorder.finish();
  result.gain_update_time = loop.gain_times.statistics();
  result.feedback_time = loop.feedback_times.statistics();
  result.controller = controller.diagnostics();
  result.integrator = integrator.statistics();
  result.wall_time_s = seconds_since(wall_start);
  return result;
}

// Bad settings are std::invalid_argument, found before the run starts; whatever fails once
// it runs is numerical (the model at a singular pose, a non-finite state, a gain): a
// SimulationError that says so, never an "input error" (issue: an overflowing state read
// "evaluate fails: X[0] is not finite", a ValueError, and the CLI called it a usage error).
SimulationResult simulate(const Robot& robot, const Trajectory& trajectory, Controller& controller,
                          const SimulationSettings& settings) {
  if (&controller.robot() != &robot &&
      (controller.robot().num_coordinates() != robot.num_coordinates() ||
       controller.robot().num_cables() != robot.num_cables()))
    throw std::invalid_argument(
        "simulate fails: the controller was made for a robot with other "
        "sizes");
  validate(robot, trajectory, settings,
           settings.duration < 0.0 ? trajectory.duration() : settings.duration);
  if (settings.timing == TimingMode::kExact && controller.has_internal_state())
    throw std::invalid_argument(
        "simulate fails: timing 'exact' has no update events to advance "
        "the " +
        controller.name() +
        " controller's integral or payload estimate; use 'continuous' "
        "or 'sampled'");
  try {
    return run_closed_loop(robot, trajectory, controller, settings);
  } catch (const SimulationError&) {
    throw;
  } catch (const Interrupted&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::exception& error) {
    throw SimulationError(std::string("simulate fails: the run failed numerically: ") +
                          error.what());
  }
}

SimulationResult simulate(const Robot& robot, const Trajectory& trajectory,
                          const ControllerSettings& controller_settings,
                          const SimulationSettings& settings) {
  const auto start = Clock::now();
  std::unique_ptr<Controller> controller = make_controller(robot, controller_settings);
  SimulationResult result = simulate(robot, trajectory, *controller, settings);
  result.wall_time_s = seconds_since(start);
  return result;
}

SimulationResult simulate(const Robot& plant, const Robot& model, const Trajectory& trajectory,
                          const ControllerSettings& controller_settings,
                          const SimulationSettings& settings) {
  if (model.num_bodies() != plant.num_bodies() || model.num_cables() != plant.num_cables())
    throw std::invalid_argument(
        "simulate fails: the controller's model robot '" + model.description().name + "' has " +
        std::to_string(model.num_bodies()) + " bodies and " + std::to_string(model.num_cables()) +
        " cables, the plant '" + plant.description().name + "' has " +
        std::to_string(plant.num_bodies()) + " bodies and " + std::to_string(plant.num_cables()));
  const auto start = Clock::now();
  std::unique_ptr<Controller> controller = make_controller(model, controller_settings);
  SimulationResult result = simulate(plant, trajectory, *controller, settings);
  result.wall_time_s = seconds_since(start);
  return result;
}

// ---- sample table, CSV --------------------------------------------------------------------

std::vector<std::string> sample_column_names(const Robot& robot) {
  static const char* kCoordinates[6] = {"x", "y", "z", "psi", "theta", "phi"};
  const RobotDescription& d = robot.description();
  std::vector<std::string> coordinate_names, cable_names;
  for (const Body& body : d.bodies)
    for (const char* c : kCoordinates) coordinate_names.push_back(body.name + "." + c);
  for (const Cable& cable : d.cables) cable_names.push_back(cable.name);
  std::vector<std::string> names{"t"};
  for (const char* group : {"X", "Xd", "X_desired"})
    for (const auto& c : coordinate_names) names.push_back(std::string(group) + "[" + c + "]");
  for (const char* group : {"torque", "tension", "motor_speed", "torque_margin"})
    for (const auto& c : cable_names) names.push_back(std::string(group) + "[" + c + "]");
  for (const char* extra : {"min_tension", "min_tension_cable", "min_cable_distance",
                            "cable_pair_a", "cable_pair_b", "position_error"})
    names.push_back(extra);
  return names;
}

Eigen::MatrixXd sample_table(const SimulationResult& r) {
  const Eigen::Index N = r.t.size();
  const Eigen::Index n = r.X.cols(), m = r.torques.cols();
  MatrixXd table(N, 1 + 3 * n + 4 * m + 6);
  table.col(0) = r.t;
  table.middleCols(1, n) = r.X;
  table.middleCols(1 + n, n) = r.Xd;
  table.middleCols(1 + 2 * n, n) = r.X_desired;
  table.middleCols(1 + 3 * n, m) = r.torques;
  table.middleCols(1 + 3 * n + m, m) = r.tensions;
  table.middleCols(1 + 3 * n + 2 * m, m) = r.motor_speeds;
  table.middleCols(1 + 3 * n + 3 * m, m) = r.torque_margin;
  const Eigen::Index e = 1 + 3 * n + 4 * m;
  table.col(e) = r.min_tension;
  table.col(e + 1) = r.min_tension_cable.cast<double>();
  table.col(e + 2) = r.min_cable_distance;
  table.col(e + 3) = r.cable_pair.col(0).cast<double>();
  table.col(e + 4) = r.cable_pair.col(1).cast<double>();
  table.col(e + 5) = r.position_error;
  return table;
}

void write_samples_csv(const Robot& robot, const SimulationResult& result,
                       const std::string& path) {
  write_csv_table(path, sample_column_names(robot), sample_table(result));
}

}  // namespace cablerobot
