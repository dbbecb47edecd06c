#include "app/doc_rules.h"

#include <cmath>

#include "app/config_json.h"

namespace sadfor::app {

void reject(const std::string& where, const nlohmann::json& value, const std::string& rule) {
  // A value is shown as far as a reader needs it to find it, never echoed whole.
  constexpr std::size_t kMax = 60;
  std::string text = value.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  if (text.size() > kMax) text = text.substr(0, kMax) + "...";
  throw InputError(where + ": value " + text + ": " + rule);
}

const nlohmann::json& required(const nlohmann::json& j, const std::string& key, const std::string& where) {
  if (!j.is_object() || !j.contains(key)) throw InputError(where + "." + key + ": value missing: required");
  return j.at(key);
}

double finite_number(const nlohmann::json& j, const std::string& where) {
  if (!j.is_number() || !std::isfinite(j.get<double>())) reject(where, j, "must be a finite number");
  return j.get<double>();
}

void only_keys(const nlohmann::json& j, const std::string& where, const std::set<std::string>& keys) {
  // "FILE:" is a document's top level: its keys read "FILE: key", nested ones "FILE: a.key".
  const bool top = !where.empty() && where.back() == ':';
  if (!j.is_object()) reject(top ? where.substr(0, where.size() - 1) : where, j, "must be an object");
  for (const auto& [k, v] : j.items())
    if (!keys.count(k)) reject(top ? where + " " + k : where + "." + k, v, "unknown key");
}

void overlay(nlohmann::json& dst, const nlohmann::json& src) {
  if (!src.is_object() || !dst.is_object()) {
    dst = src;
    return;
  }
  for (const auto& [k, v] : src.items()) overlay(dst[k], v);
}

std::string csv_text(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += (c == '\n' || c == '\r') ? ' ' : c;
  }
  return out + "\"";
}

}  // namespace sadfor::app
