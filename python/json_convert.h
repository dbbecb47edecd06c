// Python objects to and from nlohmann::json, so that a dict given to the module is the same document
// as the JSON file the command line reads, and a result is the same object it prints: a float is a
// double both ways (no text round trip), an int stays an integer, a bool a boolean.
#pragma once

#include <nlohmann/json.hpp>
#include <pybind11/pybind11.h>

namespace sadfor::python {

/// dict, list, tuple, str, int, float, bool and None (and numpy scalars, through __index__ and
/// __float__). Throws std::invalid_argument naming the offending path for anything else, and for a
/// dict key that is not a str.
nlohmann::json to_json(pybind11::handle object, const std::string& path = "");

/// The Python value of a JSON value: dict, list, str, int, float, bool or None; a non-finite double is
/// None, as the command line prints it (null).
pybind11::object from_json(const nlohmann::json& value);

}  // namespace sadfor::python
