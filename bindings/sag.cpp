// Bindings of the cables with weight: the sag report per pose and one catenary
// (cpp/include/cablerobot/model/sagging_cable.hpp; the Python facade is cablerobot.sag).
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "bindings.hpp"
#include "cablerobot/model/robot.hpp"
#include "cablerobot/model/sagging_cable.hpp"
#include "value_class.hpp"

namespace py = pybind11;
using namespace pybind11::literals;

namespace cablerobot::bindings {

void bind_sag(py::module_& m) {
  py::register_exception<CatenaryError>(m, "CatenaryError", PyExc_RuntimeError);
  bind_value<SagReport>(
      m, "SagReport",
      "Per cable at a pose under its static tensions: whether sag matters (C++ SagReport).",
      std::make_tuple(
          field("tensions", &SagReport::tensions, "(m) static tensions at the winch ends [N]"),
          field("end_tensions", &SagReport::end_tensions, "(m) tensions at the body ends [N]"),
          field("horizontal_forces", &SagReport::horizontal_forces, "(m) H [N]"),
          field("sag", &SagReport::sag, "(m) largest distance from the chord [m]"),
          field("sag_ratio", &SagReport::sag_ratio, "(m) sag / chord"),
          field("end_angle", &SagReport::end_angle,
                "(m) tangent at the body end to the chord [rad]"),
          field("start_angle", &SagReport::start_angle,
                "(m) tangent at the ground end to the chord [rad]"),
          field("unstrained_length", &SagReport::unstrained_length,
                "(m) L0 [m]; NaN for a straight rigid cable"),
          field("chord", &SagReport::chord, "(m) length of the free span's chord [m]"),
          field("straight_tensions", &SagReport::straight_tensions,
                "(m) the static tensions with every mu = 0 [N]"),
          field("status", &SagReport::status, "of the static tension distribution"),
          field("iterations", &SagReport::iterations,
                "of the catenaries' fixed point (0: no cable has weight)")));
  bind_value<SaggingCable>(
      m, "SaggingCable", "One catenary over a span (C++ SaggingCable).",
      std::make_tuple(
          field("H", &SaggingCable::H, "horizontal force [N]"),
          field("V_start", &SaggingCable::V_start, "vertical force at the start [N]"),
          field("V_end", &SaggingCable::V_end, "vertical force at the end [N]"),
          field("T_start", &SaggingCable::T_start, "tension at the start [N]"),
          field("T_end", &SaggingCable::T_end, "tension at the end [N]"),
          field("unstrained_length", &SaggingCable::unstrained_length, "L0 [m]"),
          field("start_tangent", &SaggingCable::start_tangent, "(3) unit tangent at the start"),
          field("end_tangent", &SaggingCable::end_tangent, "(3) unit tangent at the end"),
          field("sag", &SaggingCable::sag, "largest distance from the chord [m]"),
          field("start_angle", &SaggingCable::start_angle, "tangent to chord at the start [rad]"),
          field("end_angle", &SaggingCable::end_angle, "tangent to chord at the end [rad]"),
          field("plane_stiffness", &SaggingCable::plane_stiffness,
                "(2 x 2) d(H, V)/d(l, h) at fixed L0 [N/m]"),
          field("stiffness", &SaggingCable::stiffness,
                "(3 x 3) -d f_end / d end at fixed L0 [N/m]"),
          field("iterations", &SaggingCable::iterations, "Newton's")));
  m.def(
      "has_cable_weight", [](const Robot& r) { return has_cable_weight(r.description()); },
      "robot"_a);
  m.def("sag_report", &sag_report, "robot"_a, "X"_a, "payload"_a = 0.0);
  m.def(
      "sagging_cable",
      [](const Eigen::Vector3d& start, const Eigen::Vector3d& end, const Eigen::Vector3d& gravity,
         double tension, double EA, double w) {
        return sagging_cable_from_tension(cable_span(start, end, gravity), tension, EA, w);
      },
      "start"_a, "end"_a, "gravity"_a, "tension"_a, "EA"_a, "w"_a);
}

}  // namespace cablerobot::bindings
