// Bindings of the toolkit functions: tension distribution within bounds, forward kinematics,
// workspace and capacity maps (Python facades: python/cablerobot/tensions.py, kinematics.py,
// workspace.py).
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <atomic>
#include <chrono>
#include <exception>
#include <string>
#include <thread>

#include "bindings.hpp"
#include "cablerobot/analysis/workspace.hpp"
#include "cablerobot/model/forward_kinematics.hpp"
#include "cablerobot/model/robot.hpp"
#include "cablerobot/model/tension_distribution.hpp"

namespace py = pybind11;
using namespace pybind11::literals;

namespace cablerobot::bindings {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

TensionMethod method_or_default(const Robot& robot, const std::string& method) {
  return method.empty() ? robot.tension_method() : parse_tension_method(method, "method");
}

py::dict status_dict(const Robot& robot, const TensionStatus& s) {
  std::vector<std::string> names;
  for (const auto& c : robot.description().cables) names.push_back(c.name);
  return py::dict("feasible"_a = s.feasible, "method"_a = tension_method_name(s.method),
                  "cable"_a = s.cable, "upper"_a = s.upper, "bound"_a = s.bound,
                  "value"_a = s.value, "proven"_a = s.proven, "message"_a = s.describe(names));
}

}  // namespace

void bind_toolkit(py::module_& m) {
  m.def(
      "tension_bounds",
      [](const Robot& r) { return py::make_tuple(r.tension_lower(), r.tension_upper()); },
      "robot"_a);
  m.def(
      "tension_method", [](const Robot& r) { return tension_method_name(r.tension_method()); },
      "robot"_a);
  m.def(
      "free_coordinates", [](const Robot& r) { return r.free_coordinates(); }, "robot"_a);
  m.def(
      "distribute_tensions",
      [](const Robot& r, const VectorXd& X, const VectorXd& wrench, const std::string& method) {
        ModelEvaluation ev = r.make_workspace();
        r.evaluate(X, VectorXd::Zero(r.num_coordinates()), 0.0, ev);
        VectorXd T(r.num_cables());
        const TensionStatus s = r.distribute_tensions(ev, wrench, method_or_default(r, method), T);
        return py::make_tuple(T, status_dict(r, s));
      },
      "robot"_a, "X"_a, "wrench"_a, "method"_a = "");
  m.def(
      "inverse_dynamics_status",
      [](const Robot& r, const VectorXd& X, const VectorXd& Xd, const VectorXd& Xdd, double payload,
         const std::string& method) {
        const InverseDynamicsResult id =
            r.inverse_dynamics(X, Xd, Xdd, payload, method_or_default(r, method));
        return py::make_tuple(id.torques, id.tensions, status_dict(r, id.status));
      },
      "robot"_a, "X"_a, "Xd"_a, "Xdd"_a, "payload"_a = 0.0, "method"_a = "");
  m.def(
      "solve_distribution",
      [](const std::string& method, const MatrixXd& L, const VectorXd& w, const VectorXd& lower,
         const VectorXd& upper, const VectorXd& reference, const VectorXd& weights) {
        if (L.rows() < L.cols() || L.cols() < 1) {
          throw std::invalid_argument("solve_distribution fails: L must be m x n with m >= n >= 1");
        }
        TensionDistributor solver(static_cast<int>(L.rows()), static_cast<int>(L.cols()));
        VectorXd T(L.rows());
        const TensionStatus s = solver.solve(parse_tension_method(method, "method"), L, w, lower,
                                             upper, reference, weights, T);
        return py::make_tuple(T, s.feasible, s.cable, s.upper, s.proven, s.describe());
      },
      "method"_a, "L"_a, "w"_a, "lower"_a, "upper"_a, "reference"_a, "weights"_a);
  m.def(
      "forward_kinematics",
      [](const Robot& r, const VectorXd& lengths, const VectorXd& guess, int max_iterations,
         double tolerance, int starts, double spread_position, double spread_angle,
         std::uint64_t seed) {
        ForwardKinematicsOptions o;
        o.max_iterations = max_iterations;
        o.tolerance = tolerance;
        o.starts = starts;
        o.start_spread_position = spread_position;
        o.start_spread_angle = spread_angle;
        o.seed = seed;
        ForwardKinematicsResult fk;
        {
          py::gil_scoped_release release;
          fk = forward_kinematics(r, lengths, guess, o);
        }
        return py::dict("X"_a = fk.X, "residual"_a = fk.residual, "condition"_a = fk.condition,
                        "iterations"_a = fk.iterations, "start"_a = fk.start,
                        "converged"_a = fk.converged);
      },
      "robot"_a, "lengths"_a, "guess"_a, "max_iterations"_a = 200, "tolerance"_a = 1e-12,
      "starts"_a = 1, "spread_position"_a = 0.05, "spread_angle"_a = 0.3, "seed"_a = 1);
  m.def(
      "analyse_workspace",
      [](const Robot& r, const MatrixXd& poses, double payload_min, double payload_max, int body,
         const Eigen::Matrix<double, 6, 1>& acceleration_box,
         const Eigen::Matrix<double, 6, 1>& wrench_box, const std::string& method, bool capacity,
         double capacity_max, double capacity_tolerance, int threads) {
        WrenchSet set;
        set.payload_min = payload_min;
        set.payload_max = payload_max;
        set.body = body;
        set.acceleration_box = acceleration_box;
        set.wrench_box = wrench_box;
        std::atomic<bool> cancel{false};
        WorkspaceOptions o;
        o.method = method_or_default(r, method);
        o.capacity = capacity;
        o.capacity_max = capacity_max;
        o.capacity_tolerance = capacity_tolerance;
        o.threads = threads;
        o.cancel = &cancel;
        // Run in a thread so that this one can watch for Ctrl-C (every 50 ms).
        WorkspaceResult result;
        std::exception_ptr failure;
        std::atomic<bool> done{false};
        {
          py::gil_scoped_release release;
          std::thread worker([&]() {
            try {
              result = analyse_workspace(r, poses, set, o);
            } catch (...) {
              failure = std::current_exception();
            }
            done = true;
          });
          while (!done) {
            std::this_thread::sleep_for(std::chrono::milliseconds(50));
            py::gil_scoped_acquire acquire;
            if (PyErr_CheckSignals() != 0) {
              cancel = true;
              {
                py::gil_scoped_release again;
                worker.join();
              }
              throw py::error_already_set();
            }
          }
          worker.join();
        }
        if (failure) std::rethrow_exception(failure);
        return py::dict("wrench_feasible"_a = result.wrench_feasible,
                        "wrench_closure"_a = result.wrench_closure,
                        "interference_free"_a = result.interference_free, "valid"_a = result.valid,
                        "capacity"_a = result.capacity,
                        "min_cable_distance"_a = result.min_cable_distance,
                        "binding_cable"_a = result.binding_cable, "vertices"_a = result.vertices);
      },
      "robot"_a, "poses"_a, "payload_min"_a = 0.0, "payload_max"_a = 0.0, "body"_a = -1,
      "acceleration_box"_a = Eigen::Matrix<double, 6, 1>::Zero(),
      "wrench_box"_a = Eigen::Matrix<double, 6, 1>::Zero(), "method"_a = "", "capacity"_a = true,
      "capacity_max"_a = 1000.0, "capacity_tolerance"_a = 1e-3, "threads"_a = 0);
}

}  // namespace cablerobot::bindings
