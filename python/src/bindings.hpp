// Helpers both extensions of the Python package share: NumPy views on C++ buffers, the checked
// conversion of action arrays, and the config load of a `config` argument (a path or a dict)
// with `overrides` (a dict of dotted keys). Header-only so that each extension compiles its own.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "python/src/overrides.hpp"
#include "services/sim/json_reader.hpp"

namespace isac::python {

namespace py = pybind11;

// A read-only NumPy view of `data` with `shape` (C order), kept alive by `owner`; with `copy`,
// an independent, writable copy instead.
template <typename T>
py::array view_of(const T* data, const std::vector<py::ssize_t>& shape, py::handle owner, bool copy) {
  py::array_t<T> view(shape, data, owner);
  if (copy) return py::array_t<T>(view.attr("copy")());
  view.attr("flags").attr("writeable") = false;
  return view;
}

// "(3, 5)" for an array's shape.
inline std::string shape_text(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

// "(64, 5)" for an expected shape.
inline std::string shape_text(const std::vector<py::ssize_t>& shape) {
  std::string s = "(";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + (shape.size() == 1 ? ",)" : ")");
}

// `value` as a C-ordered array of T with exactly `shape`; `kinds` are the NumPy dtype kinds
// accepted ("iu" for integers, "fiu" for numbers). Throws ValueError naming `what` otherwise.
template <typename T>
py::array_t<T, py::array::c_style> checked_array(py::handle value, const char* what,
                                                 const std::vector<py::ssize_t>& shape, const std::string& kinds) {
  py::array a = py::module_::import("numpy").attr("asarray")(value);
  const char kind = a.dtype().kind();
  if (kinds.find(kind) == std::string::npos) {
    throw py::value_error(std::string("step: ") + what + " has dtype " + std::string(py::str(a.dtype())) +
                          ": expected " + (kinds == "iu" ? "an integer" : "a numeric") + " array");
  }
  bool same = a.ndim() == static_cast<py::ssize_t>(shape.size());
  for (size_t i = 0; same && i < shape.size(); ++i) same = a.shape(static_cast<py::ssize_t>(i)) == shape[i];
  if (!same) {
    throw py::value_error(std::string("step: ") + what + " has shape " + shape_text(a) + ": expected " +
                          shape_text(shape));
  }
  const py::ssize_t size = a.dtype().itemsize(), room = static_cast<py::ssize_t>(sizeof(T));
  if (kind != 'f' && std::is_integral_v<T> && (kind == 'i' ? size > room : size >= room)) {
    // Integers outside T's range would wrap: refuse them by value first (int32 and narrower
    // cannot be outside; only uint32, int64 and uint64 are read).
    py::module_ np = py::module_::import("numpy");
    if (a.size() > 0 && (py::int_(np.attr("min")(a)).cast<long long>() < -2147483648LL ||
                         py::int_(np.attr("max")(a)).cast<long long>() > 2147483647LL)) {
      throw py::value_error(std::string("step: ") + what + " holds values beyond 32-bit integers");
    }
  }
  return py::array_t<T, py::array::c_style | py::array::forcecast>::ensure(a);
}

// The JSON document of a `config` argument: a path (str or os.PathLike) or a dict. `origin`
// is set to the path, or "config" for a dict.
inline nlohmann::json config_document(py::handle config, std::string& origin) {
  py::module_ json = py::module_::import("json");
  if (py::isinstance<py::dict>(config)) {
    origin = "config";
    return nlohmann::json::parse(py::str(json.attr("dumps")(config)).cast<std::string>());
  }
  origin = py::str(py::module_::import("os").attr("fspath")(config)).cast<std::string>();
  return sim::read_json_file(origin);
}

// The dotted-key overrides of a dict (None: none).
inline std::vector<Override> overrides_of(py::handle overrides) {
  std::vector<Override> out;
  if (overrides.is_none()) return out;
  py::module_ json = py::module_::import("json");
  for (auto [key, value] : py::dict(py::reinterpret_borrow<py::object>(overrides))) {
    if (!py::isinstance<py::str>(key)) throw py::value_error("overrides: keys must be dotted config keys (str)");
    out.emplace_back(key.cast<std::string>(),
                     nlohmann::json::parse(py::str(json.attr("dumps")(value)).cast<std::string>()));
  }
  return out;
}

}  // namespace isac::python
