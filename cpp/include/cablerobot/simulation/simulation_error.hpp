// The error a closed-loop run raises when it cannot go on.
#pragma once

#include <stdexcept>

namespace cablerobot {

/// A numerical failure of a simulation: CVODE could not advance (the message says which
/// CVODE call failed, its flag, CVODE's own explanation and the time reached), a gain could
/// not be computed, or a sampled-data loop was found unstable at its control rate.
/// Python: cablerobot.SimulationError (a subclass of RuntimeError).
class SimulationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace cablerobot
