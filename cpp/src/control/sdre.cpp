#include "cablerobot/control/sdre.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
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

// ---- RiccatiFeedbackController ------------------------------------------------------------

RiccatiFeedbackController::RiccatiFeedbackController(const Robot& robot, double model_payload,
                                                     Eigen::MatrixXd Q, Eigen::MatrixXd R,
                                                     double gravity_factor_min_height)
    : Controller(robot, model_payload),
      Q_(std::move(Q)),
      R_(std::move(R)),
      gravity_factor_min_height_(gravity_factor_min_height),
      A_(Eigen::MatrixXd::Zero(num_states(), num_states())),
      B_(Eigen::MatrixXd::Zero(num_states(), num_inputs())),
      gain_(Eigen::MatrixXd::Zero(num_inputs(), num_states())),
      care_(num_states(), num_inputs()),
      error_(Eigen::VectorXd::Zero(num_states())) {
  check_riccati_weights(robot, Q_, R_);
  if (!(gravity_factor_min_height >= 0.0) || !std::isfinite(gravity_factor_min_height))
    throw std::invalid_argument("SDRE fails: gravity_factor_min_height must be finite and >= 0");
}

void RiccatiFeedbackController::solve_gain(double t, const Eigen::Ref<const Eigen::VectorXd>& x) {
  const int n = robot_.num_coordinates();
  robot_.evaluate(x.head(n), x.tail(n), model_payload_, model_);
  diagnostics_.gravity_terms_dropped +=
      sdre_matrices(robot_, model_, gravity_factor_min_height_, A_, B_);
  try {
    care_.solve(A_, B_, Q_, R_);
  } catch (const CareError& error) {
    throw ControlError("update_gain fails: the " + name() +
                       " gain has no stabilising CARE solution at t = " + format_number(t) +
                       " s: " + error.what());
  }
  gain_ = care_.gain();
  const CareInfo& info = care_.info();
  ++diagnostics_.gain_updates;
  diagnostics_.care_iterations += info.iterations;
  if (info.fallback) ++diagnostics_.care_fallbacks;
  diagnostics_.max_care_residual = std::max(diagnostics_.max_care_residual, info.relative_residual);
}

void RiccatiFeedbackController::set_gain(const Eigen::Ref<const Eigen::MatrixXd>& gain) {
  if (gain.rows() != gain_.rows() || gain.cols() != gain_.cols())
    throw std::invalid_argument("set_gain fails: the gain must be " + std::to_string(gain_.rows()) +
                                " x " + std::to_string(gain_.cols()));
  gain_ = gain;
}

void RiccatiFeedbackController::torques(const DesiredMotion& desired,
                                        const Eigen::Ref<const Eigen::VectorXd>& x,
                                        Eigen::Ref<Eigen::VectorXd> tau) {
  const int n = robot_.num_coordinates();
  error_.head(n) = x.head(n) - desired.X;
  error_.tail(n) = x.tail(n) - desired.Xd;
  tau = feedforward(desired);
  tau.noalias() -= gain_ * error_;
}

// ---- SDRE, LQR ----------------------------------------------------------------------------

SdreController::SdreController(const Robot& robot, double model_payload, Eigen::MatrixXd Q,
                               Eigen::MatrixXd R, double gravity_factor_min_height)
    : RiccatiFeedbackController(robot, model_payload, std::move(Q), std::move(R),
                                gravity_factor_min_height) {}

void SdreController::reset() {
  Controller::reset();
  care_.reset();
  gain_.setZero();
}

void SdreController::update_gain(double t, const Eigen::Ref<const Eigen::VectorXd>& x) {
  solve_gain(t, x);
}

LqrController::LqrController(const Robot& robot, double model_payload, Eigen::MatrixXd Q,
                             Eigen::MatrixXd R, double gravity_factor_min_height)
    : RiccatiFeedbackController(robot, model_payload, std::move(Q), std::move(R),
                                gravity_factor_min_height) {
  Eigen::VectorXd home = Eigen::VectorXd::Zero(num_states());
  home.head(robot.num_coordinates()) = robot.home();
  solve_gain(0.0, home);
}

}  // namespace cablerobot
