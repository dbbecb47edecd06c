#include "io/doc_rules.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "io/config_json.h"
#include "io/text_format.h"

namespace sadfor::app {

void reject(const std::string& where, const nlohmann::json& value, const std::string& rule) {
  // A value is shown as far as a reader needs it to find it, never echoed whole.
  throw InputError(where + ": value " + value_text(value) + ": " + rule);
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

namespace {

/// A count of simulations: exact below 1e15, else in the shortest round-trip form.
std::string format_count(double n) { return n < 1e15 ? std::to_string(static_cast<long long>(n)) : shortest(n); }

/// The order distinct_values sorts by: kind (number, string, boolean, anything else), then the
/// value; numbers by their double value, so that 1 and 1.0 are one value as for json's ==.
struct ValueOrder {
  const nlohmann::json& list;
  const std::vector<std::string>& other_text;  ///< dump() of the entries of the fourth kind
  static int kind(const nlohmann::json& v) { return v.is_number() ? 0 : v.is_string() ? 1 : v.is_boolean() ? 2 : 3; }
  /// -1, 0 or 1 as entry a sorts before, with or after entry b.
  int compare(std::size_t a, std::size_t b) const {
    const nlohmann::json &x = list[a], &y = list[b];
    const int kx = kind(x), ky = kind(y);
    if (kx != ky) return kx < ky ? -1 : 1;
    const auto three_way = [](const auto& p, const auto& q) { return p < q ? -1 : q < p ? 1 : 0; };
    switch (kx) {
      case 0: return three_way(x.get<double>(), y.get<double>());
      case 1: return three_way(x.get_ref<const std::string&>(), y.get_ref<const std::string&>());
      case 2: return three_way(x.get<bool>(), y.get<bool>());
      default: return three_way(other_text[a], other_text[b]);
    }
  }
};

}  // namespace

void distinct_values(const nlohmann::json& list, const std::string& where, const std::atomic<bool>* cancel) {
  if (!list.is_array()) return;
  // Sorted by value, then by index: each run of equal values lists its entries in file order, so
  // the first repeat of the file (the smallest index equal to an earlier entry) is the smallest
  // second member of a run, and the entry it repeats is that run's first. O(n log n).
  std::vector<std::string> other_text(list.size());
  for (std::size_t i = 0; i < list.size(); ++i)
    if (ValueOrder::kind(list[i]) == 3) other_text[i] = list[i].dump();
  const ValueOrder order{list, other_text};
  std::vector<std::size_t> index(list.size());
  for (std::size_t i = 0; i < index.size(); ++i) index[i] = i;
  std::size_t comparisons = 0;
  std::sort(index.begin(), index.end(), [&](std::size_t a, std::size_t b) {
    if (cancel != nullptr && (++comparisons & 4095u) == 0 && cancel->load(std::memory_order_relaxed)) throw PlanningInterrupted();
    const int c = order.compare(a, b);
    return c != 0 ? c < 0 : a < b;
  });
  std::size_t first = list.size(), repeated = 0;
  for (std::size_t k = 1; k < index.size(); ++k)
    if (order.compare(index[k - 1], index[k]) == 0 && (k < 2 || order.compare(index[k - 2], index[k]) != 0) && index[k] < first) {
      first = index[k];
      repeated = index[k - 1];
    }
  if (first == list.size()) return;
  // The list's own path without the file ("FILE: variables[0].values" -> "variables[0].values").
  const std::string name = where.substr(where.rfind(' ') == std::string::npos ? 0 : where.rfind(' ') + 1);
  reject(where + "[" + std::to_string(first) + "]", list[first],
         "repeats " + name + "[" + std::to_string(repeated) + "]: each value is listed once (a repeat would run the same designs twice)");
}

double number_in(const nlohmann::json& j, const std::string& where, const NumberRange& range) {
  const double v = finite_number(j, where);
  const bool above = range.lower_open ? v > range.lower : v >= range.lower;
  const bool below = range.upper_open ? v < range.upper : v <= range.upper;
  if (!above || !below) reject(where, j, "must be in " + range.text());
  return v;
}

std::string NumberRange::text() const {
  // An end computed from other values (s_req = min_calibers x caliber + margin) reads at 10
  // significant digits, in the shortest form that gives them back (30.4, 1e+08).
  const auto end = [](double v) { return shortest(std::strtod(num(v).c_str(), nullptr)); };
  return std::string(lower_open ? "(" : "[") + end(lower) + ", " + end(upper) + (upper_open ? ")" : "]") +
         (why.empty() ? "" : " (" + why + ")");
}

void check_work_bound(const std::string& where, const nlohmann::json& value, const std::string& command, double simulations,
                      const std::string& product, std::size_t limit) {
  if (simulations <= static_cast<double>(limit)) return;
  reject(where, value,
         "the " + command + " would plan " + format_count(simulations) + " simulations (" + product + "): at most " +
             std::to_string(limit) + " simulations are allowed in one run (docs/input.md, \"Work bound\")");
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
