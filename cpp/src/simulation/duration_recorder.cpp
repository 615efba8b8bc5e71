#include "cablerobot/simulation/duration_recorder.hpp"

#include <algorithm>
#include <cmath>

namespace cablerobot {

namespace {
constexpr double kMinDuration = 1e-9;   // s
constexpr double kMaxDuration = 100.0;  // s
const double kBinRatio = 1.005;
int bin_count() {
  return static_cast<int>(std::ceil(std::log(kMaxDuration / kMinDuration) / std::log(kBinRatio))) +
         1;
}
}  // namespace

DurationRecorder::DurationRecorder() : bins_(bin_count(), 0) {}

void DurationRecorder::clear() {
  std::fill(bins_.begin(), bins_.end(), 0);
  count_ = 0;
  sum_ = 0.0;
  max_ = 0.0;
}

void DurationRecorder::add(double seconds) {
  const double s = std::max(seconds, kMinDuration);
  int bin = static_cast<int>(std::log(s / kMinDuration) / std::log(kBinRatio));
  bin = std::min(std::max(bin, 0), static_cast<int>(bins_.size()) - 1);
  ++bins_[bin];
  ++count_;
  sum_ += seconds;
  max_ = std::max(max_, seconds);
}

double DurationRecorder::quantile(double q) const {
  if (count_ == 0) return 0.0;
  const double target = q * static_cast<double>(count_);
  long seen = 0;
  for (std::size_t b = 0; b < bins_.size(); ++b) {
    seen += bins_[b];
    if (static_cast<double>(seen) >= target && bins_[b] > 0) {
      // Geometric centre of the bin, but never above the exact maximum.
      const double centre = kMinDuration * std::pow(kBinRatio, static_cast<double>(b) + 0.5);
      return std::min(centre, max_);
    }
  }
  return max_;
}

TimingStatistics DurationRecorder::statistics() const {
  TimingStatistics s;
  s.count = count_;
  if (count_ == 0) return s;
  s.median_us = 1e6 * quantile(0.5);
  s.p99_us = 1e6 * quantile(0.99);
  s.max_us = 1e6 * max_;
  s.mean_us = 1e6 * sum_ / static_cast<double>(count_);
  return s;
}

}  // namespace cablerobot
