// Declarations shared by the binding translation units: one bind_<area> per layer.
#pragma once

#include <pybind11/pybind11.h>

#include "cablerobot/simulation/interrupt.hpp"

namespace cablerobot {
struct ControllerSettings;
}

namespace cablerobot::bindings {

void bind_model(pybind11::module_& m);
void bind_solvers(pybind11::module_& m);
void bind_simulation(pybind11::module_& m);
void bind_toolkit(pybind11::module_& m);
void bind_capacity(pybind11::module_& m);
void bind_stepper(pybind11::module_& m);

/// The controller's settings from cablerobot.Controller.core_settings (bindings/simulation.cpp).
ControllerSettings controller_settings(const pybind11::dict& d);
void bind_elastic(pybind11::module_& m);
void bind_elastic_plant(pybind11::module_& m);

/// Ctrl-C: an InterruptCheck that runs Python's signal handlers (bindings/simulation.cpp).
InterruptCheck python_signals();
void bind_scenario(pybind11::module_& m);
void bind_sag(pybind11::module_& m);

}  // namespace cablerobot::bindings
