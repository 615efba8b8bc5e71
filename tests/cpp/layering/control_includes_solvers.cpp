// Layering check (tests/cpp/layering.cmake): compiled as part of layer "control", includes
// a header of layer "solvers"; must compile: a controller solves the CARE.
#include "cablerobot/solvers/care.hpp"
