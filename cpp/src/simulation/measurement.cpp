// What the controller sees of the plant's state (measurement.hpp).
#include "measurement.hpp"

#include <algorithm>
#include <cmath>

namespace cablerobot::simulator_detail {

int delay_samples(const SimulationSettings& s) {
  return static_cast<int>(std::llround(s.measurement_delay * s.control_rate));
}

Measurement::Measurement(const SimulationSettings& s, int n)
    : position_std_(s.measurement_noise_position),
      velocity_std_(s.measurement_noise_velocity),
      noisy_(s.measurement_noise_position > 0.0 || s.measurement_noise_velocity > 0.0),
      delay_(s.timing == TimingMode::kSampled ? delay_samples(s) : 0),
      n_(n),
      normals_(s.noise_seed),
      noise_(VectorXd::Zero(2 * n)),
      seen_(VectorXd::Zero(2 * n)),
      ring_(MatrixXd::Zero(2 * n, delay_ + 1)) {}

const VectorXd& Measurement::at_control_sample(const VectorXd& x) {
  draw_noise();
  const int slots = delay_ + 1;
  ring_.col(static_cast<Eigen::Index>(samples_ % slots)) = x + noise_;
  if (samples_ == 0)
    for (int j = 1; j < slots; ++j) ring_.col(j) = ring_.col(0);
  const long seen = std::max(0L, samples_ - delay_);
  ++samples_;
  seen_ = ring_.col(static_cast<Eigen::Index>(seen % slots));
  return seen_;
}

const VectorXd& Measurement::seen(const Eigen::Ref<const VectorXd>& y) {
  seen_ = y + noise_;
  return seen_;
}

void Measurement::draw_noise() {
  if (!noisy_) return;
  for (int i = 0; i < 2 * n_; ++i)
    noise_(i) = (i < n_ ? position_std_ : velocity_std_) * normals_.next();
}

}  // namespace cablerobot::simulator_detail
