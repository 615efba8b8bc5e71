// What the controller sees of the plant's state: measurement noise and delay (measurement.cpp).
// Internal to the simulation layer; docs/simulation.md "Plant options".
#pragma once

#include <Eigen/Core>

#include "cablerobot/simulation/normal_source.hpp"
#include "cablerobot/simulation/simulator.hpp"

namespace cablerobot::simulator_detail {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// NormalSource: cablerobot/simulation/normal_source.hpp (shared with the elastic plant).

// The whole number of control periods in the measurement delay, checked by validate.
int delay_samples(const SimulationSettings& s);

// The state the controller sees: the plant's state plus Gaussian noise, measurement_delay
// old. Sampled timing: one measurement per control sample, kept in a ring buffer of the
// last delay + 1 (allocated here, before the loop). Continuous timing (no delay): the noise
// drawn at each gain update is added to the current state until the next one.
class Measurement {
 public:
  Measurement(const SimulationSettings& s, int n);

  // Whether the controller sees anything but the plant's state.
  bool active() const { return noisy_ || delay_ > 0; }
  bool noisy() const { return noisy_; }

  // Sampled timing, at control sample k (k = 0, 1, ...): measures x, returns what the
  // controller sees (the measurement of sample k - delay; before the first one, sample 0's).
  const VectorXd& at_control_sample(const VectorXd& x);

  // Continuous timing, at a gain update: new noise, held until the next update.
  void at_gain_update() { draw_noise(); }

  // Continuous timing: what the controller sees at the plant's state y.
  const VectorXd& seen(const Eigen::Ref<const VectorXd>& y);

 private:
  void draw_noise();

  double position_std_, velocity_std_;
  bool noisy_;
  int delay_, n_;
  NormalSource normals_;
  VectorXd noise_, seen_;
  MatrixXd ring_;  // (2n x delay + 1) measurements, column k mod (delay + 1)
  long samples_ = 0;
};

}  // namespace cablerobot::simulator_detail
