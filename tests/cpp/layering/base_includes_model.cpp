// Layering check (tests/cpp/layering.cmake): compiled as part of layer "base", includes a header
// of layer "model"; must fail: the base layer depends on nothing.
#include "cablerobot/model/robot.hpp"
