// Timing helpers shared by the C++ micro-benchmarks (not part of the library).
#pragma once

#include <algorithm>
#include <ctime>
#include <vector>

namespace cablerobot_bench {

/// CPU time of this thread in microseconds (a shared machine's load does not count).
inline double now_us() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e6 * static_cast<double>(t.tv_sec) + 1e-3 * static_cast<double>(t.tv_nsec);
}

/// Median of the samples (the upper one of the middle pair for an even count).
inline double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace cablerobot_bench
