// Compute-time statistics of a run (the gain updates' and feedbacks' durations).
#pragma once

#include <vector>

#include "cablerobot/simulation/simulator.hpp"

namespace cablerobot {

/// Statistics of many durations without storing them: a histogram with logarithmic bins
/// 0.5 % wide from 1 ns to 100 s (quantiles to 0.5 %), exact count, mean and maximum.
/// Recording allocates nothing.
class DurationRecorder {
 public:
  DurationRecorder();
  void add(double seconds);
  void clear();
  long count() const { return count_; }
  TimingStatistics statistics() const;

 private:
  double quantile(double q) const;  // seconds
  std::vector<long> bins_;
  long count_ = 0;
  double sum_ = 0.0;
  double max_ = 0.0;
};

}  // namespace cablerobot
