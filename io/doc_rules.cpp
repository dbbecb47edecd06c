#include "io/doc_rules.h"

#include <algorithm>

#include <cmath>

#include "io/config_json.h"

namespace sadfor::app {

void reject(const std::string& where, const nlohmann::json& value, const std::string& rule) {
  // A value is shown as far as a reader needs it to find it, never echoed whole.
  constexpr std::size_t kMax = 60;
  std::string text = value.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  if (text.size() > kMax) text = text.substr(0, kMax) + "...";
  throw InputError(where + ": value " + text + ": " + rule);
}

const nlohmann::json& required(const nlohmann::json& j, const std::string& key, const std::string& where) {
  if (!j.is_object() || !j.contains(key)) throw InputError(child_path(where, key) + ": value missing: required");
  return j.at(key);
}

double finite_number(const nlohmann::json& j, const std::string& where) {
  if (!j.is_number() || !std::isfinite(j.get<double>())) reject(where, j, "must be a finite number");
  return j.get<double>();
}

std::string child_path(const std::string& where, const std::string& key) {
  // "FILE:" is a document's top level: its keys read "FILE: key", nested ones "FILE: a.key".
  const bool top = !where.empty() && where.back() == ':';
  return top ? where + " " + key : where + "." + key;
}

void only_keys(const nlohmann::json& j, const std::string& where, const std::set<std::string>& keys) {
  const bool top = !where.empty() && where.back() == ':';
  if (!j.is_object()) reject(top ? where.substr(0, where.size() - 1) : where, j, "must be an object");
  for (const auto& [k, v] : j.items())
    if (!keys.count(k)) reject(child_path(where, k), v, "unknown key");
}

std::string checked_name(const nlohmann::json& name, const std::string& where) {
  // NAME.svg.gp.err plus a temporary's suffix must fit in one file-name component (255 bytes).
  constexpr std::size_t kMaxLength = 200;
  const std::string s = name.is_string() ? name.get<std::string>() : std::string();
  const bool plain = !s.empty() && s.size() <= kMaxLength &&
                     s.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_.-") == std::string::npos &&
                     s.find("..") == std::string::npos && s.front() != '.';
  if (!plain)
    reject(where, name, "must be 1 to " + std::to_string(kMaxLength) +
                            " letters, digits, '_', '-', '.' (no '..', no leading '.'): it names output files and heads one-line reports");
  return s;
}

std::uint64_t seed_value(const nlohmann::json& j, const std::string& where) {
  if (!j.is_number_unsigned()) reject(where, j, "must be a non-negative integer");
  return j.get<std::uint64_t>();
}

std::uint64_t integer_in(const nlohmann::json& j, const std::string& where, std::uint64_t lo, std::uint64_t hi) {
  if (!j.is_number_unsigned() || j.get<std::uint64_t>() < lo || j.get<std::uint64_t>() > hi)
    reject(where, j, "must be an integer from " + std::to_string(lo) + " to " + std::to_string(hi));
  return j.get<std::uint64_t>();
}

DocumentHead document_head(const nlohmann::json& doc, const std::string& file) {
  DocumentHead head;
  head.name = checked_name(required(doc, "name", file + ":"), file + ": name");
  for (const char* k : {"title", "note"})
    if (doc.contains(k) && !doc.at(k).is_string()) reject(file + ": " + k, doc.at(k), "must be a string");
  head.title = doc.value("title", head.name);
  head.note = doc.value("note", std::string());
  return head;
}

void distinct_values(const nlohmann::json& list, const std::string& where) {
  if (!list.is_array()) return;
  // The list's own path without the file ("FILE: variables[0].values" -> "variables[0].values").
  const std::string name = where.substr(where.rfind(' ') == std::string::npos ? 0 : where.rfind(' ') + 1);
  for (std::size_t i = 1; i < list.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (list[i] == list[j])
        reject(where + "[" + std::to_string(i) + "]", list[i],
               "repeats " + name + "[" + std::to_string(j) + "]: each value is listed once (a repeat would run the same designs twice)");
}

std::vector<std::string> impact_law_list(const nlohmann::json& laws, const std::string& where) {
  if (!laws.is_array() || laws.empty() || laws.size() > 3) reject(where, laws, "must be an array of 1 to 3 impact laws (newton, paper, energetic)");
  std::vector<std::string> out;
  for (std::size_t i = 0; i < laws.size(); ++i) {
    const std::string wi = where + "[" + std::to_string(i) + "]";
    if (!laws[i].is_string()) reject(wi, laws[i], "must be the name of an impact law (newton, paper, energetic)");
    const std::string law = laws[i].get<std::string>();
    if (std::find(out.begin(), out.end(), law) != out.end()) reject(wi, laws[i], "impact law listed twice");
    out.push_back(law);
  }
  return out;
}

std::string case_under_law(const std::string& name, const std::string& law) { return name + " [" + law + "]"; }

void overlay(nlohmann::json& dst, const nlohmann::json& src) {
  if (!src.is_object() || !dst.is_object()) {
    dst = src;
    return;
  }
  for (const auto& [k, v] : src.items()) overlay(dst[k], v);
}

}  // namespace sadfor::app
