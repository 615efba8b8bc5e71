// Bindings of the solvers layer.
#include "bindings.hpp"

namespace cablerobot::bindings {

void bind_solvers(pybind11::module_& /*m*/) {}

}  // namespace cablerobot::bindings
