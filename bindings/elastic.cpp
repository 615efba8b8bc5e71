// Bindings of the elastic-cable model: stiffness matrices and natural modes
// (cpp/include/cablerobot/model/stiffness.hpp; the Python facade is cablerobot.elastic).
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "bindings.hpp"
#include "cablerobot/model/stiffness.hpp"
#include "value_class.hpp"

namespace py = pybind11;
using namespace pybind11::literals;

namespace cablerobot::bindings {

void bind_elastic(py::module_& m) {
  py::enum_<MotorCoupling>(m, "MotorCoupling",
                           "How the motors enter the modes (C++ MotorCoupling).")
      .value("locked", MotorCoupling::locked)
      .value("free", MotorCoupling::free);
  bind_value<StiffnessMatrices>(
      m, "StiffnessMatrices",
      "The stiffness matrix at (X, T) and its parts (C++ StiffnessMatrices).",
      std::make_tuple(
          field("elastic", &StiffnessMatrices::elastic, "(n x n) L^T diag(k) L"),
          field("geometric", &StiffnessMatrices::geometric, "(n x n) sum_k T_k d2 l_k / dX2"),
          field("gravity", &StiffnessMatrices::gravity, "(n x n) dD/dX"),
          field("total", &StiffnessMatrices::total, "(n x n) elastic + geometric + gravity"),
          field("cable_stiffness", &StiffnessMatrices::cable_stiffness,
                "(m) k = (EA + T) / l [N/m]"),
          field("unstretched_length", &StiffnessMatrices::unstretched_length,
                "(m) l0 = l EA / (EA + T) [m]"),
          field("lengths", &StiffnessMatrices::lengths, "(m) l [m]")));
  bind_value<NaturalModes>(
      m, "NaturalModes", "Natural modes, lowest first (C++ NaturalModes).",
      std::make_tuple(field("eigenvalues", &NaturalModes::eigenvalues, "omega^2 [rad^2/s^2]"),
                      field("frequencies", &NaturalModes::frequencies,
                            "[Hz]; negative for an unstable direction"),
                      field("shapes", &NaturalModes::shapes, "mode shapes (columns), v^T M v = 1"),
                      field("motors", &NaturalModes::motors, "locked or free motors")));
  m.def("cable_axial_stiffness", &cable_axial_stiffness, "robot"_a);
  m.def("cable_axial_damping", &cable_axial_damping, "robot"_a);
  m.def("cable_length_hessians", &cable_length_hessians, "robot"_a, "X"_a);
  m.def("stiffness_matrices", &stiffness_matrices, "robot"_a, "X"_a, "T"_a, "EA"_a,
        "payload"_a = 0.0);
  m.def("natural_modes", &natural_modes, "robot"_a, "X"_a, "T"_a, "EA"_a, "payload"_a = 0.0,
        "motors"_a = MotorCoupling::locked);
}

}  // namespace cablerobot::bindings
