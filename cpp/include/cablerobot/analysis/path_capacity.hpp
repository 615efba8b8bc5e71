// The load capacity of a desired trajectory without a closed loop (docs/capacity.md).
//
// Along a desired motion X_d(t) the inverse dynamics is affine in the payload m (a point
// mass with inertia on the payload body, docs/model.md):
//   w(m) = -(M(m) X_d'' + h(m) + D(m)) = w0 + m w1      (M, h, D affine in m)
//   T(m) = T0 + m T1                                     (L^T T = w: L does not depend on m;
//                                                         with m_c > n cables the distribution
//                                                         closest to the constant T_min + 1 N,
//                                                         itself affine in w)
//   tau(m) = r T(m) + j beta'' + c beta' = tau0 + m tau1  (beta', beta'' from X_d only)
// and the envelope tau_s (1 - |beta'| / omega_0) depends on the motor speed, which along a
// desired motion does not depend on m either. So the largest payload with
//   |tau_i(m)| <= env_i(t)  and  T_i(m) >= T_min   at every sample and cable
// is a minimum of closed-form bounds (env - tau0) / tau1 (tau1 > 0, upper side),
// (env + tau0) / -tau1 (tau1 < 0, lower side), (T0 - T_min) / -T1 (T1 < 0). This is the
// capacity of a controller that tracks X_d exactly; docs/capacity.md relates it to the
// closed-loop DLCC. The coefficients come from the model's own inverse dynamics at two
// payloads (Robot::inverse_dynamics at 0 and at 1 kg), so there is one definition of the
// dynamics; the difference is exact up to rounding because the model is affine in m.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <string>

#include "cablerobot/model/robot.hpp"
#include "cablerobot/trajectory/trajectory.hpp"

namespace cablerobot {

/// Settings of path_capacity.
struct PathCapacitySettings {
  /// Interval of the samples where the constraints are checked [s]: every sample_dt from 0
  /// and the end, the same grid as a closed-loop run's output samples (output_dt).
  double sample_dt = 1e-3;
  double duration = -1.0;  ///< [s]; < 0: the trajectory's duration
  /// Screening: the model is evaluated at every `stride`-th sample first, then at every
  /// sample within one stride of each local minimum of the bound whose value is within
  /// `refine_fraction` of the best one (and around the trajectory's breakpoints). 1 = every
  /// sample (exact on the grid by construction; always used when margins are recorded).
  int stride = 20;
  double refine_fraction = 0.05;
  /// [kg] The binding constraint is the one broken first in time at capacity + this (the
  /// DLCC search's rule: its binding constraint is the first broken in the infeasible run at
  /// most one search tolerance above the capacity). 0: the sample with the smallest bound.
  double binding_tolerance = 0.01;
  bool torque = true;   ///< check the torque-speed envelope
  bool tension = true;  ///< check T >= min_tension
  /// T_min [N]; NaN (default): the robot's limits.min_tension.
  double min_tension = std::numeric_limits<double>::quiet_NaN();
  /// d_min [m] of the interference check (path feasibility); NaN: the robot's.
  double min_cable_distance = std::numeric_limits<double>::quiet_NaN();
  /// Record per-sample margins at the capacity (every sample is evaluated).
  bool record_margins = false;
};

/// The constraint that sets the capacity: the first in time whose bound is within
/// binding_tolerance of the capacity (at status "infeasible_at_zero", the first one broken
/// without payload).
struct CapacityBinding {
  std::string constraint;  ///< "torque", "tension" or "" (nothing binds)
  int index = -1;          ///< motor (torque) or cable (tension), file order from 0
  double time = 0.0;       ///< [s]
  /// Torque: +1 when tau reaches +env (the motor pulls harder), -1 when it reaches -env;
  /// tension: -1 (T falls to T_min). 0 when nothing binds.
  int side = 0;
  double value_at_zero = 0.0;  ///< tau0 [N m] or T0 [N] at that sample
  double slope = 0.0;          ///< tau1 [N m/kg] or T1 [N/kg]
  double limit = 0.0;          ///< env [N m] (signed by side) or T_min [N]
};

/// Result of path_capacity.
struct PathCapacity {
  /// "bounded" (a constraint binds), "unbounded" (no constraint tightens with the payload),
  /// "infeasible_at_zero" (a constraint is broken without payload: payload = 0).
  std::string status;
  double payload = 0.0;  ///< [kg]: the largest payload meeting every constraint at every sample
  CapacityBinding binding;
  double binding_bound = 0.0;  ///< [kg] the payload at which the binding constraint is reached
  int samples = 0;             ///< samples of the grid
  int samples_evaluated = 0;   ///< samples where the model was evaluated
  // Path feasibility: payload-independent quantities over the evaluated samples.
  double min_cable_distance = std::numeric_limits<double>::infinity();  ///< [m]
  double min_cable_distance_time = 0.0;                                 ///< [s]
  int cable_a = -1, cable_b = -1;                                       ///< the closest pair
  double min_cable_distance_limit = 0.0;                                ///< d_min used [m]
  double min_tension_limit = 0.0;                                       ///< T_min used [N]
  double max_speed_ratio = 0.0;              ///< max |beta'| / omega_0 over motors and samples
  Eigen::VectorXd min_lengths, max_lengths;  ///< cable length range over the path [m] (m)
  bool interference_ok = true;               ///< min_cable_distance >= d_min
  // With record_margins: per sample (N rows) at the capacity payload (0 when infeasible).
  Eigen::VectorXd t;                        ///< [s]
  Eigen::MatrixXd torque_margin;            ///< env - |tau| [N m] (N x m)
  Eigen::MatrixXd tension_margin;           ///< T - T_min [N] (N x m)
  Eigen::MatrixXd torque0, torque_slope;    ///< tau0, tau1 (N x m)
  Eigen::MatrixXd tension0, tension_slope;  ///< T0, T1 (N x m)
  Eigen::MatrixXd envelope;                 ///< env (N x m)
  Eigen::VectorXd cable_distance;           ///< closest cable pair distance (N)
};

/// Sample times of a run of length `duration` with interval `dt`: k dt for k = 0, 1, ...
/// and the end (the grid of SimulationSettings::output_dt). @throws std::invalid_argument.
Eigen::VectorXd capacity_sample_times(double duration, double dt);

/// The capacity of `trajectory` on `robot` (see the file comment).
/// @throws std::invalid_argument for bad settings or a trajectory of the wrong size.
/// @throws std::runtime_error "path_capacity fails: at t = ... s: ..." when the model cannot
///         be evaluated along the path (a zero-length segment, singular L).
PathCapacity path_capacity(const Robot& robot, const Trajectory& trajectory,
                           const PathCapacitySettings& settings = {});

}  // namespace cablerobot
