// Bindings of the model layer: cablerobot._core.Robot, load_robot, robot files.
//
// The Python facade (python/cablerobot/model.py) validates shapes and documents the API;
// these bindings stay thin. C++ std::invalid_argument becomes ValueError, RobotFileError
// becomes cablerobot._core.RobotFileError (a ValueError subclass), std::runtime_error
// becomes RuntimeError.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include <memory>
#include <string>

#include "bindings.hpp"
#include "cablerobot/model/robot.hpp"
#include "cablerobot/model/robot_file.hpp"
#include "value_class.hpp"

namespace py = pybind11;
using namespace pybind11::literals;

namespace cablerobot::bindings {
namespace {

std::shared_ptr<Robot> robot_from_toml(const std::string& text, const std::string& source) {
  return std::make_shared<Robot>(parse_robot_toml(text, source));
}

}  // namespace

void bind_model(py::module_& m) {
  bind_value<Motor>(m, "Motor",
                    "One motor-driven winch (C++ Motor): j beta'' + c beta' = tau - r T.",
                    std::make_tuple(field("drum_radius", &Motor::drum_radius, "r [m]"),
                                    field("rotor_inertia", &Motor::rotor_inertia, "j [kg m^2]"),
                                    field("damping", &Motor::damping, "c [N m s/rad]"),
                                    field("stall_torque", &Motor::stall_torque, "tau_s [N m]"),
                                    field("free_speed", &Motor::free_speed, "omega_0 [rad/s]")))
      .def("torque_limit", &Motor::torque_limit, "speed"_a,
           "The torque-speed envelope tau_s (1 - |speed| / omega_0) [N m].");
  bind_value<Limits>(
      m, "Limits", "Limits of the robot file (C++ Limits; the defaults of every ConstraintSet).",
      std::make_tuple(field("min_tension", &Limits::min_tension, "T_min [N]"),
                      field("min_cable_distance", &Limits::min_cable_distance, "d_min [m]"),
                      field("max_tracking_error", &Limits::max_tracking_error, "e_w [m]")));
  bind_value<ModelEvaluation>(
      m, "ModelEvaluation", "The model evaluated at (X, X', payload) (C++ ModelEvaluation).",
      std::make_tuple(field("lengths", &ModelEvaluation::lengths, "(m) cable lengths l [m]"),
                      field("L", &ModelEvaluation::L, "(m x n) dl/dX"),
                      field("Ldot", &ModelEvaluation::Ldot, "(m x n) d/dt dl/dX"),
                      field("M", &ModelEvaluation::M, "(n x n) rigid-body mass matrix"),
                      field("h", &ModelEvaluation::h, "(n) Coriolis/centrifugal term"),
                      field("D", &ModelEvaluation::D, "(n) gravity term"),
                      field("Mt", &ModelEvaluation::Mt, "(n x n) motor-augmented mass matrix"),
                      field("Nt", &ModelEvaluation::Nt, "(n x n) motor term"),
                      field("coriolis", &ModelEvaluation::coriolis, "(n x n) C with h = C X'")));
  py::enum_<TensionMethod>(m, "TensionMethod", "How tensions are distributed (C++ TensionMethod).")
      .value("nearest", TensionMethod::nearest)
      .value("closed_form", TensionMethod::closed_form)
      .value("qp", TensionMethod::qp);
  bind_value<TensionStatus>(
      m, "TensionStatus",
      "Whether a tension distribution respects the bounds; if not, the cable and the bound.",
      std::make_tuple(
          field("feasible", &TensionStatus::feasible, "every tension within its bounds"),
          field("method", &TensionStatus::method, "the distribution method"),
          field("cable", &TensionStatus::cable, "the cable of the broken bound; -1 if none"),
          field("upper", &TensionStatus::upper, "the broken bound is T_max (else T_min)"),
          field("bound", &TensionStatus::bound, "the broken bound [N]"),
          field("value", &TensionStatus::value,
                "the tension the returned distribution gives that cable [N]"),
          field("proven", &TensionStatus::proven,
                "no distribution within the bounds exists (not only this method failed)")))
      .def("describe", &TensionStatus::describe, "cable_names"_a = std::vector<std::string>{},
           "'feasible' or which cable would need which tension beyond which bound.");
  bind_value<InverseDynamicsResult>(
      m, "InverseDynamicsResult",
      "Motor torques, cable tensions and their status of Robot.inverse_dynamics (iterable in "
      "this order).",
      std::make_tuple(
          field("torques", &InverseDynamicsResult::torques, "(m) motor torques [N m]"),
          field("tensions", &InverseDynamicsResult::tensions, "(m) cable tensions [N]"),
          field("status", &InverseDynamicsResult::status,
                "whether the tensions respect the bounds; if not, which bound they break")));
  py::register_exception<RobotFileError>(m, "RobotFileError", PyExc_ValueError);
  py::register_exception<PulleyPoseError>(m, "PulleyPoseError", PyExc_RuntimeError);

  py::class_<Robot, std::shared_ptr<Robot>>(m, "Robot",
                                            "A validated cable robot (C++ core; see "
                                            "cablerobot.Robot for the documented API).")
      .def_static("from_toml", &robot_from_toml, "text"_a, "source"_a = "<string>")
      .def_property_readonly("name", [](const Robot& r) { return r.description().name; })
      .def_property_readonly("source", [](const Robot& r) { return r.description().source; })
      .def_property_readonly("description_text",
                             [](const Robot& r) { return r.description().description; })
      .def_property_readonly("toml", [](const Robot& r) { return r.description().toml; })
      .def_property_readonly("num_bodies", &Robot::num_bodies)
      .def_property_readonly("num_coordinates", &Robot::num_coordinates)
      .def_property_readonly("num_cables", &Robot::num_cables)
      .def_property_readonly("home", &Robot::home)
      .def_property_readonly("gravity", [](const Robot& r) { return r.description().gravity; })
      .def_property_readonly("body_names",
                             [](const Robot& r) {
                               py::list names;
                               for (const auto& b : r.description().bodies) names.append(b.name);
                               return names;
                             })
      .def_property_readonly("body_masses",
                             [](const Robot& r) {
                               py::list masses;
                               for (const auto& b : r.description().bodies) masses.append(b.mass);
                               return masses;
                             })
      .def_property_readonly("body_inertias",
                             [](const Robot& r) {
                               py::list inertias;
                               for (const auto& b : r.description().bodies) {
                                 inertias.append(Eigen::Matrix3d(b.inertia));
                               }
                               return inertias;
                             })
      .def_property_readonly("cable_names",
                             [](const Robot& r) {
                               py::list names;
                               for (const auto& c : r.description().cables) names.append(c.name);
                               return names;
                             })
      .def_property_readonly("cable_routes",
                             [](const Robot& r) {
                               py::list routes;
                               for (const auto& c : r.description().cables) {
                                 py::list route;
                                 for (const auto& w : c.route) route.append(w.label);
                                 routes.append(route);
                               }
                               return routes;
                             })
      .def_property_readonly("cable_route_bodies",
                             [](const Robot& r) {
                               py::list routes;
                               for (const auto& c : r.description().cables) {
                                 py::list route;
                                 for (const auto& w : c.route) route.append(w.body);
                                 routes.append(route);
                               }
                               return routes;
                             })
      .def_property_readonly(
          "cable_pulleys",
          [](const Robot& r) {
            py::list pulleys;
            for (const auto& c : r.description().cables) {
              if (!c.pulley) {
                pulleys.append(py::none());
                continue;
              }
              pulleys.append(py::dict("radius"_a = c.pulley->radius,
                                      "axis"_a = Eigen::Vector3d(c.pulley->axis)));
            }
            return pulleys;
          })
      .def_property_readonly(
          "cable_route_pulleys",
          [](const Robot& r) {
            py::list all;
            for (const auto& c : r.description().cables) {
              py::list mine;
              for (const auto& rp : c.route_pulleys) {
                mine.append(py::dict("waypoint"_a = rp.waypoint, "radius"_a = rp.radius));
              }
              all.append(mine);
            }
            return all;
          })
      .def_property_readonly("motors",
                             [](const Robot& r) {
                               py::list motors;
                               for (const auto& c : r.description().cables) {
                                 motors.append(py::cast(c.motor));
                               }
                               return motors;
                             })
      .def_property_readonly("limits", [](const Robot& r) { return r.description().limits; })
      .def_property_readonly("payload_body",
                             [](const Robot& r) { return r.description().payload.body; })
      .def_property_readonly(
          "payload_inertia_per_kg",
          [](const Robot& r) { return Eigen::Matrix3d(r.description().payload.inertia_per_kg); })
      .def_property_readonly("end_effector",
                             [](const Robot& r) { return r.description().end_effector; })
      .def("cable_lengths", &Robot::cable_lengths, "X"_a)
      .def("cable_jacobian", &Robot::cable_jacobian, "X"_a)
      .def("cable_jacobian_rate", &Robot::cable_jacobian_rate, "X"_a, "Xd"_a)
      .def("cable_points", &Robot::cable_points, "X"_a)
      .def("free_segments", &Robot::free_segments, "X"_a)
      .def(
          "pulley_states",
          [](const Robot& r, const Eigen::VectorXd& X, const Eigen::VectorXd& Xd) {
            py::list out;
            for (const PulleyState& st : r.pulley_states(X, Xd)) {
              out.append(py::dict(
                  "cable"_a = st.cable, "waypoint"_a = st.waypoint, "radius"_a = st.radius,
                  "swivel"_a = st.swivel, "swivel_rate"_a = st.swivel_rate, "wrap"_a = st.wrap,
                  "wrap_rate"_a = st.wrap_rate, "in_point"_a = Eigen::Vector3d(st.in_point),
                  "out_point"_a = Eigen::Vector3d(st.out_point),
                  "centre"_a = Eigen::Vector3d(st.centre)));
            }
            return out;
          },
          "X"_a, "Xd"_a)
      .def("motor_speeds",
           py::overload_cast<const RefVec&, const RefVec&>(&Robot::motor_speeds, py::const_), "X"_a,
           "Xd"_a)
      .def("torque_limits", py::overload_cast<const RefVec&>(&Robot::torque_limits, py::const_),
           "speeds"_a)
      .def("mass_matrix", &Robot::mass_matrix, "X"_a, "payload"_a = 0.0)
      .def("forward_dynamics",
           py::overload_cast<const RefVec&, const RefVec&, const RefVec&, double>(
               &Robot::forward_dynamics, py::const_),
           "X"_a, "Xd"_a, "tau"_a, "payload"_a = 0.0)
      .def("forward_dynamics_tensions",
           py::overload_cast<const RefVec&, const RefVec&, const RefVec&, double>(
               &Robot::forward_dynamics_tensions, py::const_),
           "X"_a, "Xd"_a, "T"_a, "payload"_a = 0.0)
      .def(
          "inverse_dynamics",
          [](const Robot& r, const RefVec& X, const RefVec& Xd, const RefVec& Xdd, double payload) {
            return r.inverse_dynamics(X, Xd, Xdd, payload);
          },
          "X"_a, "Xd"_a, "Xdd"_a, "payload"_a = 0.0)
      .def("static_tensions",
           py::overload_cast<const RefVec&, double>(&Robot::static_tensions, py::const_), "X"_a,
           "payload"_a = 0.0)
      .def("tensions_from_torques",
           py::overload_cast<const RefVec&, const RefVec&, const RefVec&, const RefVec&>(
               &Robot::tensions_from_torques, py::const_),
           "X"_a, "Xd"_a, "Xdd"_a, "tau"_a)
      .def("wrench_condition_number", &Robot::wrench_condition_number, "X"_a)
      .def(
          "evaluate",
          [](const Robot& r, const RefVec& X, const RefVec& Xd, double payload) {
            ModelEvaluation ev = r.make_workspace();
            r.evaluate(X, Xd, payload, ev);
            return ev;
          },
          "X"_a, "Xd"_a, "payload"_a = 0.0)
      .def(py::pickle(
          [](const Robot& r) {
            if (r.description().toml.empty()) {
              throw std::invalid_argument(
                  "pickling fails: the robot was not made from a robot file (no TOML text)");
            }
            return py::make_tuple(r.description().toml, r.description().source);
          },
          [](const py::tuple& state) {
            if (state.size() != 2) throw std::invalid_argument("Robot: bad pickle state");
            return robot_from_toml(state[0].cast<std::string>(), state[1].cast<std::string>());
          }));

  m.def(
      "load_robot",
      [](const std::string& name_or_path) {
        return std::make_shared<Robot>(load_robot(name_or_path));
      },
      "name_or_path"_a);
  m.def("builtin_robot_names", &builtin_robot_names);
  m.def("builtin_robot_toml", &builtin_robot_toml, "name"_a);
}

}  // namespace cablerobot::bindings
