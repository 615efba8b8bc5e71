// Bindings of the model layer.
#include "bindings.hpp"

namespace cablerobot::bindings {

void bind_model(pybind11::module_& /*m*/) {}

}  // namespace cablerobot::bindings
