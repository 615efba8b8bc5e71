// The one field list of a run's settings (SimulationSettings, simulator.hpp): each field's
// name (the Python keyword and attribute), where a scenario or study file gives it (table and
// key), its range check and its description. The scenario reader (scenario.cpp) reads the
// [timing] and [plant] tables from this list, the bindings generate _core.SimulationSettings
// from it (bindings/simulation.cpp), and cablerobot.simulate passes its keywords on by these
// names. A new run option: one member of SimulationSettings, one line here, its test
// (docs/architecture.md "One run description").
#pragma once

#include <array>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "cablerobot/simulation/simulator.hpp"

namespace cablerobot {

/// What a file's value must satisfy (simulate() checks the combinations again).
enum class RunSettingCheck {
  kAny,          ///< any value of the type (finite for numbers)
  kPositive,     ///< > 0 (integers: from 1 to 1e9)
  kNonNegative,  ///< >= 0
};

/// One field of SimulationSettings.
template <class M>
struct RunSetting {
  const char* name;   ///< member name = Python keyword = the key in the file
  const char* table;  ///< the file's table ("timing", "plant"); nullptr: not read generically
  const char* key;    ///< the key in that table
  M SimulationSettings::*member;
  RunSettingCheck check;
  const char* doc;  ///< one line, with the unit
};

template <class M>
constexpr RunSetting<M> run_setting(const char* name, const char* table, const char* key,
                                    M SimulationSettings::*member, RunSettingCheck check,
                                    const char* doc) {
  return {name, table, key, member, check, doc};
}

/// The names of an enum field's values in files and Python (the parse/to_string names); an
/// enum field of the list needs one specialisation.
template <class E>
struct RunSettingChoices;
template <>
struct RunSettingChoices<TimingMode> {
  static constexpr std::array<std::pair<const char*, TimingMode>, 3> values{
      {{"continuous", TimingMode::kContinuous},
       {"exact", TimingMode::kExact},
       {"sampled", TimingMode::kSampled}}};
};
template <>
struct RunSettingChoices<GainHold> {
  static constexpr std::array<std::pair<const char*, GainHold>, 2> values{
      {{"zero_order", GainHold::kZeroOrder}, {"first_order", GainHold::kFirstOrder}}};
};

/// Calls visit(field) for every field of run_setting_fields().
template <class Visitor>
void for_each_run_setting(Visitor&& visit);

/// Every field of SimulationSettings except the interrupt callback, in the bound order.
/// payload and duration are read by the scenario reader itself ([payload].plant, the top
/// level's duration, with their own rules), constraints and initial_state are not in files.
inline auto run_setting_fields() {
  using S = SimulationSettings;
  using C = RunSettingCheck;
  return std::make_tuple(
      run_setting("payload", nullptr, "", &S::payload, C::kNonNegative, "the plant's payload [kg]"),
      run_setting("duration", nullptr, "", &S::duration, C::kPositive,
                  "[s]; < 0 (the default): the trajectory's"),
      run_setting("timing", "timing", "mode", &S::timing, C::kAny, "continuous, exact or sampled"),
      run_setting("gain_rate", "timing", "gain_rate", &S::gain_rate, C::kPositive,
                  "gain updates per second [Hz]"),
      run_setting("control_rate", "timing", "control_rate", &S::control_rate, C::kPositive,
                  "torque samples per second, sampled timing [Hz]"),
      run_setting("output_dt", "timing", "output_dt", &S::output_dt, C::kPositive,
                  "monitor sample interval [s]"),
      run_setting("rtol", "timing", "rtol", &S::rtol, C::kPositive, "CVODE relative tolerance"),
      run_setting("atol", "timing", "atol", &S::atol, C::kPositive,
                  "CVODE absolute tolerance of X"),
      run_setting("atol_velocity", "timing", "atol_velocity", &S::atol_velocity, C::kNonNegative,
                  "CVODE absolute tolerance of X'; 0: atol / 1 ms"),
      run_setting("constraints", nullptr, "", &S::constraints, C::kAny,
                  "which constraints apply and their limits"),
      run_setting("stop_on_violation", "timing", "stop_on_violation", &S::stop_on_violation,
                  C::kAny, "stop at the first sample that breaks an active constraint"),
      run_setting("restart_at_gain_update", "timing", "restart_at_gain_update",
                  &S::restart_at_gain_update, C::kAny, "CVodeReInit at every gain update"),
      run_setting("gain_hold", "timing", "gain_hold", &S::gain_hold, C::kAny,
                  "zero_order or first_order (continuous timing, state-dependent gain)"),
      run_setting("max_gain_interval", "timing", "max_gain_interval", &S::max_gain_interval,
                  C::kPositive, "first_order: longest time between gain updates [s]"),
      run_setting("gain_tolerance", "timing", "gain_tolerance", &S::gain_tolerance, C::kNonNegative,
                  "skip a CARE solve when the kept gain is estimated within this relative "
                  "error; 0: always"),
      run_setting("initial_state", nullptr, "", &S::initial_state, C::kAny,
                  "x(0) = [X; X'] (2n); empty: the desired state at t = 0"),
      run_setting("max_steps", "timing", "max_steps", &S::max_steps, C::kPositive,
                  "CVODE steps allowed between two stops"),
      run_setting("max_step", "timing", "max_step", &S::max_step, C::kNonNegative,
                  "CVODE's largest step [s]; 0: unlimited"),
      // The plant options (docs/simulation.md "Plant options"), all off by default.
      run_setting("saturate_motors", "plant", "saturate_motors", &S::saturate_motors, C::kAny,
                  "clip the torques to the torque-speed envelope"),
      run_setting("measurement_noise_position", "plant", "measurement_noise_position",
                  &S::measurement_noise_position, C::kNonNegative,
                  "std of the noise on the coordinates the controller sees [m, rad]"),
      run_setting("measurement_noise_velocity", "plant", "measurement_noise_velocity",
                  &S::measurement_noise_velocity, C::kNonNegative,
                  "std of the noise on the velocities [m/s, rad/s]"),
      run_setting("noise_seed", "plant", "noise_seed", &S::noise_seed, C::kNonNegative,
                  "seed of the run's noise"),
      run_setting("measurement_delay", "plant", "measurement_delay", &S::measurement_delay,
                  C::kNonNegative, "age of the state the controller sees [s] (sampled timing)"),
      run_setting("computation_delay", "plant", "computation_delay", &S::computation_delay, C::kAny,
                  "sampled timing: each torque applied one control sample late"));
}

/// Checks the fields `names` of `settings` against their RunSettingCheck (numbers finite;
/// positive; >= 0); the combinations are simulate()'s (a default such as duration's -1 is
/// a value of its own: check only the fields given).
/// @throws std::invalid_argument "<where> fails: <name> must be ..., got <value>", or for a
///         name that is no field "<where> fails: unknown setting '<name>', expected one of ...".
void check_run_settings(const SimulationSettings& settings, const std::vector<std::string>& names,
                        const std::string& where);

/// "none", "positive", "nonnegative": the check's name (bindings, docs).
const char* to_string(RunSettingCheck check);

template <class Visitor>
void for_each_run_setting(Visitor&& visit) {
  std::apply([&](const auto&... field) { (visit(field), ...); }, run_setting_fields());
}

}  // namespace cablerobot
