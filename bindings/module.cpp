// cablerobot._core: the pybind11 module. C++ exceptions become Python ones:
// std::invalid_argument -> ValueError (pybind11's default), std::runtime_error ->
// RuntimeError, and the library's own error classes -> the subclasses registered by each
// bind_<area>.
#include <pybind11/pybind11.h>

#include "bindings.hpp"

namespace py = pybind11;

PYBIND11_MODULE(_core, m) {
  m.doc() = "C++ core of cablerobot (private; use the cablerobot package).";
  m.attr("__version__") = CABLEROBOT_VERSION;
  cablerobot::bindings::bind_model(m);
  cablerobot::bindings::bind_solvers(m);
  cablerobot::bindings::bind_simulation(m);
  cablerobot::bindings::bind_scenario(m);
  cablerobot::bindings::bind_toolkit(m);
  cablerobot::bindings::bind_capacity(m);
  cablerobot::bindings::bind_stepper(m);
  cablerobot::bindings::bind_elastic(m);
  cablerobot::bindings::bind_elastic_plant(m);
  cablerobot::bindings::bind_sag(m);
}
