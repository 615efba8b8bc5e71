// Layering check (tests/cpp/layering.cmake): compiled as part of layer "solvers", includes
// a header of layer "model"; must fail: the solvers do not depend on the model.
#include "cablerobot/model/robot.hpp"
