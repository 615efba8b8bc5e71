// Layering check (tests/cpp/layering.cmake): compiled as part of layer "control", includes
// a header of layer "simulation"; must fail: the simulator uses controllers, not the other way
// round.
#include "cablerobot/simulation/simulation_error.hpp"
