// Layering check (tests/cpp/layering.cmake): compiled as part of layer "model", includes
// a header of layer "solvers"; must fail: the model does not depend on the solvers.
#include "cablerobot/solvers/care.hpp"
