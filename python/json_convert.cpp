#include "python/json_convert.h"

#include "io/bounded_json.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace py = pybind11;

namespace sadfor::python {

namespace {

nlohmann::json integer_json(py::handle object) {
  // Python ints are unbounded; JSON files hold int64 or uint64 (nlohmann's number types).
  int overflow = 0;
  const long long v = PyLong_AsLongLongAndOverflow(object.ptr(), &overflow);
  if (overflow == 0) {
    if (v == -1 && PyErr_Occurred()) throw py::error_already_set();
    return nlohmann::json(static_cast<std::int64_t>(v));
  }
  const unsigned long long u = PyLong_AsUnsignedLongLong(object.ptr());
  if (u == static_cast<unsigned long long>(-1) && PyErr_Occurred()) {
    PyErr_Clear();
    return nlohmann::json(PyLong_AsDouble(object.ptr()));
  }
  return nlohmann::json(static_cast<std::uint64_t>(u));
}

}  // namespace

namespace {

nlohmann::json to_json_at(py::handle object, const std::string& path, std::size_t depth);

/// A str as UTF-8; one that holds a lone surrogate has none, and no JSON file can hold it.
std::string utf8_of(py::handle text, const std::string& path) {
  Py_ssize_t size = 0;
  const char* bytes = PyUnicode_AsUTF8AndSize(text.ptr(), &size);
  if (bytes == nullptr) {
    PyErr_Clear();
    throw std::invalid_argument((path.empty() ? std::string("document") : path) +
                                ": a str that is not valid Unicode (a lone surrogate), which no JSON document can hold");
  }
  return std::string(bytes, static_cast<std::size_t>(size));
}

}  // namespace

nlohmann::json to_json(py::handle object, const std::string& path) { return to_json_at(object, path, 0); }

namespace {

// A document nests at most kInputLimits.max_depth deep, as a file must (io/bounded_json.h): a deeper
// or self-referential container is refused instead of exhausting the stack.
nlohmann::json to_json_at(py::handle object, const std::string& path, std::size_t depth) {
  if (depth > app::kInputLimits.max_depth)
    throw std::invalid_argument((path.empty() ? std::string("document") : path) + ": nested deeper than " +
                                std::to_string(app::kInputLimits.max_depth) + " levels (or a container that holds itself)");
  if (object.is_none()) return nullptr;
  if (py::isinstance<py::bool_>(object)) return object.cast<bool>();
  if (py::isinstance<py::int_>(object)) return integer_json(object);
  if (py::isinstance<py::float_>(object)) return object.cast<double>();
  if (py::isinstance<py::str>(object)) return utf8_of(object, path);
  if (py::isinstance<py::dict>(object)) {
    nlohmann::json out = nlohmann::json::object();
    for (const auto& [key, value] : object.cast<py::dict>()) {
      if (!py::isinstance<py::str>(key))
        throw std::invalid_argument((path.empty() ? std::string("document") : path) + ": key " + py::repr(key).cast<std::string>() +
                                    " is not a str");
      const std::string k = utf8_of(key, path);
      out[k] = to_json_at(value, path.empty() ? k : path + "." + k, depth + 1);
    }
    return out;
  }
  if (py::isinstance<py::list>(object) || py::isinstance<py::tuple>(object)) {
    nlohmann::json out = nlohmann::json::array();
    std::size_t i = 0;
    for (const auto& item : object) out.push_back(to_json_at(item, path + "[" + std::to_string(i++) + "]", depth + 1));
    return out;
  }
  // numpy's scalars: an integer type has __index__, a floating one __float__ (numpy.bool_ has neither
  // as an int, and is taken as a bool through __bool__ only when it is numpy's).
  // numpy's scalars and arrays (a 0-d array included) become the Python values tolist() gives,
  // which keep a float32 exact and a bool a bool.
  if (py::hasattr(object, "dtype") && py::hasattr(object, "tolist"))
    return to_json_at(object.attr("tolist")(), path, depth + 1);
  if (py::hasattr(object, "__index__")) return integer_json(object.attr("__index__")());
  if (py::hasattr(object, "__float__")) return object.attr("__float__")().cast<double>();
  if (py::hasattr(object, "tolist")) return to_json_at(object.attr("tolist")(), path, depth + 1);
  throw std::invalid_argument((path.empty() ? std::string("document") : path) + ": a " +
                              py::str(py::type::handle_of(object).attr("__name__")).cast<std::string>() +
                              " is not a JSON value (dict, list, str, int, float, bool or None)");
}

}  // namespace

py::object from_json(const nlohmann::json& value) {
  switch (value.type()) {
    case nlohmann::json::value_t::null: return py::none();
    case nlohmann::json::value_t::boolean: return py::bool_(value.get<bool>());
    case nlohmann::json::value_t::number_integer: return py::int_(value.get<std::int64_t>());
    case nlohmann::json::value_t::number_unsigned: return py::int_(value.get<std::uint64_t>());
    case nlohmann::json::value_t::number_float: {
      // The command line prints a non-finite number as null (nlohmann's dump): so does this.
      const double v = value.get<double>();
      return std::isfinite(v) ? py::object(py::float_(v)) : py::object(py::none());
    }
    case nlohmann::json::value_t::string: return py::str(value.get_ref<const std::string&>());
    case nlohmann::json::value_t::array: {
      py::list out;
      for (const auto& item : value) out.append(from_json(item));
      return out;
    }
    case nlohmann::json::value_t::object: {
      py::dict out;
      for (const auto& [k, v] : value.items()) out[py::str(k)] = from_json(v);
      return out;
    }
    default: return py::none();  // binary and discarded values: never in a document or a result
  }
}

}  // namespace sadfor::python
