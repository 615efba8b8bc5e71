// Layering check (tests/cpp/layering.cmake): compiled as part of layer "analysis", includes
// a header of layer "simulation"; must fail: the analyses (the capacity along a path, the
// workspace) use the model and the trajectory alone, so they build without the simulator,
// the controllers and CVODE.
#include "cablerobot/simulation/simulator.hpp"
