// Stopping a long run from outside (Ctrl-C): the caller hands simulate() a callback that
// says whether to stop; the integrator asks it between right-hand-side evaluations, at most
// once every InterruptPoll::kPeriod of wall time, so a run stops within milliseconds of the
// request and the check costs nothing measurable (one clock read per evaluation). No global
// state: each run carries its own callback (the Python binding's checks the interpreter's
// signals under the GIL).
#pragma once

#include <chrono>
#include <functional>
#include <stdexcept>
#include <string>

namespace cablerobot {

/// Returns true to stop the run. Called from the thread that runs the simulation.
using InterruptCheck = std::function<bool()>;

/// A run stopped because its InterruptCheck asked for it (not a failure of the model).
class Interrupted : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Rate-limited polling of an InterruptCheck.
class InterruptPoll {
 public:
  /// Wall time between two calls of the check.
  static constexpr std::chrono::milliseconds kPeriod{2};

  InterruptPoll() = default;
  InterruptPoll(InterruptCheck check, std::string context)
      : check_(std::move(check)), context_(std::move(context)) {}

  /// Calls the check if kPeriod has passed since the last call.
  /// @throws Interrupted "<context> fails: interrupted at t = <t> s" if it says stop.
  void poll(double t) {
    if (!check_) return;
    const auto now = std::chrono::steady_clock::now();
    if (now < next_) return;
    next_ = now + kPeriod;
    if (check_()) {
      throw Interrupted(context_ + " fails: interrupted at t = " + std::to_string(t) + " s");
    }
  }

 private:
  InterruptCheck check_;
  std::string context_;
  std::chrono::steady_clock::time_point next_{};
};

}  // namespace cablerobot
