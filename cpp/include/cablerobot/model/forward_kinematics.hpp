// Forward kinematics: the coordinates X of every body from measured cable lengths
// (docs/forward-kinematics.md). Levenberg-Marquardt on r(X) = l(X) - l_measured with the
// analytic Jacobian L = dl/dX, from a guess and optionally from further starts spread around
// it; the result reports the residual and the conditioning of L at the solution.
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "cablerobot/model/robot.hpp"

namespace cablerobot {

struct ForwardKinematicsOptions {
  int max_iterations = 200;             ///< per start
  double tolerance = 1e-12;             ///< stop when max |l(X) - l_measured| is below [m]
  int starts = 1;                       ///< 1: the guess only; k > 1: k - 1 more random starts
  double start_spread_position = 0.05;  ///< half-width of the random starts [m]
  double start_spread_angle = 0.3;      ///< [rad]
  std::uint64_t seed = 1;               ///< of the random starts (runs are reproducible)
};

struct ForwardKinematicsResult {
  Eigen::VectorXd X;       ///< the coordinates found (n)
  double residual = 0.0;   ///< max |l(X) - l_measured| [m]
  double condition = 0.0;  ///< 2-norm condition number of L at X (+inf if rank deficient)
  int iterations = 0;      ///< of the start that gave X
  int start = 0;           ///< which start (0 = the guess)
  bool converged = false;  ///< residual <= tolerance
};

/// @throws std::invalid_argument for bad sizes, non-finite or non-positive lengths, bad
///         options. Does not throw if it does not converge: `converged` says so, with the
///         best residual found over all starts.
ForwardKinematicsResult forward_kinematics(const Robot& robot,
                                           const Eigen::Ref<const Eigen::VectorXd>& lengths,
                                           const Eigen::Ref<const Eigen::VectorXd>& guess,
                                           const ForwardKinematicsOptions& options = {});

}  // namespace cablerobot
