// Value classes of the bindings generated from one field list per type: the attributes, a
// keyword constructor, __repr__, ==, pickling and the names (`_fields`) all come from the
// list given to bind_value, so that they cannot disagree (docs/architecture.md, "One
// definition of each concept").
#pragma once

#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Eigen/Core>
#include <stdexcept>
#include <string>
#include <tuple>
#include <type_traits>
#include <utility>

namespace cablerobot::bindings {

/// One field of a value class: its Python name, the member, its docstring.
template <class T, class M>
struct Field {
  const char* name;
  M T::*member;
  const char* doc;
};

template <class T, class M>
constexpr Field<T, M> field(const char* name, M T::*member, const char* doc) {
  return {name, member, doc};
}

/// Sets `member` from a Python value: the value itself (cast), or for a bound value class a
/// dict of its fields and for a bound enum its name (what _asdict() and JSON give back), so
/// that a value read back from a file or a pickled _asdict() needs no hand-written mapping.
template <class M>
void assign(M& member, const pybind11::handle& value, const std::string& where) {
  namespace py = pybind11;
  if (const auto* info = py::detail::get_type_info(typeid(M))) {
    const py::handle type(reinterpret_cast<PyObject*>(info->type));
    if (py::isinstance<py::dict>(value)) {
      member = type(**py::reinterpret_borrow<py::dict>(value)).template cast<M>();
      return;
    }
    if constexpr (std::is_enum_v<M>) {
      if (py::isinstance<py::str>(value)) {
        const py::dict members = type.attr("__members__");
        if (!members.contains(value))
          throw std::invalid_argument(where + " must be one of " +
                                      std::string(py::str(py::list(members.attr("keys")()))) +
                                      ", got " + std::string(py::repr(value)));
        member = members[value].template cast<M>();
        return;
      }
    }
  }
  try {
    member = value.cast<M>();
  } catch (const py::cast_error&) {
    throw std::invalid_argument(where + " has the wrong type: got " + std::string(py::repr(value)) +
                                " (" + std::string(py::str(value.get_type().attr("__name__"))) +
                                ")");
  }
}

/// T() with the fields that `values` names set from it.
template <class T, class... M>
T from_dict(const pybind11::dict& values, const std::tuple<Field<T, M>...>& fields,
            const std::string& type_name = "value") {
  T value;
  std::apply(
      [&](const auto&... f) {
        ((values.contains(f.name) ? assign(value.*(f.member), values[f.name],
                                           type_name + " fails: field '" + f.name + "'")
                                  : void()),
         ...);
      },
      fields);
  return value;
}

template <class T, class... M>
std::string field_names(const std::tuple<Field<T, M>...>& fields) {
  std::string names;
  std::apply(
      [&](const auto&... f) {
        ((names += (names.empty() ? "" : ", ") + std::string(f.name)), ...);
      },
      fields);
  return names;
}

template <class V, class = void>
struct HasEquality : std::false_type {};
template <class V>
struct HasEquality<V, std::void_t<decltype(std::declval<const V&>() == std::declval<const V&>())>>
    : std::true_type {};

/// Field equality: element-wise for Eigen arrays, operator== where it exists, else Python's ==
/// (the bound value classes inside value classes).
template <class V>
bool same(const V& a, const V& b) {
  if constexpr (std::is_base_of_v<Eigen::DenseBase<V>, V>) {
    return a.rows() == b.rows() && a.cols() == b.cols() && (a.array() == b.array()).all();
  } else if constexpr (HasEquality<V>::value) {
    return a == b;
  } else {
    return pybind11::cast(a).equal(pybind11::cast(b));
  }
}

/// Binds T as a Python class `name` with the given fields (a std::tuple of Field). Read-only
/// attributes unless `writable`; T() gives the defaults, keywords set fields by name.
template <class T, class... M>
pybind11::class_<T> bind_value(pybind11::handle scope, const char* name, const char* doc,
                               const std::tuple<Field<T, M>...>& fields, bool writable = false) {
  namespace py = pybind11;
  py::class_<T> cls(scope, name, doc);
  cls.def(py::init([fields, name](const py::kwargs& kwargs) {
            for (const auto& item : kwargs) {
              const std::string key = py::str(item.first);
              bool found = false;
              std::apply([&](const auto&... f) { ((found = found || key == f.name), ...); },
                         fields);
              if (!found)
                throw std::invalid_argument(std::string(name) + " fails: unknown field '" + key +
                                            "', expected one of " + field_names(fields));
            }
            return from_dict<T>(kwargs, fields, name);
          }),
          "Keyword arguments set the fields by name; the others keep their defaults.");
  std::apply(
      [&](const auto&... f) {
        if (writable) {
          (cls.def_readwrite(f.name, f.member, f.doc), ...);
        } else {
          (cls.def_readonly(f.name, f.member, f.doc), ...);
        }
      },
      fields);
  py::tuple names(sizeof...(M));
  std::size_t k = 0;
  std::apply([&](const auto&... f) { ((names[k++] = py::str(f.name)), ...); }, fields);
  cls.attr("_fields") = names;
  // Iterable in field order, like a named tuple (`torques, tensions = ...`).
  cls.def("__iter__", [fields](const T& value) {
    py::list items;
    std::apply([&](const auto&... f) { (items.append(py::cast(value.*(f.member))), ...); }, fields);
    return py::iter(items);
  });
  // Readable as a mapping by field name too (`value["field"]`, keys(), _asdict()), so that
  // code written against the former dicts keeps working.
  cls.def("keys", [names](const T&) { return names; });
  cls.def("__getitem__",
          [class_name = std::string(name)](const py::object& self, const std::string& key) {
            const py::tuple fields_of = self.attr("_fields");
            for (const auto& f : fields_of)
              if (f.cast<std::string>() == key) return self.attr(key.c_str());
            throw py::key_error(class_name + " has no field '" + key + "'");
          });
  cls.def("_asdict", [fields](const T& value) {
    py::dict d;
    std::apply([&](const auto&... f) { ((d[f.name] = py::cast(value.*(f.member))), ...); }, fields);
    return d;
  });
  const std::string class_name = name;
  cls.def("__repr__", [fields, class_name](const T& value) {
    std::string text = class_name + "(";
    bool first = true;
    std::apply(
        [&](const auto&... f) {
          ((text += (first ? "" : ", ") + std::string(f.name) + "=" +
                    std::string(py::repr(py::cast(value.*(f.member)))),
            first = false),
           ...);
        },
        fields);
    return text + ")";
  });
  cls.def("__eq__", [fields](const py::object& self, const py::object& other) {
    // Equal to a dict with the same fields and values too (the former dicts).
    if (py::isinstance<py::dict>(other)) return self.attr("_asdict")().equal(other);
    if (!py::isinstance<T>(other)) return false;
    const T& a = self.cast<const T&>();
    const T& b = other.cast<const T&>();
    bool equal = true;
    std::apply(
        [&](const auto&... f) { ((equal = equal && same(a.*(f.member), b.*(f.member))), ...); },
        fields);
    return equal;
  });
  cls.attr("__hash__") = py::none();
  cls.def(py::pickle([](const py::object& self) { return self.attr("_asdict")(); },
                     [fields, class_name](const py::dict& state) {
                       return from_dict<T>(state, fields, class_name);
                     }));
  return cls;
}

}  // namespace cablerobot::bindings
