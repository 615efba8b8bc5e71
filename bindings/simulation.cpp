// Bindings of the simulation and control layers (the Python facade is
// python/cablerobot/simulation.py, trajectories.py, controllers.py).
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <memory>
#include <string>

#include "bindings.hpp"
#include "cablerobot/control/controller.hpp"
#include "cablerobot/control/sdre.hpp"
#include "cablerobot/simulation/monitors.hpp"
#include "cablerobot/simulation/simulator.hpp"
#include "cablerobot/simulation/trajectory.hpp"

namespace py = pybind11;
using namespace py::literals;

namespace cablerobot::bindings {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

template <typename T>
T get(const py::dict& d, const char* key) {
  if (!d.contains(key))
    throw std::invalid_argument(std::string("simulate fails: missing setting '") + key + "'");
  return d[key].cast<T>();
}

ControllerSettings controller_settings(const py::dict& d) {
  ControllerSettings s;
  s.type = parse_controller_type(get<std::string>(d, "type"));
  s.model_payload = get<double>(d, "model_payload");
  if (d.contains("Q")) s.Q = d["Q"].cast<MatrixXd>();
  if (d.contains("R")) s.R = d["R"].cast<MatrixXd>();
  if (d.contains("kp")) s.kp = d["kp"].cast<VectorXd>();
  if (d.contains("kd")) s.kd = d["kd"].cast<VectorXd>();
  if (d.contains("gravity_factor_min_height"))
    s.gravity_factor_min_height = d["gravity_factor_min_height"].cast<double>();
  return s;
}

SimulationSettings simulation_settings(const py::dict& d) {
  SimulationSettings s;
  s.payload = get<double>(d, "payload");
  s.duration = get<double>(d, "duration");
  s.timing = parse_timing_mode(get<std::string>(d, "timing"));
  s.gain_rate = get<double>(d, "gain_rate");
  s.control_rate = get<double>(d, "control_rate");
  s.output_dt = get<double>(d, "output_dt");
  s.rtol = get<double>(d, "rtol");
  s.atol = get<double>(d, "atol");
  s.atol_velocity = get<double>(d, "atol_velocity");
  s.stop_on_violation = get<bool>(d, "stop_on_violation");
  s.restart_at_gain_update = get<bool>(d, "restart_at_gain_update");
  s.initial_state = get<VectorXd>(d, "initial_state");
  s.max_steps = get<long>(d, "max_steps");
  return s;
}

py::dict worst(const WorstSample& w) {
  return py::dict("value"_a = w.value, "time"_a = w.time, "index"_a = w.index,
                  "index2"_a = w.index2);
}

py::dict timing(const TimingStatistics& s) {
  return py::dict("count"_a = s.count, "median"_a = s.median_us, "p99"_a = s.p99_us,
                  "max"_a = s.max_us, "mean"_a = s.mean_us);
}

py::dict result_dict(const Robot& robot, const SimulationResult& r) {
  py::dict out;
  out["t"] = r.t;
  out["X"] = r.X;
  out["Xd"] = r.Xd;
  out["X_desired"] = r.X_desired;
  out["torques"] = r.torques;
  out["tensions"] = r.tensions;
  out["motor_speeds"] = r.motor_speeds;
  out["torque_margin"] = r.torque_margin;
  out["min_tension"] = r.min_tension;
  out["min_tension_cable"] = r.min_tension_cable;
  out["min_cable_distance"] = r.min_cable_distance;
  out["cable_pair"] = r.cable_pair;
  out["position_error"] = r.position_error;
  out["stopped_early"] = r.stopped_early;
  if (r.has_violation) {
    out["violation"] =
        py::dict("limit"_a = r.violation.limit, "time"_a = r.violation.time,
                 "value"_a = r.violation.value, "limit_value"_a = r.violation.limit_value,
                 "index"_a = r.violation.index, "index2"_a = r.violation.index2);
  } else {
    out["violation"] = py::none();
  }
  out["summary"] = py::dict("max_position_error"_a = worst(r.max_position_error),
                            "min_torque_margin"_a = worst(r.min_torque_margin),
                            "min_tension"_a = worst(r.min_tension_worst),
                            "min_cable_distance"_a = worst(r.min_cable_distance_worst),
                            "max_abs_torque"_a = worst(r.max_abs_torque));
  out["gain_update_time_us"] = timing(r.gain_update_time);
  out["feedback_time_us"] = timing(r.feedback_time);
  out["controller_diagnostics"] =
      py::dict("gain_updates"_a = r.controller.gain_updates,
               "care_fallbacks"_a = r.controller.care_fallbacks,
               "care_iterations"_a = r.controller.care_iterations,
               "max_care_residual"_a = r.controller.max_care_residual,
               "gravity_terms_dropped"_a = r.controller.gravity_terms_dropped);
  const CvodeStatistics& s = r.integrator;
  out["integrator"] =
      py::dict("steps"_a = s.steps, "rhs_evaluations"_a = s.rhs_evaluations,
               "jacobian_rhs_evaluations"_a = s.jacobian_rhs_evaluations,
               "jacobian_evaluations"_a = s.jacobian_evaluations,
               "linear_solver_setups"_a = s.linear_solver_setups,
               "nonlinear_iterations"_a = s.nonlinear_iterations,
               "nonlinear_convergence_failures"_a = s.nonlinear_convergence_failures,
               "error_test_failures"_a = s.error_test_failures, "restarts"_a = s.reinitialisations);
  out["max_spectral_radius"] = r.max_spectral_radius;
  out["wall_time_s"] = r.wall_time_s;
  out["columns"] = sample_column_names(robot);
  return out;
}

// Trajectories are immutable; pybind11 holds them as shared_ptr<Trajectory>.
std::shared_ptr<Trajectory> mutable_ptr(const TrajectoryPtr& p) {
  return std::const_pointer_cast<Trajectory>(p);
}

}  // namespace

void bind_simulation(py::module_& m) {
  py::register_exception<SimulationError>(m, "SimulationError", PyExc_RuntimeError);

  py::class_<Trajectory, std::shared_ptr<Trajectory>>(
      m, "Trajectory", "A desired motion X_d(t) (C++ core; see cablerobot.trajectories).")
      .def_property_readonly("num_coordinates", &Trajectory::num_coordinates)
      .def_property_readonly("duration", &Trajectory::duration)
      .def("breakpoints", &Trajectory::breakpoints)
      .def(
          "evaluate",
          [](const Trajectory& trajectory, const VectorXd& times) {
            const int n = trajectory.num_coordinates();
            MatrixXd X(times.size(), n), Xd(times.size(), n), Xdd(times.size(), n);
            VectorXd x(n), xd(n), xdd(n);
            for (Eigen::Index k = 0; k < times.size(); ++k) {
              trajectory.evaluate(times(k), x, xd, xdd);
              X.row(k) = x.transpose();
              Xd.row(k) = xd.transpose();
              Xdd.row(k) = xdd.transpose();
            }
            return py::make_tuple(X, Xd, Xdd);
          },
          "t"_a, "(X, X', X'') at the times t: three (len(t), n) arrays.");

  m.def(
      "_sampled_trajectory",
      [](const VectorXd& t, const MatrixXd& X, const std::string& boundary) {
        return std::static_pointer_cast<Trajectory>(
            std::make_shared<SplineTrajectory>(t, X, parse_spline_boundary(boundary)));
      },
      "t"_a, "X"_a, "boundary"_a = "natural");

  m.def(
      "_paper_path",
      [](const Robot& robot, bool rotation, const std::string& middle,
         const Eigen::Vector3d& middle_offset, double middle_scale, double duration, double radius,
         const Eigen::Vector3d& center, std::shared_ptr<Trajectory> middle_trajectory) {
        PaperPathSettings s;
        s.rotation = rotation;
        s.middle = parse_middle_motion(middle);
        s.middle_offset = middle_offset;
        s.middle_scale = middle_scale;
        s.duration = duration;
        s.radius = radius;
        s.center = center;
        s.middle_trajectory = middle_trajectory;
        return mutable_ptr(make_paper_path(robot, s));
      },
      "robot"_a, "rotation"_a, "middle"_a, "middle_offset"_a, "middle_scale"_a, "duration"_a,
      "radius"_a, "center"_a, "middle_trajectory"_a = nullptr);

  // The interference monitor's segment pairs, for reports and figures (cablerobot.viz).
  py::class_<CableContact>(m, "CableContact",
                           "A pair of cable segments that share no waypoint, with their distance "
                           "[m] and closest points (the pairs the run's interference monitor "
                           "compares).")
      .def_readonly("distance", &CableContact::distance)
      .def_readonly("cable_a", &CableContact::cable_a)
      .def_readonly("cable_b", &CableContact::cable_b)
      .def_readonly("segment_a", &CableContact::segment_a)
      .def_readonly("segment_b", &CableContact::segment_b)
      .def_readonly("point_a", &CableContact::point_a)
      .def_readonly("point_b", &CableContact::point_b)
      .def("__repr__", [](const CableContact& c) {
        return "CableContact(cables " + std::to_string(c.cable_a) + "/" +
               std::to_string(c.segment_a) + " and " + std::to_string(c.cable_b) + "/" +
               std::to_string(c.segment_b) + ", distance " + std::to_string(c.distance) + " m)";
      });
  m.def(
      "cable_contacts",
      [](const Robot& robot, const VectorXd& X, double max_distance) {
        if (X.size() != robot.num_coordinates())
          throw std::invalid_argument("cable_contacts fails: X has " + std::to_string(X.size()) +
                                      " entries, expected " +
                                      std::to_string(robot.num_coordinates()));
        const CableInterference interference(robot.description());
        std::vector<Eigen::Vector3d> points(interference.num_points());
        waypoint_positions(robot.description(), X, points);
        return interference.contacts(points, max_distance);
      },
      "robot"_a, "X"_a, "max_distance"_a,
      "Every segment pair closer than max_distance [m] at X, nearest first.");

  m.def(
      "_simulate",
      [](const Robot& robot, std::shared_ptr<Trajectory> trajectory, const py::dict& controller,
         const py::dict& settings) {
        if (!trajectory) throw std::invalid_argument("simulate fails: trajectory is None");
        const ControllerSettings c = controller_settings(controller);
        const SimulationSettings s = simulation_settings(settings);
        SimulationResult result;
        {
          py::gil_scoped_release release;
          result = simulate(robot, *trajectory, c, s);
        }
        return result_dict(robot, result);
      },
      "robot"_a, "trajectory"_a, "controller"_a, "settings"_a,
      "Runs one closed loop (the GIL is released while it runs).");

  m.def(
      "_simulate_with_model",
      [](const Robot& plant, const Robot& model, std::shared_ptr<Trajectory> trajectory,
         const py::dict& controller, const py::dict& settings) {
        if (!trajectory) throw std::invalid_argument("simulate fails: trajectory is None");
        const ControllerSettings c = controller_settings(controller);
        const SimulationSettings s = simulation_settings(settings);
        SimulationResult result;
        {
          py::gil_scoped_release release;
          result = simulate(plant, model, *trajectory, c, s);
        }
        return result_dict(plant, result);
      },
      "plant"_a, "model"_a, "trajectory"_a, "controller"_a, "settings"_a,
      "Runs one closed loop whose controller is built from `model`, not the plant.");

  m.def(
      "sdre_matrices",
      [](const Robot& robot, const VectorXd& x, double payload, double gravity_factor_min_height) {
        return sdre_matrices(robot, x, payload, gravity_factor_min_height);
      },
      "robot"_a, "x"_a, "payload"_a = 0.0, "gravity_factor_min_height"_a = 0.01,
      "The SDRE's state-dependent (A(x), B(x)) (see cablerobot.sdre_matrices).");

  m.def("sample_column_names", &sample_column_names, "robot"_a,
        "Column names of the sample table (CSV header).");
}

}  // namespace cablerobot::bindings
