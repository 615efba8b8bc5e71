// The pose from the motor encoders (cpp/include/cablerobot/model/encoder_estimate.hpp).
#include "cablerobot/model/encoder_estimate.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "cablerobot/base/format.hpp"
#include "cablerobot/model/forward_kinematics.hpp"

namespace cablerobot {

namespace {
constexpr double kTolerance = 1e-12;  // [m] Gauss-Newton's stop
constexpr double kAccept = 1e-9;      // [m] the worst residual an estimate may have
constexpr int kIterations = 8;
}  // namespace

EncoderEstimator::EncoderEstimator(const Robot& model, Eigen::VectorXd reference_lengths,
                                   Eigen::VectorXd axial_stiffness)
    : model_(model),
      n_(model.num_coordinates()),
      m_(model.num_cables()),
      l0ref_(std::move(reference_lengths)),
      ea_(std::move(axial_stiffness)),
      lm_(m_),
      res_(m_),
      ldot_(m_),
      step_(n_),
      rhs_(n_),
      zero_(Eigen::VectorXd::Zero(n_)),
      normal_(n_, n_),
      llt_(n_),
      ev_(model.make_workspace()) {
  if (l0ref_.size() != m_ || !l0ref_.allFinite() || (m_ > 0 && l0ref_.minCoeff() <= 0.0))
    throw std::invalid_argument("EncoderEstimator fails: reference_lengths must be " +
                                std::to_string(m_) + " positive lengths [m]");
  if (ea_.size() != 0 && (ea_.size() != m_ || !ea_.allFinite() || ea_.minCoeff() <= 0.0))
    throw std::invalid_argument(
        "EncoderEstimator fails: axial_stiffness must be empty (rigid) or " + std::to_string(m_) +
        " positive EA [N]");
  if (m_ < n_)
    throw std::invalid_argument("EncoderEstimator fails: " + std::to_string(m_) +
                                " cables cannot determine " + std::to_string(n_) + " coordinates");
}

void EncoderEstimator::measured_lengths(const Eigen::Ref<const Eigen::VectorXd>& beta,
                                        const Eigen::Ref<const Eigen::VectorXd>& tensions,
                                        Eigen::Ref<Eigen::VectorXd> lengths) const {
  lengths = l0ref_ - model_.drum_radii().cwiseProduct(beta);
  if (compensates_stretch()) lengths.array() *= 1.0 + tensions.array().cwiseMax(0.0) / ea_.array();
}

void EncoderEstimator::estimate(const Eigen::Ref<const Eigen::VectorXd>& beta,
                                const Eigen::Ref<const Eigen::VectorXd>& beta_dot,
                                const Eigen::Ref<const Eigen::VectorXd>& tensions,
                                const Eigen::Ref<const Eigen::VectorXd>& tension_rates,
                                const Eigen::Ref<const Eigen::VectorXd>& guess,
                                Eigen::Ref<Eigen::VectorXd> x) {
  measured_lengths(beta, tensions, lm_);
  auto X = x.head(n_);
  X = guess;
  residual_ = 1e300;
  for (int i = 0; i <= kIterations; ++i) {
    model_.evaluate(X, zero_, 0.0, ev_);
    res_ = ev_.lengths - lm_;
    residual_ = res_.cwiseAbs().maxCoeff();
    if (residual_ <= kTolerance || i == kIterations) break;
    normal_.noalias() = ev_.L.transpose() * ev_.L;
    rhs_.noalias() = ev_.L.transpose() * res_;
    llt_.compute(normal_);
    if (llt_.info() != Eigen::Success) break;
    step_ = llt_.solve(rhs_);
    X -= step_;
  }
  if (!(residual_ <= kAccept)) {
    // Far from the guess (or L degenerate): the damped search, allocating but rare.
    const ForwardKinematicsResult fk = forward_kinematics(model_, lm_, guess);
    if (!(fk.residual <= kAccept))
      throw std::runtime_error(
          "encoder estimate fails: the forward kinematics of the wound "
          "lengths does not converge (residual " +
          format_number(fk.residual) + " m)");
    X = fk.X;
    model_.evaluate(X, zero_, 0.0, ev_);
    residual_ = fk.residual;
  }
  // X' from l' = L X' (least squares), ev_ holds L at X.
  ldot_ = -model_.drum_radii().cwiseProduct(beta_dot);
  if (compensates_stretch()) {
    const auto& r = model_.drum_radii();
    ldot_.array() *= 1.0 + tensions.array().cwiseMax(0.0) / ea_.array();
    ldot_.array() += (l0ref_ - r.cwiseProduct(beta)).array() * tension_rates.array() / ea_.array();
  }
  normal_.noalias() = ev_.L.transpose() * ev_.L;
  rhs_.noalias() = ev_.L.transpose() * ldot_;
  llt_.compute(normal_);
  if (llt_.info() != Eigen::Success)
    throw std::runtime_error("encoder estimate fails: the cable Jacobian is rank deficient");
  x.tail(n_) = llt_.solve(rhs_);
}

}  // namespace cablerobot
