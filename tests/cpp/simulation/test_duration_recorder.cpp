// The compute-time statistics of a run against exact order statistics.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "cablerobot/simulation/duration_recorder.hpp"

namespace cablerobot {
namespace {

TEST(DurationRecorder, DurationStatisticsMatchExactOrderStatistics) {
  std::mt19937 rng(1);
  std::lognormal_distribution<double> duration(std::log(20e-6), 0.7);
  DurationRecorder recorder;
  std::vector<double> values;
  for (int i = 0; i < 20000; ++i) {
    const double v = duration(rng);
    values.push_back(v);
    recorder.add(v);
  }
  std::sort(values.begin(), values.end());
  const TimingStatistics s = recorder.statistics();
  EXPECT_EQ(s.count, 20000);
  EXPECT_NEAR(s.median_us, 1e6 * values[values.size() / 2],
              0.006 * 1e6 * values[values.size() / 2]);
  EXPECT_NEAR(s.p99_us, 1e6 * values[static_cast<std::size_t>(0.99 * values.size())],
              0.006 * 1e6 * values[static_cast<std::size_t>(0.99 * values.size())]);
  EXPECT_DOUBLE_EQ(s.max_us, 1e6 * values.back());
  recorder.clear();
  EXPECT_EQ(recorder.statistics().count, 0);
  EXPECT_EQ(recorder.statistics().median_us, 0.0);
}

}  // namespace
}  // namespace cablerobot
