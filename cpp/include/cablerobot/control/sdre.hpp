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

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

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

/// The coordinate indices (into X, n) of IntegralActionSettings::coordinates for `robot`
/// (empty: the end-effector's x, y, z). @throws std::invalid_argument naming the unknown or
/// repeated coordinate.
std::vector<int> integral_coordinates(const Robot& robot,
                                      const std::vector<std::string>& coordinates);

/// The augmented pair of integral action: with S (k x n) selecting `coordinates` from X,
///   A_a = [ A  0 ]   (2n + k)      B_a = [ B ]
///         [ S 0 0 ]                      [ 0 ]
/// from A (2n x 2n), B (2n x m). Allocates. @throws std::invalid_argument for bad sizes.
std::pair<Eigen::MatrixXd, Eigen::MatrixXd> augmented_matrices(const Eigen::MatrixXd& A,
                                                               const Eigen::MatrixXd& B,
                                                               const std::vector<int>& coordinates);

/// Online payload estimate: recursive least squares with exponential forgetting on the
/// residual of the controller's equations of motion between two advances (trapezoidal in
/// the forces, the acceleration from the velocity difference), docs/controllers.md.
/// The model is linear in the payload p:  (Mt0 + p Mp) X'' + Nt X' + h0 + p h1 + D0 + p D1
/// = -L^T diag(1/r) tau, so r = -(Mt0 X'' + Nt X' + h0 + D0 + L^T tau/r) = p phi with
/// phi = Mp X'' + h1 + D1 (Mp, h1, D1: the payload's share per kg, from two evaluations).
class PayloadEstimator {
 public:
  /// @throws std::invalid_argument for a bad forgetting time or prior weight.
  PayloadEstimator(const Robot& robot, const PayloadEstimatorSettings& settings,
                   double initial_payload);
  /// Forgets everything; the estimate returns to the initial payload.
  void reset();
  /// The end of an interval at the measured x (2n). The torques the plant received over it:
  /// `tau_end` just before x, and just after the previous measurement `tau_start`, or (null)
  /// the one set_applied_torque recorded then. `use` false skips the update (a motor beyond
  /// its envelope, or no interval known); `start` false: no interval starts at x either (a
  /// motor beyond its envelope). Returns whether the estimate was updated. Allocates nothing.
  bool update(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::VectorXd* tau_start,
              const Eigen::VectorXd& tau_end, double dt, bool use, bool start);
  /// Records the torque applied from now on (after update(), with the new estimate): the
  /// start of the next interval when update() is given no tau_start.
  void set_applied_torque(const Eigen::VectorXd& tau_after);
  double estimate() const { return estimate_; }
  /// The measured-state evaluation at p = 0 of the last update (motor speeds for anti-windup).
  const ModelEvaluation& evaluation() const { return ws0_; }
  /// Evaluates the model at the measured x (p = 0; with `regressor` also p = 1 and the
  /// payload's share, as update() needs): the motor speeds for the envelope check.
  void evaluate(const Eigen::Ref<const Eigen::VectorXd>& x, bool regressor = true);

 private:
  const Robot& robot_;
  double forgetting_time_, prior_weight_, initial_;
  double estimate_, information_, moment_;
  ModelEvaluation ws0_, ws1_;
  // The interval's start: velocity, state forces at p = 0, payload forces per kg, L^T tau/r.
  Eigen::VectorXd v_prev_, f0_prev_, f1_prev_, ftau_prev_;
  Eigen::MatrixXd Mt0_prev_, Mp_prev_, L_prev_;
  Eigen::VectorXd f0_, f1_, ftau_, a_, r_, phi_, scaled_tau_;
  Eigen::MatrixXd Mt0_, Mp_, mid_;
  bool has_prev_ = false, evaluated_ = false;
};

/// tau = tau_ff - K (x - x_d) (- K_i z with integral action), with K = R^-1 B^T P for a given
/// gain K. Base of SDRE and LQR.
class RiccatiFeedbackController : public Controller {
 public:
  /// @throws std::invalid_argument for bad weights, integral or estimator settings.
  RiccatiFeedbackController(const Robot& robot, double model_payload, Eigen::MatrixXd Q,
                            Eigen::MatrixXd R, double gravity_factor_min_height,
                            const IntegralActionSettings& integral = {},
                            const PayloadEstimatorSettings& estimator = {});
  void torques(const DesiredMotion& desired, const Eigen::Ref<const Eigen::VectorXd>& x,
               Eigen::Ref<Eigen::VectorXd> tau) override;
  bool has_internal_state() const override { return num_integrals() > 0 || estimator_enabled_; }
  /// Integral action: z += dt (X_i - X_d,i) unless a motor's command at x_measured is beyond
  /// its envelope (conditional integration); the estimator: one RLS update, the model's
  /// payload set to the estimate (0 if it is negative). Allocates nothing. The estimator's
  /// regressor takes the controller's own commands for the applied torques here, and the
  /// torques the plant received with `applied`.
  void advance(double t, const DesiredMotion& desired,
               const Eigen::Ref<const Eigen::VectorXd>& x_measured, double dt) override;
  void advance(double t, const DesiredMotion& desired,
               const Eigen::Ref<const Eigen::VectorXd>& x_measured, double dt,
               const AppliedTorques& applied) override;
  /// k = num_integrals(); S selects the integrated coordinates, dtau/dz = -K_i (the gain's
  /// last k columns).
  int num_integral_states() const override { return num_integrals(); }
  void integral_linearisation(Eigen::Ref<Eigen::MatrixXd> selection,
                              Eigen::Ref<Eigen::MatrixXd> torque_per_integral) const override;
  void reset() override;
  /// Number of integral states k (0 without integral action).
  int num_integrals() const { return static_cast<int>(integral_index_.size()); }
  /// The integral state z (k) [m s or rad s].
  const Eigen::VectorXd& integral_state() const { return integral_; }
  /// The coordinates (indices into X) that are integrated.
  const std::vector<int>& integral_coordinate_indices() const { return integral_index_; }
  /// Whether the last advance() found a motor's command beyond its envelope.
  bool saturated() const { return saturated_; }
  /// The augmented weight blkdiag(Q, diag(weights)) ((2n + k) square).
  const Eigen::MatrixXd& augmented_state_weight() const { return Qa_; }
  /// The pair the last gain was computed for ((2n + k) x (2n + k), (2n + k) x m).
  const Eigen::MatrixXd& model_A() const { return A_; }
  const Eigen::MatrixXd& model_B() const { return B_; }
  /// The gain in use (m x (2n + k)).
  const Eigen::MatrixXd& gain() const { return gain_; }
  /// Replaces the gain in use (m x (2n + k), finite) by one computed elsewhere: the controller
  /// process (realtime layer) solves the CARE on a second instance in another thread and
  /// hands its gain over. Allocates nothing. @throws std::invalid_argument for a wrong size.
  void set_gain(const Eigen::Ref<const Eigen::MatrixXd>& gain);
  const Eigen::MatrixXd& state_weight() const { return Q_; }
  const Eigen::MatrixXd& input_weight() const { return R_; }

 protected:
  /// advance() with the applied torques, or (null) the controller's own commands.
  void advance_state(const DesiredMotion& desired,
                     const Eigen::Ref<const Eigen::VectorXd>& x_measured, double dt,
                     const AppliedTorques* applied);
  /// K from the CARE with (A(x), B(x)) of the controller's model at x; `t` for messages.
  /// @throws ControlError (CARE failure: e.g. (A, B) not stabilisable at x).
  /// With GainUpdatePolicy::reuse_tolerance > 0: keeps the previous CARE solution instead
  /// of solving when the estimated relative error of its gain for the new problem is within
  /// the tolerance (see GainUpdatePolicy).
  void solve_gain(double t, const Eigen::Ref<const Eigen::VectorXd>& x);
  /// The relative residual ||A^T P + P A - P B R^-1 B^T P + Q||_F / (||Q||_F + 2 ||A^T P||_F +
  /// ||P B R^-1 B^T P||_F) of the CARE solver's last solution P for the problem (A_, B_), and
  /// P's gain R^-1 B_^T P into candidate_gain_ (CareInfo::relative_residual's definition).
  double previous_solution_residual();
  /// The gain knot of the first-order hold at t (gain_ just set); see GainUpdatePolicy.
  void set_gain_knot(double t);

  Eigen::MatrixXd Q_, R_;
  double gravity_factor_min_height_;
  std::vector<int> integral_index_;
  Eigen::VectorXd integral_weights_;
  AntiWindup anti_windup_;
  Eigen::MatrixXd Qa_;  // blkdiag(Q, diag(integral weights)); Q_ itself without integral
  Eigen::MatrixXd A_, B_, gain_;
  // First-order hold: the previous knot's gain, the slope (K_k - K_{k-1}) / (t_k - t_{k-1}),
  // the knot's time and how far the extrapolation reaches.
  Eigen::MatrixXd previous_gain_, gain_slope_;
  double knot_time_ = 0.0, slope_horizon_ = 0.0;
  bool has_knot_ = false, has_slope_ = false;
  // The skip rule: R's factor, the gain error per unit residual measured at the last solve,
  // the updates kept in a row, scratch.
  Eigen::LLT<Eigen::MatrixXd> R_llt_;
  double error_ratio_ = 0.0;
  bool has_error_ratio_ = false;
  int consecutive_skips_ = 0;
  Eigen::MatrixXd candidate_gain_, btp_, atp_, quadratic_, residual_;
  CareSolver care_;
  Eigen::VectorXd error_;  // [x - x_d; z]
  Eigen::VectorXd integral_;
  double initial_payload_;
  bool estimator_enabled_;
  PayloadEstimator estimator_;
  Eigen::VectorXd command_, speeds_, limits_;
  bool saturated_ = false;
};

/// SDRE: the gain re-solved from the current state at every update_gain().
class SdreController final : public RiccatiFeedbackController {
 public:
  SdreController(const Robot& robot, double model_payload, Eigen::MatrixXd Q, Eigen::MatrixXd R,
                 double gravity_factor_min_height = kDefaultGravityFactorMinHeight,
                 const IntegralActionSettings& integral = {},
                 const PayloadEstimatorSettings& estimator = {});
  std::string name() const override { return "sdre"; }
  bool has_state_dependent_gain() const override { return true; }
  void reset() override;
  void update_gain(double t, const Eigen::Ref<const Eigen::VectorXd>& x) override;
};

/// LQR: the SDRE's law with the gain computed once, at the home pose x = [X_home; 0].
class LqrController final : public RiccatiFeedbackController {
 public:
  /// @throws ControlError if the CARE has no stabilising solution at home.
  /// With an estimator the feedforward follows the estimate; the gain stays the one at home
  /// with the initial payload.
  LqrController(const Robot& robot, double model_payload, Eigen::MatrixXd Q, Eigen::MatrixXd R,
                double gravity_factor_min_height = kDefaultGravityFactorMinHeight,
                const IntegralActionSettings& integral = {},
                const PayloadEstimatorSettings& estimator = {});
  std::string name() const override { return "lqr"; }
};

}  // namespace cablerobot
