// Bindings of the solvers layer: the CARE solvers (cablerobot.care re-exports them).
// CareOptions and CareInfo are bound from their field lists (for_each_field): attributes,
// keyword arguments, pickling (a dict by field name) and repr come from the same list.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <mutex>
#include <optional>
#include <string>
#include <type_traits>

#include "bindings.hpp"
#include "cablerobot/solvers/care.hpp"

namespace py = pybind11;

namespace cablerobot::bindings {

namespace {

using ConstRef = Eigen::Ref<const Eigen::MatrixXd>;

template <class T>
py::tuple field_names() {
  py::list names;
  T::for_each_field([&](const char* name, auto, const char*) { names.append(name); });
  return py::tuple(names);
}

template <class T>
py::dict to_dict(const T& value) {
  py::dict d;
  T::for_each_field(
      [&](const char* name, auto member, const char*) { d[name] = py::cast(value.*member); });
  return d;
}

// Sets the fields named in `d` (all of them when `complete`); unknown names are refused.
template <class T>
void set_from_dict(T& value, const py::dict& d, const std::string& where, bool complete) {
  std::size_t used = 0;
  T::for_each_field([&](const char* name, auto member, const char*) {
    using Field = std::decay_t<decltype(value.*member)>;
    if (!d.contains(name)) {
      if (complete) throw std::invalid_argument(where + " fails: missing field '" + name + "'");
      return;
    }
    try {
      value.*member = d[name].template cast<Field>();
    } catch (const py::cast_error&) {
      throw py::type_error(where + " fails: " + name + " has the wrong type, got " +
                           py::repr(d[name]).template cast<std::string>());
    }
    ++used;
  });
  if (used != d.size()) {
    const py::tuple known = field_names<T>();
    for (const auto& item : d) {
      const std::string key = py::str(item.first);
      bool found = false;
      for (const auto& k : known) found = found || k.cast<std::string>() == key;
      if (!found)
        throw py::type_error(where + " fails: unknown field '" + key +
                             "' (fields: " + py::str(known).cast<std::string>() + ")");
    }
  }
}

template <class T>
std::string repr(const T& value, const char* type) {
  std::string out = std::string(type) + "(";
  bool first = true;
  T::for_each_field([&](const char* name, auto member, const char*) {
    const py::object o = py::cast(value.*member);
    const bool is_enum = py::hasattr(o, "name") && !py::isinstance<py::float_>(o);
    out += (first ? "" : ", ") + std::string(name) + "=" +
           (is_enum ? py::str(o) : py::repr(o)).template cast<std::string>();
    first = false;
  });
  return out + ")";
}

template <class T>
void bind_fields(py::class_<T>& cls, const char* type) {
  T::for_each_field(
      [&](const char* name, auto member, const char* doc) { cls.def_readonly(name, member, doc); });
  cls.def_property_readonly_static(
      "fields", [](const py::object&) { return field_names<T>(); },
      "Names of the fields, in order.");
  cls.def("_asdict", &to_dict<T>, "The fields as a dict.");
  cls.def(py::pickle([](const T& v) { return to_dict(v); },
                     [type](const py::dict& d) {
                       T v;
                       set_from_dict(v, d, std::string(type) + ".__setstate__", true);
                       return v;
                     }));
  cls.def("__repr__", [type](const T& v) { return repr(v, type); });
  cls.def("__eq__", [](const T& a, const py::object& other) {
    if (!py::isinstance<T>(other)) return false;
    const T& b = other.cast<const T&>();
    bool equal = true;  // field by field; NaN (not computed) equals NaN
    T::for_each_field([&](const char*, auto member, const char*) {
      using Field = std::decay_t<decltype(a.*member)>;
      if constexpr (std::is_floating_point_v<Field>) {
        equal =
            equal && (a.*member == b.*member || (std::isnan(a.*member) && std::isnan(b.*member)));
      } else {
        equal = equal && a.*member == b.*member;
      }
    });
    return equal;
  });
}

// One solver shared by Python threads: every call releases the GIL and holds the solver's
// mutex while it reads or changes the solver, so concurrent calls are serialised (docs/care.md).
struct SharedCareSolver {
  explicit SharedCareSolver(const CareOptions& options) : solver(options) {}
  CareSolver solver;
  std::mutex mutex;

  template <class F>
  auto locked(F&& f) {
    py::gil_scoped_release release;
    std::lock_guard<std::mutex> lock(mutex);
    return f(solver);
  }
};

}  // namespace

void bind_solvers(py::module_& m) {
  py::register_exception<CareError>(m, "CareError", PyExc_RuntimeError);

  py::enum_<CareFallback>(m, "CareFallback", "Why a warm CARE solve fell back to the Schur method.")
      .value("none", CareFallback::kNone)
      .value("not_stabilising", CareFallback::kNotStabilising)
      .value("not_converged", CareFallback::kNotConverged)
      .value("lyapunov_failed", CareFallback::kLyapunovFailed);

  py::class_<CareOptions> options(m, "CareOptions",
                                  "Settings of the CARE solvers (keyword arguments: the fields).");
  options.def(py::init([](const py::kwargs& kwargs) {
    CareOptions o;
    set_from_dict(o, kwargs, "CareOptions", false);
    CareSolver check(o);  // validates
    return o;
  }));
  bind_fields(options, "CareOptions");

  py::class_<CareInfo> info(m, "CareInfo", "Diagnostics of one CARE solve.");
  info.def(py::init([](const py::kwargs& kwargs) {
    CareInfo i;
    set_from_dict(i, kwargs, "CareInfo", false);
    return i;
  }));
  bind_fields(info, "CareInfo");

  m.def(
      "solve_care",
      [](const ConstRef& A, const ConstRef& B, const ConstRef& Q, const ConstRef& R,
         const CareOptions& options, std::optional<Eigen::MatrixXd> E,
         std::optional<Eigen::MatrixXd> S) {
        CareInfo info;
        Eigen::MatrixXd X;
        {
          py::gil_scoped_release release;
          if (E || S) {
            const Eigen::MatrixXd none(0, 0);
            X = solve_generalized_care(A, B, Q, R, E ? *E : none, S ? *S : none, &info, options);
          } else {
            X = solve_care(A, B, Q, R, &info, options);
          }
        }
        return py::make_tuple(std::move(X), info);
      },
      py::arg("A"), py::arg("B"), py::arg("Q"), py::arg("R"), py::arg("options") = CareOptions{},
      py::arg("E") = py::none(), py::arg("S") = py::none(),
      "Schur-method CARE solve (generalised with E and/or S); returns (X, info).");

  py::class_<SharedCareSolver>(m, "CareSolver",
                               "Reusable warm-started CARE solver (calls serialised by a mutex).")
      .def(py::init<const CareOptions&>(), py::arg("options") = CareOptions{})
      .def(
          "solve",
          [](SharedCareSolver& s, const ConstRef& A, const ConstRef& B, const ConstRef& Q,
             const ConstRef& R, std::optional<Eigen::MatrixXd> X0) -> Eigen::MatrixXd {
            return s.locked([&](CareSolver& c) -> Eigen::MatrixXd {
              return X0 ? c.solve(A, B, Q, R, *X0) : c.solve(A, B, Q, R);
            });
          },
          py::arg("A"), py::arg("B"), py::arg("Q"), py::arg("R"), py::arg("X0") = py::none())
      .def(
          "solve_cold",
          [](SharedCareSolver& s, const ConstRef& A, const ConstRef& B, const ConstRef& Q,
             const ConstRef& R) -> Eigen::MatrixXd {
            return s.locked(
                [&](CareSolver& c) -> Eigen::MatrixXd { return c.solve_cold(A, B, Q, R); });
          },
          py::arg("A"), py::arg("B"), py::arg("Q"), py::arg("R"))
      .def_property_readonly("solution",
                             [](SharedCareSolver& s) {
                               return s.locked([](CareSolver& c) -> std::optional<Eigen::MatrixXd> {
                                 if (!c.has_solution()) return std::nullopt;
                                 return c.solution();
                               });
                             })
      .def_property_readonly("gain",
                             [](SharedCareSolver& s) {
                               return s.locked([](CareSolver& c) -> std::optional<Eigen::MatrixXd> {
                                 if (!c.has_solution()) return std::nullopt;
                                 return c.gain();
                               });
                             })
      .def_property_readonly(
          "info",
          [](SharedCareSolver& s) { return s.locked([](CareSolver& c) { return c.info(); }); })
      .def_property_readonly("has_solution",
                             [](SharedCareSolver& s) {
                               return s.locked([](CareSolver& c) { return c.has_solution(); });
                             })
      .def_property_readonly(
          "options",
          [](SharedCareSolver& s) { return s.locked([](CareSolver& c) { return c.options(); }); })
      .def("closed_loop_abscissa",
           [](SharedCareSolver& s) {
             return s.locked([](CareSolver& c) {
               if (!c.has_solution())
                 throw std::invalid_argument(
                     "CareSolver.closed_loop_abscissa fails: no solution yet (call solve first)");
               return c.closed_loop_abscissa();
             });
           })
      .def("reset", [](SharedCareSolver& s) { s.locked([](CareSolver& c) { c.reset(); }); });
}

}  // namespace cablerobot::bindings
