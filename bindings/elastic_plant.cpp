// Bindings of the elastic-cable plant's closed loop (cpp/include/cablerobot/simulation/
// elastic_plant.hpp; the Python facade is cablerobot.elastic.simulate_elastic).
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include <memory>
#include <stdexcept>

#include "bindings.hpp"
#include "cablerobot/control/controller.hpp"
#include "cablerobot/simulation/elastic_plant.hpp"
#include "cablerobot/trajectory/trajectory.hpp"
#include "value_class.hpp"

namespace py = pybind11;
using namespace pybind11::literals;

namespace cablerobot::bindings {

void bind_elastic_plant(py::module_& m) {
  py::enum_<ElasticMeasurement>(
      m, "ElasticMeasurement", "What the elastic plant's controller sees (C++ ElasticMeasurement).")
      .value("state", ElasticMeasurement::state)
      .value("encoders", ElasticMeasurement::encoders);
  bind_value<CableEvent>(
      m, "CableEvent", "A cable going slack or re-tensioning (C++ CableEvent).",
      std::make_tuple(field("time", &CableEvent::time, "[s]"),
                      field("cable", &CableEvent::cable, "the cable's index"),
                      field("slack", &CableEvent::slack, "True: went slack; False: re-tensioned")));
  bind_value<ElasticSettings>(
      m, "ElasticSettings",
      "Settings of an elastic-plant run (C++ ElasticSettings; cablerobot.elastic."
      "simulate_elastic's keyword arguments).",
      std::make_tuple(
          field("duration", &ElasticSettings::duration, "[s]; <= 0: the trajectory's"),
          field("output_dt", &ElasticSettings::output_dt, "sample interval [s]"),
          field("payload", &ElasticSettings::payload, "the plant's payload [kg]"),
          field("rtol", &ElasticSettings::rtol, "CVODE's relative tolerance"),
          field("atol", &ElasticSettings::atol, "absolute tolerance of X and beta"),
          field("atol_velocity", &ElasticSettings::atol_velocity,
                "absolute tolerance of X' and beta'"),
          field("axial_stiffness", &ElasticSettings::axial_stiffness,
                "the plant's EA per cable [N]; empty: the robot file's"),
          field("axial_damping", &ElasticSettings::axial_damping,
                "the plant's CA per cable [N s]; empty: the robot file's"),
          field("max_steps", &ElasticSettings::max_steps, "CVODE steps between two stops"),
          field("gain_rate", &ElasticSettings::gain_rate, "gain updates per second [Hz]"),
          field("measurement", &ElasticSettings::measurement, "state or encoders"),
          field("stretch_compensation", &ElasticSettings::stretch_compensation,
                "encoders: add the expected stretch T / k to the wound lengths"),
          field("model_axial_stiffness", &ElasticSettings::model_axial_stiffness,
                "the EA the controller's model assumes [N]; empty: the plant's"),
          field("measurement_noise_angle", &ElasticSettings::measurement_noise_angle,
                "encoders: noise on the motor angles [rad]"),
          field("measurement_noise_rate", &ElasticSettings::measurement_noise_rate,
                "encoders: noise on the motor rates [rad/s]"),
          field("noise_seed", &ElasticSettings::noise_seed, "seed of the run's noise")));
  bind_value<ElasticResult>(
      m, "ElasticResult", "What an elastic-plant run records (C++ ElasticResult).",
      std::make_tuple(
          field("t", &ElasticResult::t, "(N) [s]"), field("X", &ElasticResult::X, "(N x n)"),
          field("Xd", &ElasticResult::Xd, "(N x n)"),
          field("beta", &ElasticResult::beta, "(N x m) motor angles [rad]"),
          field("beta_dot", &ElasticResult::beta_dot, "(N x m) motor speeds [rad/s]"),
          field("tensions", &ElasticResult::tensions, "(N x m) [N]; exactly 0 while slack"),
          field("stretch", &ElasticResult::stretch, "(N x m) e = l - l0 [m]"),
          field("torques", &ElasticResult::torques, "(N x m) [N m]"),
          field("X_desired", &ElasticResult::X_desired, "(N x n) the trajectory"),
          field("x_measured", &ElasticResult::x_measured, "(N x 2n) the state the controller saw"),
          field("unstretched_reference", &ElasticResult::unstretched_reference,
                "(m) l0 at beta = 0 [m]"),
          field("events", &ElasticResult::events, "slack / re-tension events in time order"),
          field("integrator", &ElasticResult::integrator, "CVODE's counters"),
          field("root_evaluations", &ElasticResult::root_evaluations,
                "evaluations of the root functions")));
  m.def(
      "_simulate_elastic",
      [](const Robot& plant, const Robot* model, std::shared_ptr<Trajectory> trajectory,
         const py::dict& controller, ElasticSettings settings) {
        if (!trajectory) throw std::invalid_argument("simulate_elastic fails: trajectory is None");
        const ControllerSettings c = controller_settings(controller);
        settings.interrupt = python_signals();
        try {
          py::gil_scoped_release release;
          auto law = make_controller(model != nullptr ? *model : plant, c);
          return simulate_elastic(plant, *trajectory, *law, settings);
        } catch (const Interrupted&) {
          if (PyErr_Occurred()) throw py::error_already_set();
          PyErr_SetNone(PyExc_KeyboardInterrupt);
          throw py::error_already_set();
        }
      },
      "plant"_a, "model"_a, "trajectory"_a, "controller"_a, "settings"_a,
      "Runs a controller (built on `model`, or the plant when None) on the elastic plant (the "
      "GIL is released while it runs; Ctrl-C raises KeyboardInterrupt).");
}

}  // namespace cablerobot::bindings
