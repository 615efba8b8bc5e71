// Layering check (tests/cpp/layering.cmake): compiled as part of layer "trajectory", includes
// a header of layer "simulation"; must fail: the simulator follows trajectories, not the
// other way round.
#include "cablerobot/simulation/simulation_error.hpp"
