// Timing helpers shared by the C++ micro-benchmarks (not part of the library).
#pragma once

#include <algorithm>
#include <ctime>
#include <string>
#include <vector>

namespace cablerobot_bench {

/// CPU time of this thread in microseconds (a shared machine's load does not count).
inline double now_us() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e6 * static_cast<double>(t.tv_sec) + 1e-3 * static_cast<double>(t.tv_nsec);
}

/// Whether the first argument is `--quick` (then removed, so that the positional arguments
/// keep their places): small sizes, a few seconds, for scripts/test.sh's check that every
/// benchmark still runs (tests/python/test_benchmarks.py). A quick run measures nothing
/// worth quoting; the full mode (no `--quick`) is what README and the docs report.
inline bool quick_mode(int& argc, char**& argv) {
  if (argc < 2 || std::string(argv[1]) != "--quick") return false;
  argv[1] = argv[0];
  ++argv;
  --argc;
  return true;
}

/// Median of the samples (the upper one of the middle pair for an even count).
inline double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace cablerobot_bench
