// What the parts of the closed-loop simulator share (simulator.cpp, closed_loop.cpp,
// measurement.cpp, event_clock.cpp, recorder.cpp): the clock of the compute-time statistics
// and the time resolution of events. Internal to the simulation layer.
#pragma once

#include <chrono>

namespace cablerobot::simulator_detail {

using Clock = std::chrono::steady_clock;

// Two event times closer than this are the same instant [s].
constexpr double kTimeTolerance = 1e-9;

inline double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

}  // namespace cablerobot::simulator_detail
