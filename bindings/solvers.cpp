// Bindings of the solvers layer: the CARE solvers (cablerobot.care re-exports them).
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <optional>

#include "bindings.hpp"
#include "cablerobot/solvers/care.hpp"

namespace py = pybind11;

namespace cablerobot::bindings {

namespace {

using solvers::CareFallback;
using solvers::CareInfo;
using solvers::CareOptions;
using solvers::CareSolver;
using ConstRef = Eigen::Ref<const Eigen::MatrixXd>;

py::tuple info_state(const CareInfo& i) {
  return py::make_tuple(i.relative_residual, i.iterations, i.refinements,
                        i.closed_loop_factorizations, i.warm_start, i.predicted, i.initial_residual,
                        i.schur_method, i.fallback, static_cast<int>(i.fallback_reason),
                        i.closed_loop_abscissa, i.lyapunov_certified, i.hamiltonian_gap,
                        i.u11_rcond, i.asymmetry, i.balance_spread);
}

CareInfo info_from_state(const py::tuple& t) {
  if (t.size() != 16) throw std::invalid_argument("CareInfo.__setstate__ fails: bad state");
  CareInfo i;
  i.relative_residual = t[0].cast<double>();
  i.iterations = t[1].cast<int>();
  i.refinements = t[2].cast<int>();
  i.closed_loop_factorizations = t[3].cast<int>();
  i.warm_start = t[4].cast<bool>();
  i.predicted = t[5].cast<bool>();
  i.initial_residual = t[6].cast<double>();
  i.schur_method = t[7].cast<bool>();
  i.fallback = t[8].cast<bool>();
  i.fallback_reason = static_cast<CareFallback>(t[9].cast<int>());
  i.closed_loop_abscissa = t[10].cast<double>();
  i.lyapunov_certified = t[11].cast<bool>();
  i.hamiltonian_gap = t[12].cast<double>();
  i.u11_rcond = t[13].cast<double>();
  i.asymmetry = t[14].cast<double>();
  i.balance_spread = t[15].cast<double>();
  return i;
}

py::tuple options_state(const CareOptions& o) {
  return py::make_tuple(o.tolerance, o.max_iterations, o.max_refinements, o.balance, o.reuse_schur,
                        o.extrapolate);
}

CareOptions options_from_state(const py::tuple& t) {
  if (t.size() != 6) throw std::invalid_argument("CareOptions.__setstate__ fails: bad state");
  CareOptions o;
  o.tolerance = t[0].cast<double>();
  o.max_iterations = t[1].cast<int>();
  o.max_refinements = t[2].cast<int>();
  o.balance = t[3].cast<bool>();
  o.reuse_schur = t[4].cast<bool>();
  o.extrapolate = t[5].cast<bool>();
  return o;
}

}  // namespace

void bind_solvers(py::module_& m) {
  py::register_exception<solvers::CareError>(m, "CareError", PyExc_RuntimeError);

  py::enum_<CareFallback>(m, "CareFallback", "Why a warm CARE solve fell back to the Schur method.")
      .value("none", CareFallback::none)
      .value("not_stabilising", CareFallback::not_stabilising)
      .value("not_converged", CareFallback::not_converged)
      .value("lyapunov_failed", CareFallback::lyapunov_failed);

  py::class_<CareOptions>(m, "CareOptions", "Settings of the CARE solvers.")
      .def(py::init([](double tolerance, int max_iterations, int max_refinements, bool balance,
                       bool reuse_schur, bool extrapolate) {
             CareOptions o;
             o.tolerance = tolerance;
             o.max_iterations = max_iterations;
             o.max_refinements = max_refinements;
             o.balance = balance;
             o.reuse_schur = reuse_schur;
             o.extrapolate = extrapolate;
             CareSolver check(o);  // validates
             return o;
           }),
           py::arg("tolerance") = CareOptions{}.tolerance,
           py::arg("max_iterations") = CareOptions{}.max_iterations,
           py::arg("max_refinements") = CareOptions{}.max_refinements,
           py::arg("balance") = CareOptions{}.balance,
           py::arg("reuse_schur") = CareOptions{}.reuse_schur,
           py::arg("extrapolate") = CareOptions{}.extrapolate)
      .def_readonly("tolerance", &CareOptions::tolerance)
      .def_readonly("max_iterations", &CareOptions::max_iterations)
      .def_readonly("max_refinements", &CareOptions::max_refinements)
      .def_readonly("balance", &CareOptions::balance)
      .def_readonly("reuse_schur", &CareOptions::reuse_schur)
      .def_readonly("extrapolate", &CareOptions::extrapolate)
      .def(py::pickle(&options_state, &options_from_state))
      .def("__repr__", [](const CareOptions& o) {
        return "CareOptions(tolerance=" + py::repr(py::float_(o.tolerance)).cast<std::string>() +
               ", max_iterations=" + std::to_string(o.max_iterations) +
               ", max_refinements=" + std::to_string(o.max_refinements) +
               ", balance=" + (o.balance ? "True" : "False") +
               ", reuse_schur=" + (o.reuse_schur ? "True" : "False") +
               ", extrapolate=" + (o.extrapolate ? "True" : "False") + ")";
      });

  py::class_<CareInfo>(m, "CareInfo", "Diagnostics of one CARE solve.")
      .def_readonly("relative_residual", &CareInfo::relative_residual)
      .def_readonly("iterations", &CareInfo::iterations)
      .def_readonly("refinements", &CareInfo::refinements)
      .def_readonly("closed_loop_factorizations", &CareInfo::closed_loop_factorizations)
      .def_readonly("warm_start", &CareInfo::warm_start)
      .def_readonly("predicted", &CareInfo::predicted)
      .def_readonly("initial_residual", &CareInfo::initial_residual)
      .def_readonly("schur_method", &CareInfo::schur_method)
      .def_readonly("fallback", &CareInfo::fallback)
      .def_readonly("fallback_reason", &CareInfo::fallback_reason)
      .def_readonly("closed_loop_abscissa", &CareInfo::closed_loop_abscissa)
      .def_readonly("lyapunov_certified", &CareInfo::lyapunov_certified)
      .def_readonly("hamiltonian_gap", &CareInfo::hamiltonian_gap)
      .def_readonly("u11_rcond", &CareInfo::u11_rcond)
      .def_readonly("asymmetry", &CareInfo::asymmetry)
      .def_readonly("balance_spread", &CareInfo::balance_spread)
      .def(py::pickle(&info_state, &info_from_state))
      .def("__repr__", [](const CareInfo& i) {
        return "CareInfo(relative_residual=" +
               py::repr(py::float_(i.relative_residual)).cast<std::string>() +
               ", iterations=" + std::to_string(i.iterations) +
               ", refinements=" + std::to_string(i.refinements) +
               ", warm_start=" + (i.warm_start ? "True" : "False") +
               ", schur_method=" + (i.schur_method ? "True" : "False") +
               ", fallback=" + (i.fallback ? "True" : "False") + ", fallback_reason='" +
               solvers::to_string(i.fallback_reason) + "')";
      });

  m.def(
      "solve_care",
      [](const ConstRef& A, const ConstRef& B, const ConstRef& Q, const ConstRef& R,
         const CareOptions& options) {
        CareInfo info;
        Eigen::MatrixXd X;
        {
          py::gil_scoped_release release;
          X = solvers::solve_care(A, B, Q, R, &info, options);
        }
        return py::make_tuple(std::move(X), info);
      },
      py::arg("A"), py::arg("B"), py::arg("Q"), py::arg("R"), py::arg("options") = CareOptions{},
      "Schur-method CARE solve; returns (X, info).");

  py::class_<CareSolver>(m, "CareSolver", "Reusable warm-started CARE solver.")
      .def(py::init<const CareOptions&>(), py::arg("options") = CareOptions{})
      .def(
          "solve",
          [](CareSolver& s, const ConstRef& A, const ConstRef& B, const ConstRef& Q,
             const ConstRef& R, std::optional<Eigen::MatrixXd> X0) -> Eigen::MatrixXd {
            py::gil_scoped_release release;
            return X0 ? s.solve(A, B, Q, R, *X0) : s.solve(A, B, Q, R);
          },
          py::arg("A"), py::arg("B"), py::arg("Q"), py::arg("R"), py::arg("X0") = py::none())
      .def(
          "solve_cold",
          [](CareSolver& s, const ConstRef& A, const ConstRef& B, const ConstRef& Q,
             const ConstRef& R) -> Eigen::MatrixXd {
            py::gil_scoped_release release;
            return s.solve_cold(A, B, Q, R);
          },
          py::arg("A"), py::arg("B"), py::arg("Q"), py::arg("R"))
      .def_property_readonly("solution",
                             [](const CareSolver& s) -> std::optional<Eigen::MatrixXd> {
                               if (!s.has_solution()) return std::nullopt;
                               return s.solution();
                             })
      .def_property_readonly("gain",
                             [](const CareSolver& s) -> std::optional<Eigen::MatrixXd> {
                               if (!s.has_solution()) return std::nullopt;
                               return s.gain();
                             })
      .def_property_readonly("info", [](const CareSolver& s) { return s.info(); })
      .def_property_readonly("has_solution", &CareSolver::has_solution)
      .def_property_readonly("options", &CareSolver::options)
      .def("closed_loop_abscissa",
           [](CareSolver& s) {
             if (!s.has_solution())
               throw std::invalid_argument(
                   "CareSolver.closed_loop_abscissa fails: no solution yet (call solve first)");
             return s.closed_loop_abscissa();
           })
      .def("reset", &CareSolver::reset);
}

}  // namespace cablerobot::bindings
