// Layering check (tests/cpp/layering.cmake): compiled as part of layer "model", includes
// a header of layer "trajectory"; must fail: the model knows poses, not motions in time.
#include "cablerobot/trajectory/trajectory.hpp"
