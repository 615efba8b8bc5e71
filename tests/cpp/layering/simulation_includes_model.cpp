// Layering check (tests/cpp/layering.cmake): compiled as part of layer "simulation", includes
// a header of layer "model"; must compile: the simulation depends on the model through control.
#include "cablerobot/model/robot.hpp"
