// Bindings of the closed-form capacity along a path (python/cablerobot/capacity.py is the
// Python facade; C++: cablerobot/analysis/path_capacity.hpp).
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <memory>

#include "bindings.hpp"
#include "cablerobot/analysis/path_capacity.hpp"

namespace py = pybind11;
using namespace py::literals;

namespace cablerobot::bindings {

void bind_capacity(py::module_& m) {
  py::class_<CapacityBinding>(m, "CapacityBinding", "The constraint that sets a path capacity.")
      .def_readonly("constraint", &CapacityBinding::constraint)
      .def_readonly("index", &CapacityBinding::index)
      .def_readonly("time", &CapacityBinding::time)
      .def_readonly("side", &CapacityBinding::side)
      .def_readonly("value_at_zero", &CapacityBinding::value_at_zero)
      .def_readonly("slope", &CapacityBinding::slope)
      .def_readonly("limit", &CapacityBinding::limit);

  py::class_<PathCapacity>(m, "PathCapacity", "Result of the closed-form path capacity.")
      .def_readonly("status", &PathCapacity::status)
      .def_readonly("payload", &PathCapacity::payload)
      .def_readonly("binding", &PathCapacity::binding)
      .def_readonly("binding_bound", &PathCapacity::binding_bound)
      .def_readonly("samples", &PathCapacity::samples)
      .def_readonly("samples_evaluated", &PathCapacity::samples_evaluated)
      .def_readonly("min_cable_distance", &PathCapacity::min_cable_distance)
      .def_readonly("min_cable_distance_time", &PathCapacity::min_cable_distance_time)
      .def_readonly("cable_a", &PathCapacity::cable_a)
      .def_readonly("cable_b", &PathCapacity::cable_b)
      .def_readonly("min_cable_distance_limit", &PathCapacity::min_cable_distance_limit)
      .def_readonly("min_tension_limit", &PathCapacity::min_tension_limit)
      .def_readonly("max_speed_ratio", &PathCapacity::max_speed_ratio)
      .def_readonly("min_lengths", &PathCapacity::min_lengths)
      .def_readonly("max_lengths", &PathCapacity::max_lengths)
      .def_readonly("interference_ok", &PathCapacity::interference_ok)
      .def_readonly("t", &PathCapacity::t)
      .def_readonly("torque_margin", &PathCapacity::torque_margin)
      .def_readonly("tension_margin", &PathCapacity::tension_margin)
      .def_readonly("torque0", &PathCapacity::torque0)
      .def_readonly("torque_slope", &PathCapacity::torque_slope)
      .def_readonly("tension0", &PathCapacity::tension0)
      .def_readonly("tension_slope", &PathCapacity::tension_slope)
      .def_readonly("envelope", &PathCapacity::envelope)
      .def_readonly("cable_distance", &PathCapacity::cable_distance);

  m.def(
      "_path_capacity",
      [](const Robot& robot, std::shared_ptr<Trajectory> trajectory, double sample_dt,
         double duration, int stride, double refine_fraction, double binding_tolerance, bool torque,
         bool tension, double min_tension, double min_cable_distance, bool record_margins) {
        if (!trajectory) throw std::invalid_argument("path_capacity fails: trajectory is None");
        PathCapacitySettings s;
        s.sample_dt = sample_dt;
        s.duration = duration;
        s.stride = stride;
        s.refine_fraction = refine_fraction;
        s.binding_tolerance = binding_tolerance;
        s.torque = torque;
        s.tension = tension;
        s.min_tension = min_tension;
        s.min_cable_distance = min_cable_distance;
        s.record_margins = record_margins;
        py::gil_scoped_release release;
        return path_capacity(robot, *trajectory, s);
      },
      "robot"_a, "trajectory"_a, "sample_dt"_a, "duration"_a, "stride"_a, "refine_fraction"_a,
      "binding_tolerance"_a, "torque"_a, "tension"_a, "min_tension"_a, "min_cable_distance"_a,
      "record_margins"_a, "Closed-form capacity along a desired trajectory (the GIL is released).");

  m.def("_capacity_sample_times", &capacity_sample_times, "duration"_a, "dt"_a);
}

}  // namespace cablerobot::bindings
