// The times of a run: the events where the right-hand side may jump and the output samples
// (event_clock.cpp). Internal to the simulation layer.
#pragma once

#include <cmath>
#include <cstddef>
#include <vector>

#include "cablerobot/simulation/simulator.hpp"
#include "cablerobot/trajectory/trajectory.hpp"
#include "simulator_common.hpp"

namespace cablerobot::simulator_detail {

// Times k / rate of a periodic event.
struct Periodic {
  double rate = 0.0;
  long k = 0;
  double time() const { return static_cast<double>(k) / rate; }
};

// The events of a run where the right-hand side may jump, in time order: gain updates
// (continuous timing, state-dependent gain), control samples (sampled timing) and the
// trajectory's breakpoints. Holds only counters; what an event does is handle_events'.
class EventClock {
 public:
  EventClock(const SimulationSettings& s, bool state_dependent_gain, const Trajectory& trajectory,
             double duration);

  // The next time after the events handled so far where the right-hand side may jump (the
  // end of the run at the latest).
  double next_stop() const;

  // Passes a breakpoint at t if there is one; returns whether there was.
  bool pass_breakpoint(double t);

  // Continuous timing: whether a gain update is due at t; passes it.
  bool take_continuous_gain_update(double t);

  // Sampled timing: whether a control sample is due at t; passes it.
  bool take_control_sample(double t);

  // Sampled timing: whether a gain update is due at or before t; passes every one up to t
  // (the gain is re-solved at the first control sample at or after each update).
  bool take_sampled_gain_updates(double t);

 private:
  TimingMode mode_;
  bool state_dependent_gain_;
  double duration_;
  Periodic gains_, controls_;
  std::vector<double> breakpoints_;
  std::size_t next_breakpoint_ = 0;
};

// The output sample times, every output_dt and the end, and the next one due.
class OutputSchedule {
 public:
  OutputSchedule(double duration, double output_dt);
  int size() const { return static_cast<int>(times_.size()); }
  bool done() const { return next_ >= times_.size(); }
  int next_row() const { return static_cast<int>(next_); }
  double next_time() const { return times_[next_]; }
  // Whether the next sample is due at t.
  bool due(double t) const { return !done() && std::abs(times_[next_] - t) <= kTimeTolerance; }
  // Whether the next sample lies before t (and is to be interpolated by the integrator).
  bool before(double t) const { return !done() && times_[next_] < t - kTimeTolerance; }
  void advance() { ++next_; }

 private:
  std::vector<double> times_;
  std::size_t next_ = 0;
};

}  // namespace cablerobot::simulator_detail
