// Binding of the closed-loop stepper (cpp/include/cablerobot/simulation/stepper.hpp), the C++
// step of cablerobot.gym: one step per call, with the GIL released while it runs.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <memory>
#include <string>

#include "bindings.hpp"
#include "cablerobot/control/controller.hpp"
#include "cablerobot/simulation/stepper.hpp"

namespace py = pybind11;
using namespace py::literals;

namespace cablerobot::bindings {

void bind_stepper(py::module_& m) {
  py::class_<ClosedLoopStepper>(
      m, "_ClosedLoopStepper",
      "The closed loop advanced one control period per step with a torque from outside (C++ "
      "ClosedLoopStepper; cablerobot.gym). Not thread-safe: one per environment.")
      .def(py::init([](std::shared_ptr<Robot> robot, std::shared_ptr<Trajectory> trajectory,
                       const py::dict& controller, const Constraints& constraints,
                       double control_rate, double duration, double rtol, double atol,
                       double atol_velocity, long max_steps) {
             StepperSettings s;
             s.control_rate = control_rate;
             s.duration = duration;
             s.rtol = rtol;
             s.atol = atol;
             s.atol_velocity = atol_velocity;
             s.max_steps = max_steps;
             s.constraints = constraints;
             return std::make_unique<ClosedLoopStepper>(*robot, std::move(trajectory),
                                                        controller_settings(controller), s);
           }),
           "robot"_a, "trajectory"_a, "controller"_a, "constraints"_a, "control_rate"_a,
           "duration"_a, "rtol"_a = 1e-8, "atol"_a = 1e-10, "atol_velocity"_a = 0.0,
           "max_steps"_a = 500000)
      .def(
          "reset",
          [](ClosedLoopStepper& s, const Eigen::VectorXd& x0, double payload,
             double model_payload) { s.reset(x0, payload, model_payload); },
          "x0"_a, "payload"_a, "model_payload"_a,
          "Starts an episode at t = 0 in x0 (2n; empty: the desired state).")
      .def(
          "step",
          [](ClosedLoopStepper& s, const Eigen::Ref<const Eigen::VectorXd>& input, bool residual) {
            const StepOutcome* out = nullptr;
            {
              py::gil_scoped_release release;
              out = &s.step(input, residual);
            }
            const ConstraintSample& c = out->sample;
            return py::make_tuple(out->broken ? py::cast(to_string(*out->broken)) : py::none(),
                                  out->limit, s.state(), s.desired_state(), s.applied_torques(),
                                  s.controller_torques(), c.position_error, c.torque_margin,
                                  c.tension, c.cable_distance);
          },
          "input"_a, "residual"_a,
          "One control period with the residual (residual=True) or the torques (m). Returns "
          "(broken constraint or None, its limit, x_k+1, [X_d; X_d'](t_k+1), applied tau_k, "
          "the controller's torque, and the sample's position error, smallest torque margin, "
          "smallest tension and cable clearance).")
      .def_property_readonly("state", &ClosedLoopStepper::state)
      .def_property_readonly("desired_state", &ClosedLoopStepper::desired_state)
      .def_property_readonly("time", &ClosedLoopStepper::time)
      .def_property_readonly("num_steps", &ClosedLoopStepper::num_steps)
      .def_property_readonly("steps_taken", &ClosedLoopStepper::steps_taken)
      .def_property_readonly("period", &ClosedLoopStepper::period)
      .def_property_readonly("limits", &ClosedLoopStepper::limits)
      .def_property_readonly("reports", [](const ClosedLoopStepper& s) {
        const ConstraintReports& r = s.reports();
        std::vector<ConstraintReport> out(r.begin(), r.end());
        for (ConstraintReport& report : out) report.margin.conservativeResize(s.steps_taken());
        return out;
      });
}

}  // namespace cablerobot::bindings
