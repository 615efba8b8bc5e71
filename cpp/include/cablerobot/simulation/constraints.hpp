// The constraints of a run, defined once (docs/simulation.md, docs/architecture.md): which of
// the four apply, their limits, and how a run fares against each. The simulator's recorder
// keeps a ConstraintReport per constraint while it runs and stops on exactly the active set
// (SimulationSettings::stop_on_violation); Python's cablerobot.ConstraintSet maps one to one
// onto Constraints, and its checks (cablerobot.dlcc.check_constraints) are a conversion of
// the reports.
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>

#include "cablerobot/model/robot_description.hpp"

namespace cablerobot {

/// The four constraints of a run, in the order they are reported.
enum class Constraint { kTorque, kAccuracy, kTension, kInterference };
inline constexpr int kNumConstraints = 4;
inline constexpr std::array<Constraint, kNumConstraints> kAllConstraints = {
    Constraint::kTorque, Constraint::kAccuracy, Constraint::kTension, Constraint::kInterference};

/// "torque", "accuracy", "tension", "interference".
std::string to_string(Constraint constraint);
/// The name of its limit: "torque_envelope", "max_tracking_error", "min_tension",
/// "min_cable_distance" (LimitViolation::limit; the keys of Robot.limits in Python).
std::string limit_name(Constraint constraint);
/// The inverse of to_string. @throws std::invalid_argument naming the four.
Constraint parse_constraint(const std::string& name);

/// Which constraints apply and their limits (Python: cablerobot.ConstraintSet, field by field).
///   torque        |tau_i| <= Motor::torque_limit(beta_i') for every motor (limit 0 N m on the
///                 margin)
///   accuracy      ||p_ee - p_ee,desired|| <= max_tracking_error (e_w)
///   tension       T_i >= min_tension (T_min) for every cable
///   interference  the distance between cable segments that share no waypoint >=
///                 min_cable_distance (d_min)
/// A limit left empty is the robot file's ([limits], Limits). The default: all four, the
/// robot file's limits.
struct Constraints {
  bool torque = true;
  bool accuracy = true;
  bool tension = true;
  bool interference = true;
  std::optional<double> max_tracking_error;  ///< e_w [m]; empty: the robot file's
  std::optional<double> min_tension;         ///< T_min [N]; empty: the robot file's
  std::optional<double> min_cable_distance;  ///< d_min [m]; empty: the robot file's

  bool is_active(Constraint constraint) const;
  /// The limits in force: each set value, else the robot file's.
  Limits resolve(const Limits& robot) const;
  /// @throws std::invalid_argument for a limit that is not finite, e_w <= 0 or d_min < 0.
  void validate() const;
};

/// The worst value of a monitored quantity over a run, when, and where.
struct WorstSample {
  double value = 0.0;
  double time = 0.0;
  int index = -1;   ///< motor or cable (or the first cable of a pair); -1 if none
  int index2 = -1;  ///< the second cable of a pair; -1 if none
};

/// How a run fares against one constraint (recorded whether the constraint is active or not).
struct ConstraintReport {
  Constraint constraint = Constraint::kTorque;
  bool active = true;  ///< whether it applies (stops the run with stop_on_violation)
  /// The bound on the quantity: 0 N m (torque margin), e_w [m], T_min [N], d_min [m].
  double limit = 0.0;
  /// The worst value of the quantity: the smallest torque margin (index = motor), the largest
  /// position error, the smallest tension (index = cable), the smallest cable distance
  /// (index, index2 = the cables). inf / -inf before the first sample.
  WorstSample worst;
  bool violated = false;        ///< some sample broke the limit
  WorstSample first_violation;  ///< the first sample that broke it (value, time, where)
  /// (N) the margin at each sample, in the quantity's unit: >= 0 satisfied, < 0 violated by
  /// that much (torque: the smallest torque margin; accuracy: e_w - error; tension:
  /// min tension - T_min; interference: min distance - d_min).
  Eigen::VectorXd margin;

  /// How far the worst value lies beyond the limit (> 0 violated, <= 0 the slack left).
  double excess() const;
};

using ConstraintReports = std::array<ConstraintReport, kNumConstraints>;

/// The quantities of one sample that the constraints bound (each the worst element).
struct ConstraintSample {
  double time = 0.0;
  double torque_margin = 0.0;      ///< the smallest torque margin [N m] ...
  int motor = -1;                  ///< ... of this motor
  double position_error = 0.0;     ///< [m]
  double tension = 0.0;            ///< the smallest tension [N] ...
  int cable = -1;                  ///< ... of this cable
  double cable_distance = 0.0;     ///< the closest pair's distance [m] ...
  int cable_a = -1, cable_b = -1;  ///< ... of these cables
};

/// Keeps the reports of a run up to date sample by sample (the recorder's; the same code
/// checks stored samples, evaluate_constraints). Adding a sample allocates nothing.
class ConstraintMonitor {
 public:
  /// `capacity`: the number of samples the margins are sized for.
  ConstraintMonitor(const Constraints& constraints, const Limits& robot_limits, int capacity);
  /// Adds sample `row` (rows in order, row < capacity). Returns the first active constraint
  /// (in kAllConstraints order) that the sample breaks, or nullptr.
  const ConstraintReport* add(int row, const ConstraintSample& sample);
  /// Trims the margins to the samples added.
  void finish();
  const ConstraintReports& reports() const { return reports_; }

 private:
  ConstraintReports reports_;
  int rows_ = 0;
};

struct SimulationResult;

/// The reports of stored samples (the N rows of t, torque_margin, position_error, tensions,
/// min_cable_distance and cable_pair of `samples`): what the recorder would have kept.
/// @throws std::invalid_argument if the sizes disagree or there is no sample.
ConstraintReports evaluate_constraints(const SimulationResult& samples,
                                       const Constraints& constraints, const Limits& robot_limits);

}  // namespace cablerobot
