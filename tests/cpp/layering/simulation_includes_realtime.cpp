// Layering check (tests/cpp/layering.cmake): compiled as part of layer "simulation", includes
// a header of layer "realtime"; must fail: the controller process sits above the simulation.
#include "cablerobot/realtime/protocol.hpp"
