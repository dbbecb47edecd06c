// Dotted key paths ("design.b_mm", "model.mu1") into JSON documents: the one reader and writer of
// such paths for study variables, uq inputs, the reliability requirement and the plausibility
// checks.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace sadfor::app {

/// The node at a dotted key path of a document, or nullptr when a part is empty, missing or runs
/// through a value that is not an object.
const nlohmann::json* find_key_path(const nlohmann::json& doc, const std::string& key);

/// Writes value at a dotted key path, creating the objects on the way. A path with an empty part,
/// or one that runs through a value that is not an object, is rejected at `where` (an InputError
/// "WHERE: value KEY: rule"); a path that find_key_path finds is always accepted.
void set_key_path(nlohmann::json& doc, const std::string& key, const nlohmann::json& value, const std::string& where);

}  // namespace sadfor::app
