// The SDRE and LQR controllers and the state-dependent factorisation they use (paper
// section 4, Eqs. 18-26, corrected; docs/controllers.md).
//
// With x = [X; X'] (2n) and the model Mt X'' + Nt X' + h + D = -L^T diag(1/r) tau written as
// x' = A(x) x + B(x) tau, using h = C(X, X') X' (Coriolis factorisation) and D = G(X) X:
//
//   A(x) = [        0                     I          ]      B(x) = [          0             ]
//          [ -Mt^-1 G(X)    -Mt^-1 (Nt + C(X, X'))    ]             [ -Mt^-1 L^T diag(1/r)   ]
//
// Mt = M + L^T diag(j/r^2) L (the paper's Eq. 26 prints the motor term with a minus sign: a
// typo, Mt must stay positive definite). G is diagonal on the translational coordinates:
// G_ii = D_i / X_i (the paper's Eq. 24, -m g / z for z under gravity along z). The factor
// grows without bound as X_i -> 0, so where |X_i| < gravity_factor_min_height the term is
// left out of A (counted in ControllerDiagnostics::gravity_terms_dropped). This changes only
// the controller's linear model used to compute the gain, never the plant, and the
// feedforward compensates gravity exactly in either case.
#pragma once

#include <Eigen/Core>
#include <utility>

#include "cablerobot/control/controller.hpp"
#include "cablerobot/solvers/care.hpp"

namespace cablerobot {

/// Fills A (2n x 2n) and B (2n x m) from a model evaluation at x (robot.evaluate(X, X',
/// payload, ws) done by the caller). Allocates nothing. Returns the number of gravity factors
/// left out (|X_i| < gravity_factor_min_height with D_i != 0).
/// @throws std::invalid_argument for outputs of the wrong size.
int sdre_matrices(const Robot& robot, const ModelEvaluation& ws, double gravity_factor_min_height,
                  Eigen::Ref<Eigen::MatrixXd> A, Eigen::Ref<Eigen::MatrixXd> B);

/// Convenience form (allocates): (A, B) at the state x = [X; X'] with `payload` kg.
/// @throws std::invalid_argument for a state of the wrong size or a bad payload.
std::pair<Eigen::MatrixXd, Eigen::MatrixXd> sdre_matrices(
    const Robot& robot, const Eigen::Ref<const Eigen::VectorXd>& x, double payload = 0.0,
    double gravity_factor_min_height = kDefaultGravityFactorMinHeight);

/// Checks Q (2n x 2n, symmetric PSD, finite) and R (m x m, symmetric PD, finite) for the
/// robot. @throws std::invalid_argument naming the weight and what is wrong.
void check_riccati_weights(const Robot& robot, const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R);

/// tau = tau_ff - K (x - x_d), with K = R^-1 B^T P for a given gain K. Base of SDRE and LQR.
class RiccatiFeedbackController : public Controller {
 public:
  RiccatiFeedbackController(const Robot& robot, double model_payload, Eigen::MatrixXd Q,
                            Eigen::MatrixXd R, double gravity_factor_min_height);
  void torques(const DesiredMotion& desired, const Eigen::Ref<const Eigen::VectorXd>& x,
               Eigen::Ref<Eigen::VectorXd> tau) override;
  /// The gain in use (m x 2n).
  const Eigen::MatrixXd& gain() const { return gain_; }
  const Eigen::MatrixXd& state_weight() const { return Q_; }
  const Eigen::MatrixXd& input_weight() const { return R_; }

 protected:
  /// K from the CARE with (A(x), B(x)) of the controller's model at x; `t` for messages.
  /// @throws SimulationError (CARE failure: e.g. (A, B) not stabilisable at x).
  void solve_gain(double t, const Eigen::Ref<const Eigen::VectorXd>& x);

  Eigen::MatrixXd Q_, R_;
  double gravity_factor_min_height_;
  Eigen::MatrixXd A_, B_, gain_;
  CareSolver care_;
  Eigen::VectorXd error_;  // x - x_d
};

/// SDRE: the gain re-solved from the current state at every update_gain().
class SdreController final : public RiccatiFeedbackController {
 public:
  SdreController(const Robot& robot, double model_payload, Eigen::MatrixXd Q, Eigen::MatrixXd R,
                 double gravity_factor_min_height = kDefaultGravityFactorMinHeight);
  std::string name() const override { return "sdre"; }
  bool has_state_dependent_gain() const override { return true; }
  void reset() override;
  void update_gain(double t, const Eigen::Ref<const Eigen::VectorXd>& x) override;
};

/// LQR: the SDRE's law with the gain computed once, at the home pose x = [X_home; 0].
class LqrController final : public RiccatiFeedbackController {
 public:
  /// @throws SimulationError if the CARE has no stabilising solution at home.
  LqrController(const Robot& robot, double model_payload, Eigen::MatrixXd Q, Eigen::MatrixXd R,
                double gravity_factor_min_height = kDefaultGravityFactorMinHeight);
  std::string name() const override { return "lqr"; }
};

}  // namespace cablerobot
