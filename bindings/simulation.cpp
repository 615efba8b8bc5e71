// Bindings of the simulation layer.
#include "bindings.hpp"

namespace cablerobot::bindings {

void bind_simulation(pybind11::module_& /*m*/) {}

}  // namespace cablerobot::bindings
