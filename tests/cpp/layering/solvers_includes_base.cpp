// Layering check (tests/cpp/layering.cmake): compiled as part of layer "solvers", includes a
// header of layer "base"; must compile: the CARE's messages format numbers with it.
#include "cablerobot/base/format.hpp"
