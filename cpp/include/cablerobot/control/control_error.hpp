// The error a controller raises when it cannot produce torques.
#pragma once

#include <stdexcept>

namespace cablerobot {

/// A numerical failure of a controller: no stabilising gain exists at the state it was asked
/// about (the CARE of the SDRE/LQR has no stabilising solution there). The message names the
/// controller, the time and the CARE's reason. The control layer's own error (it knows nothing
/// of simulations); the simulator lets it through unchanged, and Python sees it as
/// cablerobot.ControlError, a subclass of cablerobot.SimulationError (so code catching a failed
/// run keeps working).
class ControlError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace cablerobot
