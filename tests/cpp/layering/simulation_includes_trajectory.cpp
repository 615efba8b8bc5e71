// Layering check (tests/cpp/layering.cmake): compiled as part of layer "simulation", includes
// a header of layer "trajectory"; must compile: the simulator follows a trajectory.
#include "cablerobot/trajectory/trajectory.hpp"
