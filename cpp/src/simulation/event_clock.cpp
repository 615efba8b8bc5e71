// The times of a run (event_clock.hpp).
#include "event_clock.hpp"

#include <algorithm>

namespace cablerobot::simulator_detail {

EventClock::EventClock(const SimulationSettings& s, bool state_dependent_gain,
                       const Trajectory& trajectory, double duration)
    : mode_(s.timing),
      state_dependent_gain_(state_dependent_gain),
      duration_(duration),
      gains_{s.gain_rate, 0},
      controls_{s.control_rate, 0} {
  for (double b : trajectory.breakpoints())
    if (b > kTimeTolerance && b < duration - kTimeTolerance) breakpoints_.push_back(b);
}

double EventClock::next_stop() const {
  double next = duration_;
  if (mode_ == TimingMode::kContinuous && state_dependent_gain_)
    next = std::min(next, gains_.time());
  if (mode_ == TimingMode::kSampled) next = std::min(next, controls_.time());
  if (next_breakpoint_ < breakpoints_.size()) next = std::min(next, breakpoints_[next_breakpoint_]);
  return duration_ - next <= kTimeTolerance ? duration_ : next;
}

bool EventClock::pass_breakpoint(double t) {
  if (next_breakpoint_ >= breakpoints_.size() ||
      std::abs(breakpoints_[next_breakpoint_] - t) > kTimeTolerance)
    return false;
  ++next_breakpoint_;
  return true;
}

bool EventClock::take_continuous_gain_update(double t) {
  if (mode_ != TimingMode::kContinuous || !state_dependent_gain_ ||
      std::abs(gains_.time() - t) > kTimeTolerance)
    return false;
  ++gains_.k;
  return true;
}

bool EventClock::take_control_sample(double t) {
  if (mode_ != TimingMode::kSampled || std::abs(controls_.time() - t) > kTimeTolerance)
    return false;
  ++controls_.k;
  return true;
}

bool EventClock::take_sampled_gain_updates(double t) {
  if (gains_.time() > t + kTimeTolerance) return false;
  while (gains_.time() <= t + kTimeTolerance) ++gains_.k;
  return true;
}

OutputSchedule::OutputSchedule(double duration, double output_dt) {
  const long last = static_cast<long>(std::floor(duration / output_dt + 1e-9));
  times_.reserve(last + 2);
  for (long j = 0; j <= last; ++j) times_.push_back(static_cast<double>(j) * output_dt);
  if (times_.back() < duration - kTimeTolerance) times_.push_back(duration);
}

}  // namespace cablerobot::simulator_detail
