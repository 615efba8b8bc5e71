#include "cablerobot/control/sdre.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

#include "cablerobot/base/format.hpp"
#include "cablerobot/control/control_error.hpp"

namespace cablerobot {
namespace {

std::string shape(const Eigen::MatrixXd& M) {
  return std::to_string(M.rows()) + " x " + std::to_string(M.cols());
}

}  // namespace

int sdre_matrices(const Robot& robot, const ModelEvaluation& ws, double gravity_factor_min_height,
                  Eigen::Ref<Eigen::MatrixXd> A, Eigen::Ref<Eigen::MatrixXd> B) {
  const int n = robot.num_coordinates();
  const int m = robot.num_cables();
  if (A.rows() != 2 * n || A.cols() != 2 * n || B.rows() != 2 * n || B.cols() != m)
    throw std::invalid_argument("sdre_matrices fails: A is " + std::to_string(A.rows()) + " x " +
                                std::to_string(A.cols()) + " and B " + std::to_string(B.rows()) +
                                " x " + std::to_string(B.cols()) + ", expected " +
                                std::to_string(2 * n) + " x " + std::to_string(2 * n) + " and " +
                                std::to_string(2 * n) + " x " + std::to_string(m));
  if (ws.Mt_llt.info() != Eigen::Success)
    throw std::runtime_error(
        "sdre_matrices fails: the motor-augmented mass matrix Mt is not "
        "positive definite at this state");
  A.setZero();
  B.setZero();
  A.topRightCorner(n, n).setIdentity();

  // Lower left: -Mt^-1 G with G = diag(D_i / X_i) on the translational coordinates.
  int dropped = 0;
  auto lower_left = A.bottomLeftCorner(n, n);
  for (int body = 0; body < robot.num_bodies(); ++body) {
    for (int axis = 0; axis < 3; ++axis) {
      const int i = 6 * body + axis;
      const double D_i = ws.D(i);
      if (D_i == 0.0) continue;
      const double X_i = ws.X(i);
      if (std::abs(X_i) < gravity_factor_min_height) {
        ++dropped;
        continue;
      }
      lower_left(i, i) = D_i / X_i;
    }
  }
  ws.Mt_llt.solveInPlace(lower_left);
  lower_left = -lower_left;

  // Lower right: -Mt^-1 (Nt + C).
  auto lower_right = A.bottomRightCorner(n, n);
  lower_right = ws.Nt + ws.coriolis;
  ws.Mt_llt.solveInPlace(lower_right);
  lower_right = -lower_right;

  // Input: -Mt^-1 L^T diag(1/r).
  auto input = B.bottomRows(n);
  input = ws.L.transpose() * robot.drum_radii().cwiseInverse().asDiagonal();
  ws.Mt_llt.solveInPlace(input);
  input = -input;
  return dropped;
}

std::pair<Eigen::MatrixXd, Eigen::MatrixXd> sdre_matrices(
    const Robot& robot, const Eigen::Ref<const Eigen::VectorXd>& x, double payload,
    double gravity_factor_min_height) {
  const int n = robot.num_coordinates();
  if (x.size() != 2 * n)
    throw std::invalid_argument("sdre_matrices fails: x has size " + std::to_string(x.size()) +
                                ", expected " + std::to_string(2 * n) + " ([X; X'])");
  if (!(gravity_factor_min_height >= 0.0))
    throw std::invalid_argument("sdre_matrices fails: gravity_factor_min_height must be >= 0");
  ModelEvaluation ws = robot.make_workspace();
  robot.evaluate(x.head(n), x.tail(n), payload, ws);
  Eigen::MatrixXd A(2 * n, 2 * n), B(2 * n, robot.num_cables());
  sdre_matrices(robot, ws, gravity_factor_min_height, A, B);
  return {A, B};
}

void check_riccati_weights(const Robot& robot, const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R) {
  const int s = 2 * robot.num_coordinates();
  const int m = robot.num_cables();
  if (Q.rows() != s || Q.cols() != s)
    throw std::invalid_argument("SDRE fails: Q is " + shape(Q) + ", expected " + std::to_string(s) +
                                " x " + std::to_string(s) + " (2 n states of robot '" +
                                robot.description().name + "')");
  if (R.rows() != m || R.cols() != m)
    throw std::invalid_argument("SDRE fails: R is " + shape(R) + ", expected " + std::to_string(m) +
                                " x " + std::to_string(m) + " (one input per motor)");
  if (!Q.allFinite() || !R.allFinite())
    throw std::invalid_argument("SDRE fails: Q and R must be finite");
  if ((Q - Q.transpose()).norm() > 1e-12 * Q.norm())
    throw std::invalid_argument("SDRE fails: Q must be symmetric");
  if ((R - R.transpose()).norm() > 1e-12 * R.norm())
    throw std::invalid_argument("SDRE fails: R must be symmetric");
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> q_eig(Q, Eigen::EigenvaluesOnly);
  if (q_eig.eigenvalues().minCoeff() < -1e-12 * std::max(1.0, Q.norm()))
    throw std::invalid_argument(
        "SDRE fails: Q must be positive semi-definite, its smallest "
        "eigenvalue is " +
        format_number(q_eig.eigenvalues().minCoeff()));
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> r_eig(R, Eigen::EigenvaluesOnly);
  if (!(r_eig.eigenvalues().minCoeff() > 0.0))
    throw std::invalid_argument(
        "SDRE fails: R must be positive definite, its smallest "
        "eigenvalue is " +
        format_number(r_eig.eigenvalues().minCoeff()));
}

// ---- integral action, payload estimator ---------------------------------------------------

std::vector<int> integral_coordinates(const Robot& robot,
                                      const std::vector<std::string>& coordinates) {
  static const char* kNames[6] = {"x", "y", "z", "psi", "theta", "phi"};
  const RobotDescription& d = robot.description();
  std::vector<int> indices;
  if (coordinates.empty()) {
    for (int axis = 0; axis < 3; ++axis) indices.push_back(6 * d.end_effector + axis);
    return indices;
  }
  std::string known;
  for (const Body& body : d.bodies)
    for (const char* c : kNames) known += (known.empty() ? "" : ", ") + body.name + "." + c;
  for (const std::string& name : coordinates) {
    int found = -1;
    for (std::size_t b = 0; b < d.bodies.size() && found < 0; ++b)
      for (int axis = 0; axis < 6; ++axis)
        if (name == d.bodies[b].name + "." + kNames[axis]) found = 6 * static_cast<int>(b) + axis;
    if (found < 0)
      throw std::invalid_argument("SDRE fails: integral.coordinates has '" + name +
                                  "', not a coordinate of robot '" + d.name + "' (" + known + ")");
    for (int i : indices)
      if (i == found)
        throw std::invalid_argument("SDRE fails: integral.coordinates names '" + name + "' twice");
    indices.push_back(found);
  }
  return indices;
}

std::pair<Eigen::MatrixXd, Eigen::MatrixXd> augmented_matrices(
    const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const std::vector<int>& coordinates) {
  const Eigen::Index s = A.rows();
  const Eigen::Index k = static_cast<Eigen::Index>(coordinates.size());
  if (A.cols() != s || s % 2 != 0 || B.rows() != s)
    throw std::invalid_argument("augmented_matrices fails: A is " + shape(A) + " and B " +
                                shape(B) + ", expected 2n x 2n and 2n x m");
  Eigen::MatrixXd Aa = Eigen::MatrixXd::Zero(s + k, s + k);
  Eigen::MatrixXd Ba = Eigen::MatrixXd::Zero(s + k, B.cols());
  Aa.topLeftCorner(s, s) = A;
  Ba.topRows(s) = B;
  for (Eigen::Index i = 0; i < k; ++i) {
    const int c = coordinates[static_cast<std::size_t>(i)];
    if (c < 0 || c >= s / 2)
      throw std::invalid_argument("augmented_matrices fails: coordinate index " +
                                  std::to_string(c) + " is not in [0, " + std::to_string(s / 2) +
                                  ")");
    Aa(s + i, c) = 1.0;
  }
  return {Aa, Ba};
}

PayloadEstimator::PayloadEstimator(const Robot& robot, const PayloadEstimatorSettings& settings,
                                   double initial_payload)
    : robot_(robot),
      forgetting_time_(settings.forgetting_time),
      prior_weight_(settings.prior_weight),
      initial_(initial_payload),
      estimate_(initial_payload),
      information_(0.0),
      moment_(0.0),
      ws0_(robot.make_workspace()),
      ws1_(robot.make_workspace()) {
  if (!(forgetting_time_ > 0.0) || !std::isfinite(forgetting_time_))
    throw std::invalid_argument(
        "SDRE fails: estimator.forgetting_time must be a finite time > 0 s, got " +
        format_number(forgetting_time_));
  if (!(prior_weight_ >= 0.0) || !std::isfinite(prior_weight_))
    throw std::invalid_argument("SDRE fails: estimator.prior_weight must be finite and >= 0, got " +
                                format_number(prior_weight_));
  const int n = robot.num_coordinates();
  for (Eigen::VectorXd* v :
       {&v_prev_, &f0_prev_, &f1_prev_, &ftau_prev_, &f0_, &f1_, &ftau_, &a_, &r_, &phi_})
    *v = Eigen::VectorXd::Zero(n);
  for (Eigen::MatrixXd* M : {&Mt0_prev_, &Mp_prev_, &Mt0_, &Mp_, &mid_})
    *M = Eigen::MatrixXd::Zero(n, n);
  L_prev_ = Eigen::MatrixXd::Zero(robot.num_cables(), n);
  scaled_tau_ = Eigen::VectorXd::Zero(robot.num_cables());
  reset();
}

void PayloadEstimator::reset() {
  estimate_ = initial_;
  information_ = prior_weight_;
  moment_ = prior_weight_ * initial_;
  has_prev_ = false;
  evaluated_ = false;
}

void PayloadEstimator::evaluate(const Eigen::Ref<const Eigen::VectorXd>& x, bool regressor) {
  const int n = robot_.num_coordinates();
  robot_.evaluate(x.head(n), x.tail(n), 0.0, ws0_);
  evaluated_ = false;
  if (!regressor) return;  // the kinematics only (motor speeds)
  robot_.evaluate(x.head(n), x.tail(n), 1.0, ws1_);
  // State forces at p = 0 and the payload's share per kg (the model is linear in p).
  f0_.noalias() = ws0_.Nt * ws0_.Xd;
  f0_ += ws0_.h + ws0_.D;
  f1_ = (ws1_.h - ws0_.h) + (ws1_.D - ws0_.D);
  Mt0_ = ws0_.Mt;
  Mp_ = ws1_.M - ws0_.M;
  evaluated_ = true;
}

bool PayloadEstimator::update(const Eigen::Ref<const Eigen::VectorXd>& x,
                              const Eigen::VectorXd* tau_start, const Eigen::VectorXd& tau_end,
                              double dt, bool use, bool start) {
  const int n = robot_.num_coordinates();
  if (!evaluated_) evaluate(x);
  evaluated_ = false;
  if (tau_start != nullptr && has_prev_) {  // the interval's start, at its own cable Jacobian
    scaled_tau_ = tau_start->cwiseQuotient(robot_.drum_radii());
    ftau_prev_.noalias() = L_prev_.transpose() * scaled_tau_;
  }
  scaled_tau_ = tau_end.cwiseQuotient(robot_.drum_radii());
  ftau_.noalias() = ws0_.L.transpose() * scaled_tau_;
  bool updated = false;
  if (has_prev_ && use && dt > 0.0) {
    // Over [t - dt, t]: (Mt0 + p Mp)_mid a + (f0 + ftau)_avg + p f1_avg = 0, a = dv / dt.
    a_ = (x.tail(n) - v_prev_) / dt;
    mid_ = 0.5 * (Mt0_ + Mt0_prev_);
    r_.noalias() = mid_ * a_;
    r_ += 0.5 * (f0_ + f0_prev_ + ftau_ + ftau_prev_);
    r_ = -r_;
    mid_ = 0.5 * (Mp_ + Mp_prev_);
    phi_.noalias() = mid_ * a_;
    phi_ += 0.5 * (f1_ + f1_prev_);
    const double lambda = std::exp(-dt / forgetting_time_);
    information_ = lambda * information_ + phi_.squaredNorm();
    moment_ = lambda * moment_ + phi_.dot(r_);
    if (information_ > 0.0) estimate_ = moment_ / information_;
    updated = true;
  }
  // The next interval starts here.
  v_prev_ = x.tail(n);
  f0_prev_ = f0_;
  f1_prev_ = f1_;
  Mt0_prev_ = Mt0_;
  Mp_prev_ = Mp_;
  L_prev_ = ws0_.L;
  ftau_prev_ = ftau_;  // replaced by set_applied_torque or the next tau_start
  has_prev_ = start;   // an interval that starts saturated is not used either
  return updated;
}

void PayloadEstimator::set_applied_torque(const Eigen::VectorXd& tau_after) {
  scaled_tau_ = tau_after.cwiseQuotient(robot_.drum_radii());
  ftau_prev_.noalias() = ws0_.L.transpose() * scaled_tau_;
}

// ---- RiccatiFeedbackController ------------------------------------------------------------

namespace {

std::vector<int> checked_integral_coordinates(const Robot& robot,
                                              const IntegralActionSettings& integral) {
  if (!integral.enabled) return {};
  return integral_coordinates(robot, integral.coordinates);
}

Eigen::VectorXd checked_integral_weights(const IntegralActionSettings& integral, int k) {
  if (!integral.enabled) return Eigen::VectorXd();
  if (integral.weights.size() == 0) return Eigen::VectorXd::Constant(k, kDefaultIntegralWeight);
  if (integral.weights.size() != k)
    throw std::invalid_argument("SDRE fails: integral.weights has " +
                                std::to_string(integral.weights.size()) + " entries, expected " +
                                std::to_string(k) + " (one per integral.coordinates entry)");
  // A weight of 0 leaves the integral state out of the cost: its mode (eigenvalue 0 of the
  // augmented A, which z does not feed back into) is then undetectable and the augmented CARE
  // has no stabilising solution; refused here, naming the weight, not at the first gain.
  for (int i = 0; i < k; ++i)
    if (!std::isfinite(integral.weights(i)) || !(integral.weights(i) > 0.0))
      throw std::invalid_argument("SDRE fails: integral.weights[" + std::to_string(i) +
                                  "] must be finite and > 0 (a zero weight leaves the integral "
                                  "out of the cost: no stabilising gain), got " +
                                  format_number(integral.weights(i)));
  return integral.weights;
}

}  // namespace

RiccatiFeedbackController::RiccatiFeedbackController(const Robot& robot, double model_payload,
                                                     Eigen::MatrixXd Q, Eigen::MatrixXd R,
                                                     double gravity_factor_min_height,
                                                     const IntegralActionSettings& integral,
                                                     const PayloadEstimatorSettings& estimator)
    : Controller(robot, model_payload),
      Q_(std::move(Q)),
      R_(std::move(R)),
      gravity_factor_min_height_(gravity_factor_min_height),
      integral_index_(checked_integral_coordinates(robot, integral)),
      integral_weights_(
          checked_integral_weights(integral, static_cast<int>(integral_index_.size()))),
      anti_windup_(integral.anti_windup),
      A_(Eigen::MatrixXd::Zero(num_states() + num_integrals(), num_states() + num_integrals())),
      B_(Eigen::MatrixXd::Zero(num_states() + num_integrals(), num_inputs())),
      gain_(Eigen::MatrixXd::Zero(num_inputs(), num_states() + num_integrals())),
      care_(num_states() + num_integrals(), num_inputs()),
      error_(Eigen::VectorXd::Zero(num_states() + num_integrals())),
      integral_(Eigen::VectorXd::Zero(num_integrals())),
      initial_payload_(model_payload),
      estimator_enabled_(estimator.enabled),
      estimator_(robot, estimator, model_payload),
      command_(Eigen::VectorXd::Zero(num_inputs())),
      speeds_(Eigen::VectorXd::Zero(num_inputs())),
      limits_(Eigen::VectorXd::Zero(num_inputs())) {
  check_riccati_weights(robot, Q_, R_);
  if (!(gravity_factor_min_height >= 0.0) || !std::isfinite(gravity_factor_min_height))
    throw std::invalid_argument("SDRE fails: gravity_factor_min_height must be finite and >= 0");
  const int s = num_states(), k = num_integrals();
  R_llt_.compute(R_);
  previous_gain_ = Eigen::MatrixXd::Zero(num_inputs(), s + k);
  gain_slope_ = Eigen::MatrixXd::Zero(num_inputs(), s + k);
  candidate_gain_ = Eigen::MatrixXd::Zero(num_inputs(), s + k);
  btp_ = Eigen::MatrixXd::Zero(num_inputs(), s + k);
  for (Eigen::MatrixXd* M : {&atp_, &quadratic_, &residual_})
    *M = Eigen::MatrixXd::Zero(s + k, s + k);
  Qa_ = Eigen::MatrixXd::Zero(s + k, s + k);
  Qa_.topLeftCorner(s, s) = Q_;
  // The integrator rows of the augmented A: z' = S (X - X_d), constant (sdre_matrices fills
  // only the top-left 2n x 2n block).
  for (int i = 0; i < k; ++i) {
    Qa_(s + i, s + i) = integral_weights_(i);
    A_(s + i, integral_index_[static_cast<std::size_t>(i)]) = 1.0;
  }
}

// The skip rule keeps at most this many updates in a row before it solves again (and so
// re-measures how the gain error follows the residual).
constexpr int kMaxConsecutiveSkips = 16;

void RiccatiFeedbackController::solve_gain(double t, const Eigen::Ref<const Eigen::VectorXd>& x) {
  const int n = robot_.num_coordinates();
  robot_.evaluate(x.head(n), x.tail(n), model_payload_, model_);
  const int s = num_states();
  diagnostics_.gravity_terms_dropped += sdre_matrices(robot_, model_, gravity_factor_min_height_,
                                                      A_.topLeftCorner(s, s), B_.topRows(s));
  previous_gain_ = gain_;
  const double tolerance = gain_policy_.reuse_tolerance;
  // The residual of the previous solution for the new problem (and its gain, in
  // candidate_gain_): the skip rule's measure, before a solve its calibration.
  const double residual =
      tolerance > 0.0 && care_.has_solution() ? previous_solution_residual() : 0.0;
  if (tolerance > 0.0 && has_error_ratio_ && consecutive_skips_ < kMaxConsecutiveSkips) {
    const double estimate = error_ratio_ * residual;
    if (estimate <= tolerance) {
      gain_ = candidate_gain_;
      ++consecutive_skips_;
      ++diagnostics_.gain_solves_skipped;
      diagnostics_.max_skip_error_estimate =
          std::max(diagnostics_.max_skip_error_estimate, estimate);
      set_gain_knot(t);
      return;
    }
  }
  try {
    care_.solve(A_, B_, Qa_, R_);
  } catch (const CareError& error) {
    throw ControlError("update_gain fails: the " + name() +
                       " gain has no stabilising CARE solution at t = " + format_number(t) +
                       " s: " + error.what());
  }
  gain_ = care_.gain();
  consecutive_skips_ = 0;
  if (tolerance > 0.0 && residual > 0.0) {
    // How the relative gain error of a kept solution follows its relative residual, measured
    // on this solve: ||K(P_old) - K|| / ||K|| = ratio * residual to first order (the error
    // P_old - P is the closed-loop Lyapunov operator's inverse applied to the residual).
    error_ratio_ = (candidate_gain_ - gain_).norm() / (gain_.norm() * residual);
    has_error_ratio_ = std::isfinite(error_ratio_);
  }
  const CareInfo& info = care_.info();
  ++diagnostics_.gain_updates;
  diagnostics_.care_iterations += info.iterations;
  if (info.fallback) ++diagnostics_.care_fallbacks;
  diagnostics_.max_care_residual = std::max(diagnostics_.max_care_residual, info.relative_residual);
  set_gain_knot(t);
}

double RiccatiFeedbackController::previous_solution_residual() {
  const Eigen::MatrixXd& P = care_.solution();
  btp_.noalias() = B_.transpose() * P;
  candidate_gain_ = btp_;
  R_llt_.solveInPlace(candidate_gain_);
  atp_.noalias() = A_.transpose() * P;
  quadratic_.noalias() = btp_.transpose() * candidate_gain_;
  residual_ = atp_ + atp_.transpose() - quadratic_ + Qa_;
  const double scale = Qa_.norm() + 2.0 * atp_.norm() + quadratic_.norm();
  return scale > 0.0 ? residual_.norm() / scale : residual_.norm();
}

void RiccatiFeedbackController::set_gain_knot(double t) {
  has_slope_ = gain_policy_.first_order_hold && has_knot_ && t > knot_time_;
  if (has_slope_) {
    slope_horizon_ = t - knot_time_;
    gain_slope_ = (gain_ - previous_gain_) / slope_horizon_;
  }
  knot_time_ = t;
  has_knot_ = true;
}

void RiccatiFeedbackController::set_gain(const Eigen::Ref<const Eigen::MatrixXd>& gain) {
  if (gain.rows() != gain_.rows() || gain.cols() != gain_.cols())
    throw std::invalid_argument("set_gain fails: the gain must be " + std::to_string(gain_.rows()) +
                                " x " + std::to_string(gain_.cols()));
  gain_ = gain;
  has_slope_ = false;
}

void RiccatiFeedbackController::torques(const DesiredMotion& desired,
                                        const Eigen::Ref<const Eigen::VectorXd>& x,
                                        Eigen::Ref<Eigen::VectorXd> tau) {
  const int n = robot_.num_coordinates();
  error_.head(n) = x.head(n) - desired.X;
  error_.segment(n, n) = x.tail(n) - desired.Xd;
  if (num_integrals() > 0) error_.tail(num_integrals()) = integral_;
  tau = feedforward(desired);
  tau.noalias() -= gain_ * error_;
  if (has_slope_ && gain_policy_.first_order_hold) {
    // The first-order hold's extrapolation (GainUpdatePolicy).
    const double dt = std::min(std::max(desired.t - knot_time_, 0.0), slope_horizon_);
    if (dt > 0.0) tau.noalias() -= (dt * gain_slope_) * error_;
  }
}

void RiccatiFeedbackController::advance(double, const DesiredMotion& desired,
                                        const Eigen::Ref<const Eigen::VectorXd>& x_measured,
                                        double dt) {
  advance_state(desired, x_measured, dt, nullptr);
}

void RiccatiFeedbackController::advance(double, const DesiredMotion& desired,
                                        const Eigen::Ref<const Eigen::VectorXd>& x_measured,
                                        double dt, const AppliedTorques& applied) {
  const int m = num_inputs();
  if (applied.known && (applied.start.size() != m || applied.end.size() != m))
    throw std::invalid_argument("advance fails: the applied torques have sizes " +
                                std::to_string(applied.start.size()) + " and " +
                                std::to_string(applied.end.size()) + ", expected " +
                                std::to_string(m) + " (one per motor)");
  advance_state(desired, x_measured, dt, &applied);
}

void RiccatiFeedbackController::integral_linearisation(
    Eigen::Ref<Eigen::MatrixXd> selection, Eigen::Ref<Eigen::MatrixXd> torque_per_integral) const {
  const int k = num_integrals();
  if (selection.rows() != k || selection.cols() != num_states() ||
      torque_per_integral.rows() != num_inputs() || torque_per_integral.cols() != k)
    throw std::invalid_argument("integral_linearisation fails: the outputs are " +
                                std::to_string(selection.rows()) + " x " +
                                std::to_string(selection.cols()) + " and " +
                                std::to_string(torque_per_integral.rows()) + " x " +
                                std::to_string(torque_per_integral.cols()) + ", expected " +
                                std::to_string(k) + " x " + std::to_string(num_states()) + " and " +
                                std::to_string(num_inputs()) + " x " + std::to_string(k));
  selection.setZero();
  for (int i = 0; i < k; ++i) selection(i, integral_index_[static_cast<std::size_t>(i)]) = 1.0;
  // tau = tau_ff - [K_x K_i] [x - x_d; z] (torques()).
  torque_per_integral = -gain_.rightCols(k);
}

void RiccatiFeedbackController::advance_state(const DesiredMotion& desired,
                                              const Eigen::Ref<const Eigen::VectorXd>& x_measured,
                                              double dt, const AppliedTorques* applied) {
  if (!has_internal_state()) return;
  const int n = robot_.num_coordinates();
  if (x_measured.size() != 2 * n)
    throw std::invalid_argument("advance fails: x_measured has size " +
                                std::to_string(x_measured.size()) + ", expected " +
                                std::to_string(2 * n) + " ([X; X'])");
  if (!(dt >= 0.0) || !std::isfinite(dt))
    throw std::invalid_argument("advance fails: dt must be finite and >= 0, got " +
                                format_number(dt));
  // The command the held integral and estimate give at the measured state, against the
  // envelope at the measured motor speeds (the control layer's own anti-windup decision).
  torques(desired, x_measured, command_);
  estimator_.evaluate(x_measured, estimator_enabled_);
  robot_.motor_speeds(estimator_.evaluation(), speeds_);
  robot_.torque_limits(speeds_, limits_);
  saturated_ = false;
  for (int j = 0; j < num_inputs(); ++j)
    if (std::abs(command_(j)) > limits_(j)) saturated_ = true;
  ++diagnostics_.state_advances;

  if (num_integrals() > 0) {
    if (saturated_ && anti_windup_ == AntiWindup::kConditional) {
      ++diagnostics_.integral_frozen;
    } else {
      for (int i = 0; i < num_integrals(); ++i) {
        const int c = integral_index_[static_cast<std::size_t>(i)];
        integral_(i) += dt * (x_measured(c) - desired.X(c));
      }
    }
  }
  if (estimator_enabled_) {
    if (applied == nullptr) {
      // The own command at the measured state stands for what was applied just before.
      estimator_.update(x_measured, nullptr, command_, dt, !saturated_, !saturated_);
    } else if (applied->known) {
      estimator_.update(x_measured, &applied->start, applied->end, dt, !saturated_, !saturated_);
    } else {  // no interval of the plant ends here; the next one starts here
      estimator_.update(x_measured, nullptr, command_, dt, false, !saturated_);
    }
    if (saturated_) ++diagnostics_.estimator_skipped;
    const double estimate = estimator_.estimate();
    if (estimate < 0.0) ++diagnostics_.estimate_clamped;
    set_model_payload(std::max(0.0, estimate));
    if (applied == nullptr) {
      // The torque applied from now on: with the new estimate and integral.
      torques(desired, x_measured, command_);
      estimator_.set_applied_torque(command_);
    }
  }
}

void RiccatiFeedbackController::reset() {
  Controller::reset();
  integral_.setZero();
  saturated_ = false;
  has_knot_ = false;
  has_slope_ = false;
  has_error_ratio_ = false;
  consecutive_skips_ = 0;
  if (estimator_enabled_) {
    estimator_.reset();
    set_model_payload(initial_payload_);
  }
}

// ---- SDRE, LQR ----------------------------------------------------------------------------

SdreController::SdreController(const Robot& robot, double model_payload, Eigen::MatrixXd Q,
                               Eigen::MatrixXd R, double gravity_factor_min_height,
                               const IntegralActionSettings& integral,
                               const PayloadEstimatorSettings& estimator)
    : RiccatiFeedbackController(robot, model_payload, std::move(Q), std::move(R),
                                gravity_factor_min_height, integral, estimator) {}

void SdreController::reset() {
  RiccatiFeedbackController::reset();
  care_.reset();
  gain_.setZero();
}

void SdreController::update_gain(double t, const Eigen::Ref<const Eigen::VectorXd>& x) {
  solve_gain(t, x);
}

LqrController::LqrController(const Robot& robot, double model_payload, Eigen::MatrixXd Q,
                             Eigen::MatrixXd R, double gravity_factor_min_height,
                             const IntegralActionSettings& integral,
                             const PayloadEstimatorSettings& estimator)
    : RiccatiFeedbackController(robot, model_payload, std::move(Q), std::move(R),
                                gravity_factor_min_height, integral, estimator) {
  Eigen::VectorXd home = Eigen::VectorXd::Zero(num_states());
  home.head(robot.num_coordinates()) = robot.home();
  solve_gain(0.0, home);
}

}  // namespace cablerobot
