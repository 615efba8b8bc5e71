// The model along a geometric path for time-optimal retiming (docs/retime.md,
// python/cablerobot/retime.py): the coefficients of torques and tensions in (s'', s'^2, s'),
// and the inverse dynamics sampled along a trajectory (the dense re-check).
#pragma once

#include <Eigen/Core>
#include <string>

#include "cablerobot/model/robot.hpp"
#include "cablerobot/trajectory/trajectory.hpp"

namespace cablerobot {

/// Along X(s) with u = s'', x = s'^2, v = s': X' = X'(s) v, X'' = X'(s) u + X''(s) x, and the
/// robot's inverse dynamics (Robot::inverse_dynamics, the one definition) gives, per point
/// and cable, tau = a u + b x + d v + c (and the same form for T) when the tension
/// distribution is affine in the wrench (square L, or a redundant robot whose distribution
/// has no active bound). Each matrix is (points x cables).
struct RetimeCoefficients {
  Eigen::MatrixXd tau_a, tau_b, tau_d, tau_c;  ///< torques [N m]
  Eigen::MatrixXd T_a, T_b, T_d, T_c;          ///< tensions [N]
  /// beta' per unit s' (motor speeds at X' = X'(s)) [rad]: the envelope is
  /// torque_limit(|beta'/s'| v).
  Eigen::MatrixXd motor_rate;
  /// E1 with envelope(v) = E0 - E1 v, E0 = torque_limits(0), E1 = E0 - torque_limits(beta'/s')
  /// (the envelope is linear in |beta'|) [N m].
  Eigen::MatrixXd envelope_slope;
  /// Per point: the largest deviation of a fifth inverse dynamics, at (u, v) = (0.7, 0.6),
  /// from the form, relative to 1 + its largest magnitude (1e-7 or less when the form holds;
  /// larger when the distribution is not affine, e.g. an active bound of the QP).
  Eigen::VectorXd form_error;
};

/// The coefficients at the path parameters `s` (each in [0, path.duration()]) with `payload`
/// kg: four model evaluations and five inverse dynamics per point. Allocates once.
/// @throws std::invalid_argument for a path of another size, a non-finite or out-of-range s
///         or a negative payload; std::runtime_error (with s) where the model fails.
RetimeCoefficients retime_coefficients(const Robot& robot, const Trajectory& path,
                                       const Eigen::Ref<const Eigen::VectorXd>& s, double payload);

/// The inverse dynamics along `trajectory` at the times `t` with `payload` kg: torques,
/// tensions, and the torque-speed envelope at the motor speeds (Robot::torque_limits), each
/// (times x cables).
struct TrajectorySamples {
  Eigen::MatrixXd torques, tensions, envelopes;
};
/// @throws as retime_coefficients.
TrajectorySamples sample_inverse_dynamics(const Robot& robot, const Trajectory& trajectory,
                                          const Eigen::Ref<const Eigen::VectorXd>& t,
                                          double payload);

}  // namespace cablerobot

namespace cablerobot {

/// The constraint rows A u + B x + G sqrt(x) + C <= 0 of a retiming at P grid points (each
/// matrix P x R, one column per row; `scale` normalises a row's value to a relative slack).
struct RetimeRows {
  Eigen::MatrixXd A, B, G, C, scale;
};

/// Settings of retime_passes.
struct RetimePassSettings {
  double delta = 0.0;           ///< grid spacing ds (uniform grid)
  double x_start = 0.0;         ///< s'^2 at the start
  double x_end = 0.0;           ///< s'^2 at the end
  int candidates = 48;          ///< candidate speeds per point of the set computation
  double end_tolerance = 1e-3;  ///< relative row excess accepted at the end of an interval
  int refine_rounds = 3;        ///< multisection rounds (63 interior points each)
};

/// Result of retime_passes: the controllable sets [lo_i, hi_i] of x = s'^2 and the forward
/// pass' x_i and u_i (N + 1 each; u_N repeats u_{N-1}), or where it fails.
struct RetimePassResult {
  /// "" (feasible), "end_speed", "not_controllable" or "start_speed".
  std::string failure;
  int failure_index = -1;
  /// The first grid point where no speed admits an s'' (-1: none); set on failure.
  int first_inadmissible = -1;
  Eigen::VectorXd lo, hi, x, u;
};

/// Per grid point the first power of two x = 2^k (k from -30 to 60) above the largest x
/// with an admissible u at that point alone; +inf when every one is admissible.
Eigen::VectorXd retime_speed_caps(const RetimeRows& rows);

/// TOPP-RA's backward pass (controllable sets, each an inner approximation found from
/// candidate speeds and multisection of their ends: the speed term sqrt(x) is kept exactly)
/// and forward pass (the largest admissible u staying in the next set; where it accelerates
/// at a constraint, u is lowered until the next point's rows hold at the end of the interval
/// within end_tolerance), with x_i <= caps_i. python/cablerobot/retime.py and
/// docs/retime.md describe the method.
/// @throws std::invalid_argument for inconsistent sizes or settings.
RetimePassResult retime_passes(const RetimeRows& rows, const Eigen::VectorXd& caps,
                               const RetimePassSettings& settings);

}  // namespace cablerobot
