// The pose a controller computes from its motor encoders (docs/elastic.md, "What the
// controller measures"): the forward kinematics of the wound cable lengths l0 = l0ref - r beta,
// either rigid (the cable is as long as the length unwound) or stretch-compensated (plus the
// stretch e = T / k = T l0 / EA that the expected tensions T give with the model's EA).
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "cablerobot/model/robot.hpp"

namespace cablerobot {

/// Estimates x = [X, X'] from the motor angles and rates. One estimator per run: it warm-starts
/// each estimate from the previous one (Gauss-Newton on l(X) = l_measured, falling back to
/// forward_kinematics' Levenberg-Marquardt when it does not converge).
class EncoderEstimator {
 public:
  /// `model`: the robot the controller knows; `reference_lengths` (m): the unstretched length
  /// of each cable at beta = 0 (the encoders' calibration) [m]; `axial_stiffness` (m, EA [N]):
  /// with stretch compensation the model's EA, empty for the rigid estimate.
  /// @throws std::invalid_argument for bad sizes or non-positive values.
  EncoderEstimator(const Robot& model, Eigen::VectorXd reference_lengths,
                   Eigen::VectorXd axial_stiffness = Eigen::VectorXd());

  bool compensates_stretch() const { return ea_.size() > 0; }

  /// The lengths the encoders say (m): l0 = l0ref - r beta, times (1 + T / EA) when
  /// compensating (T: the expected tensions, m; ignored by the rigid estimate).
  void measured_lengths(const Eigen::Ref<const Eigen::VectorXd>& beta,
                        const Eigen::Ref<const Eigen::VectorXd>& tensions,
                        Eigen::Ref<Eigen::VectorXd> lengths) const;

  /// x = [X, X'] (2n) from beta, beta' (m each), the expected tensions T and their rates T'
  /// (m each; both ignored by the rigid estimate): X by the forward kinematics of
  /// measured_lengths from `guess` (n; the previous estimate), X' the least-squares solution
  /// of L(X) X' = l' with l' = -r beta' (compensating: l' = -r beta' (1 + T / EA) +
  /// l0 T' / EA, the rate of l0 (1 + T / EA)).
  /// @throws std::runtime_error if the forward kinematics does not converge to 1e-9 m.
  void estimate(const Eigen::Ref<const Eigen::VectorXd>& beta,
                const Eigen::Ref<const Eigen::VectorXd>& beta_dot,
                const Eigen::Ref<const Eigen::VectorXd>& tensions,
                const Eigen::Ref<const Eigen::VectorXd>& tension_rates,
                const Eigen::Ref<const Eigen::VectorXd>& guess, Eigen::Ref<Eigen::VectorXd> x);

  /// Largest |l(X) - l_measured| of the last estimate [m].
  double last_residual() const { return residual_; }

 private:
  const Robot& model_;
  int n_, m_;
  Eigen::VectorXd l0ref_, ea_, lm_, res_, ldot_, step_, rhs_, zero_;  // zero_: X' (kinematics only)
  Eigen::MatrixXd normal_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  ModelEvaluation ev_;
  double residual_ = 0.0;
};

}  // namespace cablerobot
