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
#include "cablerobot/model/text_file.hpp"
#include "cablerobot/simulation/csv.hpp"
#include "cablerobot/simulation/interrupt.hpp"
#include "cablerobot/simulation/monitors.hpp"
#include "cablerobot/simulation/simulator.hpp"
#include "cablerobot/simulation/trajectory.hpp"
#include "value_class.hpp"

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

// The plant options (docs/simulation.md), each optional: absent is off.
void plant_options(const py::dict& d, SimulationSettings& s) {
  if (d.contains("saturate_motors")) s.saturate_motors = d["saturate_motors"].cast<bool>();
  if (d.contains("measurement_noise_position"))
    s.measurement_noise_position = d["measurement_noise_position"].cast<double>();
  if (d.contains("measurement_noise_velocity"))
    s.measurement_noise_velocity = d["measurement_noise_velocity"].cast<double>();
  if (d.contains("noise_seed")) s.noise_seed = d["noise_seed"].cast<std::uint64_t>();
  if (d.contains("measurement_delay")) s.measurement_delay = d["measurement_delay"].cast<double>();
  if (d.contains("computation_delay")) s.computation_delay = d["computation_delay"].cast<bool>();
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
  if (d.contains("constraints") && !d["constraints"].is_none())
    s.constraints = d["constraints"].cast<Constraints>();
  s.stop_on_violation = get<bool>(d, "stop_on_violation");
  s.restart_at_gain_update = get<bool>(d, "restart_at_gain_update");
  s.initial_state = get<VectorXd>(d, "initial_state");
  s.max_steps = get<long>(d, "max_steps");
  plant_options(d, s);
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
  out["torque_clipping"] = r.torque_clipping;
  out["torque_clipping_summary"] =
      py::dict("max"_a = worst(r.torque_clipping_summary.max),
               "clipped_samples"_a = r.torque_clipping_summary.clipped_samples,
               "first_time"_a = r.torque_clipping_summary.first_time);
  out["stopped_early"] = r.stopped_early;
  out["constraints"] =
      py::cast(std::vector<ConstraintReport>(r.constraints.begin(), r.constraints.end()));
  if (r.has_violation) {
    out["violation"] =
        py::dict("constraint"_a = to_string(r.violation.constraint), "limit"_a = r.violation.limit,
                 "time"_a = r.violation.time, "value"_a = r.violation.value,
                 "limit_value"_a = r.violation.limit_value, "index"_a = r.violation.index,
                 "index2"_a = r.violation.index2);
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

// Ctrl-C during a run: asked by the integrator every few ms (simulation/interrupt.hpp), it
// takes the GIL and runs the interpreter's signal handlers. When one raises (SIGINT:
// KeyboardInterrupt) the exception stays set on this thread and the run stops with
// Interrupted, which the caller turns back into that exception. In threads other than the
// main one PyErr_CheckSignals does nothing, so a run there is never interrupted this way.
InterruptCheck python_signals() {
  return [] {
    py::gil_scoped_acquire gil;
    return PyErr_CheckSignals() != 0;
  };
}

// simulate() with the GIL released and Python's signals checked; an interrupted run raises
// the signal handler's exception (KeyboardInterrupt).
SimulationResult simulate_interruptible(const Robot& robot, const Trajectory& trajectory,
                                        const ControllerSettings& c, SimulationSettings s) {
  s.interrupt = python_signals();
  try {
    py::gil_scoped_release release;
    return simulate(robot, trajectory, c, s);
  } catch (const Interrupted&) {
    if (PyErr_Occurred()) throw py::error_already_set();
    PyErr_SetNone(PyExc_KeyboardInterrupt);
    throw py::error_already_set();
  }
}

// Trajectories are immutable; pybind11 holds them as shared_ptr<Trajectory>.
std::shared_ptr<Trajectory> mutable_ptr(const TrajectoryPtr& p) {
  return std::const_pointer_cast<Trajectory>(p);
}

}  // namespace

void bind_constraints(py::module_& m) {
  py::enum_<Constraint>(m, "Constraint", "The four constraints of a run, in report order.")
      .value("torque", Constraint::kTorque)
      .value("accuracy", Constraint::kAccuracy)
      .value("tension", Constraint::kTension)
      .value("interference", Constraint::kInterference);
  bind_value<Constraints>(
      m, "Constraints",
      "Which constraints a run applies and their limits (C++ cablerobot::Constraints; "
      "cablerobot.ConstraintSet maps onto it). A limit None is the robot file's.",
      std::make_tuple(
          field("torque", &Constraints::torque, "the torque-speed envelope applies"),
          field("accuracy", &Constraints::accuracy, "the accuracy bound e_w applies"),
          field("tension", &Constraints::tension, "the tension bound T_min applies"),
          field("interference", &Constraints::interference,
                "the cable-distance bound d_min applies"),
          field("max_tracking_error", &Constraints::max_tracking_error, "e_w [m] or None"),
          field("min_tension", &Constraints::min_tension, "T_min [N] or None"),
          field("min_cable_distance", &Constraints::min_cable_distance, "d_min [m] or None")),
      true)
      .def("validate", &Constraints::validate, "Raises ValueError for a bad limit.")
      .def(
          "resolve",
          [](const Constraints& c, const Robot& robot) {
            const Limits l = c.resolve(robot.description().limits);
            return py::dict("max_tracking_error"_a = l.max_tracking_error,
                            "min_tension"_a = l.min_tension,
                            "min_cable_distance"_a = l.min_cable_distance);
          },
          "robot"_a,
          "The limits in force for robot: {max_tracking_error, min_tension, min_cable_distance}.");
  bind_value<WorstSample>(
      m, "WorstSample", "The worst value of a monitored quantity, when and where.",
      std::make_tuple(field("value", &WorstSample::value, "the value"),
                      field("time", &WorstSample::time, "when [s]"),
                      field("index", &WorstSample::index, "motor / cable; -1 if none"),
                      field("index2", &WorstSample::index2, "second cable of a pair; -1 if none")));
  bind_value<ConstraintReport>(
      m, "ConstraintReport", "How a run fares against one constraint (C++ ConstraintReport).",
      std::make_tuple(
          field("constraint", &ConstraintReport::constraint, "which constraint"),
          field("active", &ConstraintReport::active, "whether it applies"),
          field("limit", &ConstraintReport::limit, "0 N m, e_w [m], T_min [N] or d_min [m]"),
          field("worst", &ConstraintReport::worst, "the worst value, when, where"),
          field("violated", &ConstraintReport::violated, "some sample broke the limit"),
          field("first_violation", &ConstraintReport::first_violation,
                "the first sample that broke it"),
          field("margin", &ConstraintReport::margin,
                "(N) margin at each sample (>= 0 satisfied), in the quantity's unit")))
      .def_property_readonly("excess", &ConstraintReport::excess,
                             "how far the worst value lies beyond the limit (> 0 violated)");
  m.def(
      "evaluate_constraints",
      [](const py::object& result, const Constraints& constraints) {
        if (!constraints.max_tracking_error || !constraints.min_tension ||
            !constraints.min_cable_distance)
          throw std::invalid_argument(
              "evaluate_constraints fails: constraints must give all three limits (resolved "
              "against the robot)");
        // The sample arrays the constraints bound, read from the result's attributes.
        SimulationResult samples;
        auto read = [&result](const char* name, auto& array) {
          array = result.attr(name).cast<std::decay_t<decltype(array)>>();
        };
        read("t", samples.t);
        read("torque_margin", samples.torque_margin);
        read("position_error", samples.position_error);
        read("tensions", samples.tensions);
        read("min_cable_distance", samples.min_cable_distance);
        read("cable_pair", samples.cable_pair);
        const ConstraintReports r = evaluate_constraints(samples, constraints, Limits{});
        return std::vector<ConstraintReport>(r.begin(), r.end());
      },
      "result"_a, "constraints"_a,
      "The constraint reports of stored samples (what the recorder keeps during a run).");
}

void bind_simulation(py::module_& m) {
  auto& simulation_error =
      py::register_exception<SimulationError>(m, "SimulationError", PyExc_RuntimeError);
  // The control layer's error: a failed run to Python code that catches SimulationError.
  py::register_exception<ControlError>(m, "ControlError", simulation_error.ptr());
  bind_constraints(m);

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
      "paper_path_defaults",
      []() {
        const PaperPathSettings d;
        // The default middle motion is kFixed (static_assert-free: parse_middle_motion's name).
        if (d.middle != parse_middle_motion("fixed"))
          throw std::logic_error("paper_path_defaults: the default middle motion is not 'fixed'");
        return py::dict(
            "rotation"_a = d.rotation, "middle"_a = "fixed",
            "middle_offset"_a =
                py::make_tuple(d.middle_offset.x(), d.middle_offset.y(), d.middle_offset.z()),
            "middle_scale"_a = d.middle_scale, "duration"_a = d.duration, "radius"_a = d.radius,
            "center"_a = py::make_tuple(d.center.x(), d.center.y(), d.center.z()));
      },
      "The defaults of the paper's path (C++ PaperPathSettings, the one place they are set).");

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
        const SimulationResult result = simulate_interruptible(robot, *trajectory, c, s);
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
      "robot"_a, "x"_a, "payload"_a = 0.0,
      "gravity_factor_min_height"_a = kDefaultGravityFactorMinHeight,
      "The SDRE's state-dependent (A(x), B(x)) (see cablerobot.sdre_matrices).");

  m.attr("DEFAULT_GRAVITY_FACTOR_MIN_HEIGHT") = kDefaultGravityFactorMinHeight;
  m.def("sample_column_names", &sample_column_names, "robot"_a,
        "Column names of the sample table (CSV header).");

  py::register_exception<OutputError>(m, "OutputError", PyExc_OSError);
  m.def("_check_output_path", &check_output_path, "path"_a, "function"_a,
        "Raises OutputError unless path can be written as a regular file.");
  m.def(
      "_write_csv",
      [](const std::string& path, const std::vector<std::string>& columns,
         const Eigen::Ref<const MatrixXd>& table) {
        py::gil_scoped_release release;
        write_csv_table(path, columns, table);
      },
      "path"_a, "columns"_a, "table"_a,
      "Writes a sample table as CSV (RFC 4180 header, %.17g values), atomically.");
}

}  // namespace cablerobot::bindings
