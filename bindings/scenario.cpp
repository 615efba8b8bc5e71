// The scenario of one run (C++ Scenario, simulation/scenario.hpp) as one typed, picklable
// value, parsed from TOML by C++ alone: the controller settings, the trajectory spec, the
// payloads (simulation.payload, controller.model_payload), the plant options and the rest of
// SimulationSettings. Each value class from one field list (value_class.hpp).
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <memory>
#include <string>
#include <vector>

#include "bindings.hpp"
#include "cablerobot/control/controller.hpp"
#include "cablerobot/simulation/scenario.hpp"
#include "value_class.hpp"

namespace py = pybind11;
using namespace py::literals;

namespace cablerobot::bindings {

void bind_scenario(py::module_& m) {
  py::enum_<ControllerType>(m, "ControllerType", "The controller kinds (controller.hpp).")
      .value("sdre", ControllerType::kSdre)
      .value("lqr", ControllerType::kLqr)
      .value("open_loop", ControllerType::kOpenLoop)
      .value("computed_torque", ControllerType::kComputedTorque);
  py::enum_<AntiWindup>(m, "AntiWindup", "Integral action's anti-windup (controller.hpp).")
      .value("conditional", AntiWindup::kConditional)
      .value("none", AntiWindup::kNone);
  py::enum_<MiddleMotion>(m, "MiddleMotion", "The middle platform on the paper's path.")
      .value("fixed", MiddleMotion::kFixed)
      .value("follow", MiddleMotion::kFollow)
      .value("samples", MiddleMotion::kUser);
  py::enum_<SplineBoundary>(m, "SplineBoundary", "End conditions of a sampled trajectory.")
      .value("natural", SplineBoundary::kNatural)
      .value("clamped", SplineBoundary::kClamped);
  py::enum_<TrajectorySpec::Type>(m, "TrajectoryType", "The trajectory of a scenario.")
      .value("paper_path", TrajectorySpec::Type::kPaperPath)
      .value("samples", TrajectorySpec::Type::kSamples);

  bind_value<IntegralActionSettings>(
      m, "IntegralActionSettings", "Integral action of an SDRE/LQR (C++ IntegralActionSettings).",
      std::make_tuple(
          field("enabled", &IntegralActionSettings::enabled, "on or off"),
          field("coordinates", &IntegralActionSettings::coordinates,
                "'<body>.<x|y|z|psi|theta|phi>'; empty: the end-effector's x, y, z"),
          field("weights", &IntegralActionSettings::weights, "per integral state; empty: default"),
          field("anti_windup", &IntegralActionSettings::anti_windup, "conditional or none")),
      true);
  bind_value<PayloadEstimatorSettings>(
      m, "PayloadEstimatorSettings", "Online payload estimate (C++ PayloadEstimatorSettings).",
      std::make_tuple(field("enabled", &PayloadEstimatorSettings::enabled, "on or off"),
                      field("forgetting_time", &PayloadEstimatorSettings::forgetting_time, "[s]"),
                      field("prior_weight", &PayloadEstimatorSettings::prior_weight,
                            "information of the initial estimate")),
      true);
  bind_value<ControllerSettings>(
      m, "ControllerSettings",
      "Everything that defines a controller (C++ ControllerSettings); empty matrices: defaults.",
      std::make_tuple(
          field("type", &ControllerSettings::type, "sdre, lqr, open_loop or computed_torque"),
          field("model_payload", &ControllerSettings::model_payload,
                "the payload the controller's model assumes [kg]"),
          field("Q", &ControllerSettings::Q, "SDRE/LQR state weight (2n x 2n)"),
          field("R", &ControllerSettings::R, "SDRE/LQR input weight (m x m)"),
          field("kp", &ControllerSettings::kp, "computed torque: diagonal of Kp (n) [1/s^2]"),
          field("kd", &ControllerSettings::kd, "computed torque: diagonal of Kd (n) [1/s]"),
          field("gravity_factor_min_height", &ControllerSettings::gravity_factor_min_height,
                "SDRE: G_ii left out where |X_i| is below this [m]"),
          field("integral", &ControllerSettings::integral, "integral action (SDRE/LQR)"),
          field("estimator", &ControllerSettings::estimator, "payload estimate (SDRE/LQR)")),
      true);
  bind_value<PaperPathSettings>(
      m, "PaperPathSettings",
      "The paper's path (C++ PaperPathSettings; a user middle motion is named by the spec's "
      "middle_file).",
      std::make_tuple(
          field("rotation", &PaperPathSettings::rotation, "add psi_C = 0.03 sin(pi t / 2)"),
          field("middle", &PaperPathSettings::middle, "fixed, follow or samples"),
          field("middle_offset", &PaperPathSettings::middle_offset, "[m]"),
          field("middle_scale", &PaperPathSettings::middle_scale, "follow: the scale"),
          field("duration", &PaperPathSettings::duration, "[s]"),
          field("radius", &PaperPathSettings::radius, "[m]"),
          field("center", &PaperPathSettings::center, "[m]"),
          field("uniform", &PaperPathSettings::uniform, "the circle at constant speed")),
      true);
  bind_value<TrajectorySpec>(
      m, "TrajectorySpec", "The trajectory of a scenario (C++ TrajectorySpec).",
      std::make_tuple(field("type", &TrajectorySpec::type, "paper_path or samples"),
                      field("paper", &TrajectorySpec::paper, "paper_path: its settings"),
                      field("middle_file", &TrajectorySpec::middle_file,
                            "paper_path with middle = samples: CSV of B's 6 coordinates"),
                      field("file", &TrajectorySpec::file, "samples: CSV 't, X_1..X_n'"),
                      field("boundary", &TrajectorySpec::boundary, "natural or clamped")),
      true);
  bind_value<Scenario>(
      m, "Scenario",
      "Everything a scenario file says (C++ Scenario): one run's controller, trajectory, "
      "payloads and settings. cablerobot.read_scenario / parse_scenario make it.",
      std::make_tuple(
          field("source", &Scenario::source, "the file it came from"),
          field("controller", &Scenario::controller, "ControllerSettings"),
          field("trajectory", &Scenario::trajectory, "TrajectorySpec"),
          field("simulation", &Scenario::simulation, "SimulationSettings (payload: the plant's)"),
          field("model_payload_given", &Scenario::model_payload_given,
                "the file gave [payload].model"),
          field("output", &Scenario::output, "CSV output path ('' = none)")),
      true);

  m.def(
      "parse_scenario",
      [](const std::string& text, const std::string& source, const std::string& base_directory,
         const Robot& robot, const std::vector<std::string>& other_keys) {
        return parse_scenario_toml(text, source, base_directory, robot, other_keys);
      },
      "text"_a, "source"_a, "base_directory"_a, "robot"_a,
      "other_keys"_a = std::vector<std::string>{},
      "A Scenario from TOML text (C++ parse_scenario_toml); ValueError '<source>:<line>: "
      "<field>: expected ..., got ...'. other_keys: top-level keys left to the caller.");
  m.def("read_scenario", &read_scenario_file, "path"_a, "robot"_a,
        "A Scenario from a scenario file (relative names against its directory).");
  m.def(
      "scenario_trajectory",
      [](const Robot& robot, const TrajectorySpec& spec) {
        return std::const_pointer_cast<Trajectory>(make_trajectory(robot, spec));
      },
      "robot"_a, "spec"_a, "The desired trajectory of a TrajectorySpec (reads its CSV files).");
}

}  // namespace cablerobot::bindings
