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
#include "cablerobot/control/weights.hpp"
#include "cablerobot/model/cable_geometry.hpp"
#include "cablerobot/model/text_file.hpp"
#include "cablerobot/simulation/csv.hpp"
#include "cablerobot/simulation/interrupt.hpp"
#include "cablerobot/simulation/run_settings.hpp"
#include "cablerobot/simulation/simulator.hpp"
#include "cablerobot/trajectory/retimed_trajectory.hpp"
#include "cablerobot/trajectory/retiming.hpp"
#include "cablerobot/trajectory/trajectory.hpp"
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

}  // namespace

// The controller settings of cablerobot.Controller.core_settings (also the stepper's binding).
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
  if (d.contains("integral") && !d["integral"].is_none()) {
    const py::dict in = d["integral"].cast<py::dict>();
    s.integral.enabled = true;
    s.integral.coordinates = in["coordinates"].cast<std::vector<std::string>>();
    if (!in["weights"].is_none()) s.integral.weights = in["weights"].cast<VectorXd>();
    s.integral.anti_windup = parse_anti_windup(in["anti_windup"].cast<std::string>());
  }
  if (d.contains("estimator") && !d["estimator"].is_none()) {
    const py::dict es = d["estimator"].cast<py::dict>();
    s.estimator.enabled = true;
    s.estimator.forgetting_time = es["forgetting_time"].cast<double>();
    s.estimator.prior_weight = es["prior_weight"].cast<double>();
  }
  return s;
}

namespace {

// The worst value of each monitor over a run (Python: SimulationResult.summary), grouped from
// the result's members for the bound RunSummary. A new monitor: one member here, one line in
// run_summary and one field in bind_results.
struct RunSummary {
  WorstSample max_position_error, min_torque_margin, min_tension, min_cable_distance,
      max_abs_torque;
};

RunSummary run_summary(const SimulationResult& r) {
  return {r.max_position_error, r.min_torque_margin, r.min_tension_worst,
          r.min_cable_distance_worst, r.max_abs_torque};
}

// The samples (arrays) by name, and the typed values of the run (bound value classes).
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
  out["torque_clipping_summary"] = r.torque_clipping_summary;
  out["stopped_early"] = r.stopped_early;
  out["constraints"] =
      py::cast(std::vector<ConstraintReport>(r.constraints.begin(), r.constraints.end()));
  out["violation"] = r.has_violation ? py::cast(r.violation) : py::none();
  out["summary"] = run_summary(r);
  out["gain_update_time_us"] = r.gain_update_time;
  out["feedback_time_us"] = r.feedback_time;
  out["controller_diagnostics"] = r.controller;
  out["integrator"] = r.integrator;
  out["max_spectral_radius"] = r.max_spectral_radius;
  out["wall_time_s"] = r.wall_time_s;
  out["gain_hold"] = r.gain_hold;
  out["columns"] = sample_column_names(robot);
  return out;
}

}  // namespace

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

namespace {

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

// A number, vector or matrix as the rows x columns matrix expand_weight takes (1 x 1, k x 1,
// rows x columns); arrays of more dimensions as empty (their number of dimensions is refused).
MatrixXd as_matrix(const py::array_t<double, py::array::forcecast>& a) {
  switch (a.ndim()) {
    case 0:
      return MatrixXd::Constant(1, 1, *a.data());
    case 1: {
      MatrixXd M(a.shape(0), 1);
      for (py::ssize_t i = 0; i < a.shape(0); ++i) M(i, 0) = a.at(i);
      return M;
    }
    case 2: {
      MatrixXd M(a.shape(0), a.shape(1));
      for (py::ssize_t i = 0; i < a.shape(0); ++i)
        for (py::ssize_t j = 0; j < a.shape(1); ++j) M(i, j) = a.at(i, j);
      return M;
    }
    default:
      return MatrixXd();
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

// The settings and the typed values of a run, each from one field list. A new setting is one
// member of SimulationSettings (simulator.hpp) and one line of run_setting_fields()
// (simulation/run_settings.hpp): the binding below and cablerobot.simulate follow it.
void bind_results(py::module_& m) {
  py::enum_<TimingMode>(m, "TimingMode", "The controller's timing (simulator.hpp).")
      .value("continuous", TimingMode::kContinuous)
      .value("exact", TimingMode::kExact)
      .value("sampled", TimingMode::kSampled);
  py::enum_<GainHold>(m, "GainHold",
                      "How a state-dependent gain behaves between updates (simulator.hpp).")
      .value("zero_order", GainHold::kZeroOrder)
      .value("first_order", GainHold::kFirstOrder);
  // Generated from the one field list of the run settings (simulation/run_settings.hpp).
  bind_value<SimulationSettings>(
      m, "SimulationSettings",
      "Settings of one run (C++ SimulationSettings; cablerobot.simulate's keyword arguments "
      "build it). Keywords set the fields; enums may be given by name, value classes as dicts.",
      std::apply(
          [](const auto&... f) { return std::make_tuple(field(f.name, f.member, f.doc)...); },
          run_setting_fields()),
      true);
  // The field list itself, for what Python builds from it (simulate's keywords, RunOptions,
  // the CLI's flags, the docs): name, table and key in files (None: not in files), check, doc.
  py::list run_fields;
  for_each_run_setting([&](const auto& f) {
    py::dict d;
    d["name"] = f.name;
    d["table"] = f.table == nullptr ? py::object(py::none()) : py::object(py::str(f.table));
    d["key"] = f.key;
    d["check"] = to_string(f.check);
    d["doc"] = f.doc;
    run_fields.append(d);
  });
  m.attr("RUN_SETTING_FIELDS") = py::tuple(run_fields);
  m.def("check_run_settings", &check_run_settings, "settings"_a, "names"_a, "where"_a,
        "Checks the named fields of settings against the field list's ranges (finite, > 0, "
        ">= 0); ValueError '<where> fails: <name> must be ..., got ...'.");
  bind_value<TorqueClippingSummary>(
      m, "TorqueClippingSummary",
      "What saturating motors could not deliver over a run (C++ TorqueClippingSummary).",
      std::make_tuple(field("max", &TorqueClippingSummary::max,
                            "largest |commanded - applied| [N m], when, which motor (-1: none)"),
                      field("clipped_samples", &TorqueClippingSummary::clipped_samples,
                            "output samples where some motor was clipped"),
                      field("first_time", &TorqueClippingSummary::first_time,
                            "the first of them [s]; -1 if none")));
  bind_value<LimitViolation>(
      m, "LimitViolation",
      "The first sample of a run that broke an active constraint (C++ LimitViolation).",
      std::make_tuple(
          field("constraint", &LimitViolation::constraint, "which constraint"),
          field("limit", &LimitViolation::limit,
                "torque_envelope, max_tracking_error, min_tension or min_cable_distance"),
          field("time", &LimitViolation::time, "when [s]"),
          field("value", &LimitViolation::value,
                "the monitored value (margin, error, tension, distance)"),
          field("limit_value", &LimitViolation::limit_value, "the limit it broke"),
          field("index", &LimitViolation::index, "motor / cable; -1 if none"),
          field("index2", &LimitViolation::index2, "second cable of a pair; -1 if none")));
  bind_value<RunSummary>(
      m, "RunSummary", "The worst value of each monitor over a run, when and where.",
      std::make_tuple(
          field("max_position_error", &RunSummary::max_position_error,
                "largest end-effector position error [m]"),
          field("min_torque_margin", &RunSummary::min_torque_margin,
                "smallest torque-envelope margin [N m] (index: the motor)"),
          field("min_tension", &RunSummary::min_tension, "smallest tension [N] (the cable)"),
          field("min_cable_distance", &RunSummary::min_cable_distance,
                "smallest cable-segment distance [m] (the two cables)"),
          field("max_abs_torque", &RunSummary::max_abs_torque,
                "largest |torque| [N m] (the motor)")));
  bind_value<TimingStatistics>(
      m, "TimingStatistics", "Compute time of one step of the controller [microseconds].",
      std::make_tuple(field("count", &TimingStatistics::count, "how many were timed"),
                      field("median_us", &TimingStatistics::median_us, "median [us]"),
                      field("p99_us", &TimingStatistics::p99_us, "99th percentile [us]"),
                      field("max_us", &TimingStatistics::max_us, "maximum [us]"),
                      field("mean_us", &TimingStatistics::mean_us, "mean [us]")));
  bind_value<ControllerDiagnostics>(
      m, "ControllerDiagnostics", "Counters the controller kept over a run.",
      std::make_tuple(
          field("gain_updates", &ControllerDiagnostics::gain_updates, "CARE solves (SDRE)"),
          field("care_fallbacks", &ControllerDiagnostics::care_fallbacks,
                "warm solves that fell back to the Schur method"),
          field("care_iterations", &ControllerDiagnostics::care_iterations,
                "Newton corrections, summed"),
          field("max_care_residual", &ControllerDiagnostics::max_care_residual,
                "largest relative CARE residual"),
          field("gravity_terms_dropped", &ControllerDiagnostics::gravity_terms_dropped,
                "gravity factors left out near z = 0"),
          field("state_advances", &ControllerDiagnostics::state_advances,
                "advance() calls that moved an internal state (integral, estimate)"),
          field("integral_frozen", &ControllerDiagnostics::integral_frozen,
                "advances with the integral held (anti-windup)"),
          field("estimator_skipped", &ControllerDiagnostics::estimator_skipped,
                "advances without an estimator update (a motor beyond its envelope)"),
          field("estimate_clamped", &ControllerDiagnostics::estimate_clamped,
                "advances whose payload estimate was < 0 (the model used 0)"),
          field("model_payload", &ControllerDiagnostics::model_payload,
                "the controller model's payload at the end (the estimate, with one) [kg]"),
          field("gain_solves_skipped", &ControllerDiagnostics::gain_solves_skipped,
                "gain updates that kept the previous CARE solution (gain_tolerance)"),
          field("max_skip_error_estimate", &ControllerDiagnostics::max_skip_error_estimate,
                "largest estimated relative gain error of a kept CARE solution")));
  bind_value<CvodeStatistics>(
      m, "CvodeStatistics", "CVODE's counters over a run.",
      std::make_tuple(field("steps", &CvodeStatistics::steps, "internal time steps"),
                      field("rhs_evaluations", &CvodeStatistics::rhs_evaluations, "f evaluations"),
                      field("jacobian_rhs_evaluations", &CvodeStatistics::jacobian_rhs_evaluations,
                            "f evaluations for difference-quotient Jacobians"),
                      field("jacobian_evaluations", &CvodeStatistics::jacobian_evaluations,
                            "Jacobian evaluations"),
                      field("linear_solver_setups", &CvodeStatistics::linear_solver_setups,
                            "LU factorisations"),
                      field("nonlinear_iterations", &CvodeStatistics::nonlinear_iterations,
                            "Newton iterations"),
                      field("nonlinear_convergence_failures",
                            &CvodeStatistics::nonlinear_convergence_failures, "Newton failures"),
                      field("error_test_failures", &CvodeStatistics::error_test_failures,
                            "local error test failures"),
                      field("reinitialisations", &CvodeStatistics::reinitialisations,
                            "CVodeReInit calls (restarts)")));
}

void bind_simulation(py::module_& m) {
  auto& simulation_error =
      py::register_exception<SimulationError>(m, "SimulationError", PyExc_RuntimeError);
  // The control layer's error: a failed run to Python code that catches SimulationError.
  py::register_exception<ControlError>(m, "ControlError", simulation_error.ptr());
  bind_constraints(m);
  bind_results(m);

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
         const Eigen::Vector3d& center, std::shared_ptr<Trajectory> middle_trajectory,
         bool uniform) {
        PaperPathSettings s;
        s.uniform = uniform;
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
      "radius"_a, "center"_a, "middle_trajectory"_a = nullptr, "uniform"_a = false);

  m.def(
      "_retimed_trajectory",
      [](std::shared_ptr<Trajectory> path, const VectorXd& s, const VectorXd& speed) {
        return std::static_pointer_cast<Trajectory>(
            std::make_shared<RetimedTrajectory>(path, s, speed));
      },
      "path"_a, "s"_a, "speed"_a,
      "X(s(t)) for the path X(s) and the speeds s' on the grid s (s'' constant between grid "
      "points; C++ RetimedTrajectory).");
  m.def(
      "_retimed_times",
      [](std::shared_ptr<Trajectory> path, const VectorXd& s, const VectorXd& speed,
         const VectorXd& t) {
        const RetimedTrajectory r(path, s, speed);
        MatrixXd out(t.size(), 3);
        for (Eigen::Index k = 0; k < t.size(); ++k) {
          double a = 0.0, b = 0.0, c = 0.0;
          r.parameter(t(k), a, b, c);
          out.row(k) << a, b, c;
        }
        return py::make_tuple(r.times(), out);
      },
      "path"_a, "s"_a, "speed"_a, "t"_a,
      "(grid times, (len(t), 3) array of s, s', s'' at the times t) of a RetimedTrajectory.");

  m.def(
      "_retime_coefficients",
      [](const Robot& robot, const Trajectory& path, const VectorXd& s, double payload) {
        RetimeCoefficients c;
        {
          py::gil_scoped_release release;
          c = retime_coefficients(robot, path, s, payload);
        }
        py::dict out;
        out["tau"] = py::make_tuple(c.tau_a, c.tau_b, c.tau_d, c.tau_c);
        out["T"] = py::make_tuple(c.T_a, c.T_b, c.T_d, c.T_c);
        out["motor_rate"] = c.motor_rate;
        out["envelope_slope"] = c.envelope_slope;
        out["form_error"] = c.form_error;
        return out;
      },
      "robot"_a, "path"_a, "s"_a, "payload"_a,
      "Torques and tensions along the path X(s) as a u + b x + d v + c (u = s'', x = s'^2, "
      "v = s'): {'tau': (a, b, d, c), 'T': (a, b, d, c), 'motor_rate', 'envelope_slope', "
      "'form_error'} (C++ "
      "retime_coefficients).");
  m.def(
      "_sample_inverse_dynamics",
      [](const Robot& robot, const Trajectory& trajectory, const VectorXd& t, double payload) {
        TrajectorySamples r;
        {
          py::gil_scoped_release release;
          r = sample_inverse_dynamics(robot, trajectory, t, payload);
        }
        return py::make_tuple(r.torques, r.tensions, r.envelopes);
      },
      "robot"_a, "trajectory"_a, "t"_a, "payload"_a,
      "(torques, tensions, envelopes), each (len(t), cables): the inverse dynamics along the "
      "trajectory (C++ sample_inverse_dynamics).");

  m.def(
      "_retime_speed_caps",
      [](const MatrixXd& A, const MatrixXd& B, const MatrixXd& G, const MatrixXd& C,
         const MatrixXd& scale) {
        return retime_speed_caps(RetimeRows{A, B, G, C, scale});
      },
      "A"_a, "B"_a, "G"_a, "C"_a, "scale"_a,
      "Per grid point the first power of two of s'^2 above the largest admissible one (C++ "
      "retime_speed_caps).");
  m.def(
      "_retime_passes",
      [](const MatrixXd& A, const MatrixXd& B, const MatrixXd& G, const MatrixXd& C,
         const MatrixXd& scale, const VectorXd& caps, double delta, double x_start, double x_end,
         int candidates, double end_tolerance) {
        RetimePassSettings st;
        st.delta = delta;
        st.x_start = x_start;
        st.x_end = x_end;
        st.candidates = candidates;
        st.end_tolerance = end_tolerance;
        RetimePassResult r;
        {
          py::gil_scoped_release release;
          r = retime_passes(RetimeRows{A, B, G, C, scale}, caps, st);
        }
        py::dict out;
        out["failure"] = r.failure;
        out["failure_index"] = r.failure_index;
        out["first_inadmissible"] = r.first_inadmissible;
        out["lo"] = r.lo;
        out["hi"] = r.hi;
        out["x"] = r.x;
        out["u"] = r.u;
        return out;
      },
      "A"_a, "B"_a, "G"_a, "C"_a, "scale"_a, "caps"_a, "delta"_a, "x_start"_a, "x_end"_a,
      "candidates"_a, "end_tolerance"_a,
      "TOPP-RA's backward and forward passes with the speed term kept exactly (C++ "
      "retime_passes): {'failure', 'failure_index', 'first_inadmissible', 'lo', 'hi', 'x', "
      "'u'}.");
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
         const SimulationSettings& settings) {
        if (!trajectory) throw std::invalid_argument("simulate fails: trajectory is None");
        const ControllerSettings c = controller_settings(controller);
        const SimulationResult result = simulate_interruptible(robot, *trajectory, c, settings);
        return result_dict(robot, result);
      },
      "robot"_a, "trajectory"_a, "controller"_a, "settings"_a,
      "Runs one closed loop (the GIL is released while it runs).");

  m.def(
      "_simulate_with_model",
      [](const Robot& plant, const Robot& model, std::shared_ptr<Trajectory> trajectory,
         const py::dict& controller, const SimulationSettings& settings) {
        if (!trajectory) throw std::invalid_argument("simulate fails: trajectory is None");
        const ControllerSettings c = controller_settings(controller);
        SimulationResult result;
        {
          py::gil_scoped_release release;
          result = simulate(plant, model, *trajectory, c, settings);
        }
        return result_dict(plant, result);
      },
      "plant"_a, "model"_a, "trajectory"_a, "controller"_a, "settings"_a,
      "Runs one closed loop whose controller is built from `model`, not the plant.");

  // The same two with the controller's settings typed (a Scenario's controller).
  m.def(
      "_simulate",
      [](const Robot& robot, std::shared_ptr<Trajectory> trajectory, const ControllerSettings& c,
         const SimulationSettings& settings) {
        if (!trajectory) throw std::invalid_argument("simulate fails: trajectory is None");
        return result_dict(robot, simulate_interruptible(robot, *trajectory, c, settings));
      },
      "robot"_a, "trajectory"_a, "controller"_a, "settings"_a);
  m.def(
      "_simulate_with_model",
      [](const Robot& plant, const Robot& model, std::shared_ptr<Trajectory> trajectory,
         const ControllerSettings& c, const SimulationSettings& settings) {
        if (!trajectory) throw std::invalid_argument("simulate fails: trajectory is None");
        SimulationResult result;
        {
          py::gil_scoped_release release;
          result = simulate(plant, model, *trajectory, c, settings);
        }
        return result_dict(plant, result);
      },
      "plant"_a, "model"_a, "trajectory"_a, "controller"_a, "settings"_a);

  m.def(
      "sdre_matrices",
      [](const Robot& robot, const VectorXd& x, double payload, double gravity_factor_min_height) {
        return sdre_matrices(robot, x, payload, gravity_factor_min_height);
      },
      "robot"_a, "x"_a, "payload"_a = 0.0,
      "gravity_factor_min_height"_a = kDefaultGravityFactorMinHeight,
      "The SDRE's state-dependent (A(x), B(x)) (see cablerobot.sdre_matrices).");

  m.def(
      "integral_coordinates",
      [](const Robot& robot, const std::vector<std::string>& names) {
        return integral_coordinates(robot, names);
      },
      "robot"_a, "coordinates"_a,
      "Indices into X of integral-action coordinates ('<body>.<x|y|z|psi|theta|phi>'; empty: "
      "the end-effector's x, y, z).");
  m.def(
      "augmented_matrices",
      [](const MatrixXd& A, const MatrixXd& B, const std::vector<int>& coordinates) {
        return augmented_matrices(A, B, coordinates);
      },
      "A"_a, "B"_a, "coordinates"_a,
      "The integral-action pair (A_a, B_a) from (A, B) and the integrated coordinate indices.");

  m.attr("DEFAULT_GRAVITY_FACTOR_MIN_HEIGHT") = kDefaultGravityFactorMinHeight;
  m.attr("DEFAULT_INTEGRAL_WEIGHT") = kDefaultIntegralWeight;
  m.attr("DEFAULT_ESTIMATOR_FORGETTING_TIME") = kDefaultEstimatorForgettingTime;
  m.attr("DEFAULT_ESTIMATOR_PRIOR_WEIGHT") = PayloadEstimatorSettings{}.prior_weight;
  m.attr("DEFAULT_STATE_WEIGHT") = kDefaultStateWeight;
  m.attr("DEFAULT_INPUT_WEIGHT") = kDefaultInputWeight;
  m.attr("DEFAULT_COMPUTED_TORQUE_FREQUENCY") = kDefaultComputedTorqueFrequency;
  // The control layer's weight and gain expansion (control/weights.hpp) of a number, a vector
  // or a matrix, by the array's number of dimensions.
  m.def(
      "expand_weight",
      [](const py::array_t<double, py::array::forcecast>& given, int size,
         const std::string& field) {
        return expand_weight(as_matrix(given), static_cast<int>(given.ndim()), size, field);
      },
      "given"_a, "size"_a, "field"_a,
      "The size x size weight of a number (times I), a diagonal or a matrix; ValueError "
      "'<field>: expected ..., got ...' for another shape.");
  m.def(
      "expand_gains",
      [](const py::array_t<double, py::array::forcecast>& given, int size,
         const std::string& field) {
        return expand_gains(as_matrix(given), static_cast<int>(given.ndim()), size, field);
      },
      "given"_a, "size"_a, "field"_a,
      "The size gains of a number (every entry) or a vector; ValueError for another shape.");
  m.def("sample_column_names", &sample_column_names, "robot"_a,
        "Column names of the sample table (CSV header).");

  py::register_exception<OutputError>(m, "OutputError", PyExc_OSError);
  m.def("_check_output_path", &check_output_path, "path"_a, "function"_a,
        "Raises OutputError unless path can be written as a regular file.");
  m.def(
      "_read_input_file",
      [](const std::string& path, const std::string& what, std::size_t max_bytes) {
        std::string text;
        {
          py::gil_scoped_release release;
          text = read_text_file(path, what, max_bytes);
        }
        return py::bytes(text);
      },
      "path"_a, "what"_a, "max_bytes"_a,
      "The bytes of the regular file path, at most max_bytes long (the robot file's reader); "
      "ValueError '<path>: cannot read the <what> (<reason>)' for a missing file, a directory, "
      "a FIFO or device, or a file over the limit.");
  m.attr("MAX_CONFIG_FILE_BYTES") = kMaxConfigFileBytes;
  m.attr("MAX_CSV_FILE_BYTES") = kMaxCsvFileBytes;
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
