// Structural checks of the study and optimize documents; every failure is an InputError whose one
// line reads "WHERE: value V: RULE".
#pragma once

#include <atomic>
#include <cstdint>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace sadfor::app {

[[noreturn]] void reject(const std::string& where, const nlohmann::json& value, const std::string& rule);
/// The key path of key inside where: "WHERE.KEY", or "FILE: KEY" when where is a document's top
/// level "FILE:" (one form for every command's messages).
std::string child_path(const std::string& where, const std::string& key);
/// j[key]; "WHERE.KEY: value missing: required" ("FILE: KEY: ..." at the top level) when absent.
const nlohmann::json& required(const nlohmann::json& j, const std::string& key, const std::string& where);
/// A finite JSON number.
double finite_number(const nlohmann::json& j, const std::string& where);
/// j is an object with no key outside `keys`; an unknown key is named where.key, or "FILE: key"
/// when where is a document's top level "FILE:".
void only_keys(const nlohmann::json& j, const std::string& where, const std::set<std::string>& keys);

/// The top-level name of a study, optimize or uq file, checked at `where` ("FILE: name"): 1 to 200
/// letters, digits, '_', '-' and '.', with no ".." and no leading '.'. A study's name becomes its
/// output files' names, and every name heads one-line reports, progress lines and the CSV and
/// Markdown outputs, so none may carry a space, a separator or a control byte.
std::string checked_name(const nlohmann::json& name, const std::string& where);

/// A seed: a JSON integer from 0 to 2^64 - 1 ("must be a non-negative integer").
std::uint64_t seed_value(const nlohmann::json& j, const std::string& where);
/// A JSON integer in [lo, hi] ("must be an integer from LO to HI").
std::uint64_t integer_in(const nlohmann::json& j, const std::string& where, std::uint64_t lo, std::uint64_t hi);

/// The head every study, optimize and uq file shares: its name (checked_name), the title (the name
/// when absent) and the note ("" when absent), both strings.
struct DocumentHead {
  std::string name, title, note;
};
/// Reads the head of the document doc of file (messages "FILE: name", "FILE: title", "FILE: note").
DocumentHead document_head(const nlohmann::json& doc, const std::string& file);

/// A list of design values (a study variable's values, an optimize file's restitution or variants)
/// names each value once: a repeated one would run the same designs twice. The first entry equal
/// to an earlier one is rejected at "WHERE[i]" with the index it repeats. Numbers compare by value
/// (0.3 and 0.30, 1 and 1.0 are one value). O(n log n); a caller counts the work a list spans
/// (check_work_bound) before it calls this, so that a huge list is refused by its size. With cancel
/// (the interrupt flag), the flag is read every 4096 comparisons and, once set, ends the sort with
/// PlanningInterrupted (config_json.h): a million values take over a second to sort.
void distinct_values(const nlohmann::json& list, const std::string& where, const std::atomic<bool>* cancel = nullptr);

/// A closed, open or half-open interval of a number's range; why, when given, says where it comes
/// from. text() is the rule's one wording: "(0, 1e+08]", "[0, 1e+08] (a distance, m)".
struct NumberRange {
  NumberRange(double lower_, double upper_, bool lower_open_ = false, bool upper_open_ = false, std::string why_ = "")
      : lower(lower_), upper(upper_), lower_open(lower_open_), upper_open(upper_open_), why(std::move(why_)) {}
  double lower, upper;
  bool lower_open, upper_open;
  std::string why;
  std::string text() const;
};
/// A finite JSON number inside range ("must be a finite number", else "must be in RANGE").
double number_in(const nlohmann::json& j, const std::string& where, const NumberRange& range);

/// The ranges of requirement and reference values, wider than anything a run can produce (10000
/// revolutions at 100 rpm are 6000 s, at 3000 m/s 1.8e7 m) yet finite, so that every threshold, window
/// and hypervolume derived from them is a finite number in the outputs.
inline constexpr double kMaxDistanceM = 1e8;      ///< a distance, m
inline constexpr double kMaxCalibers = 1e8;       ///< a distance in calibres
inline constexpr double kMaxForceN = 1e6;         ///< a force, N
inline constexpr double kMaxSafetyMargin = 1e8;   ///< a ratio of distances (s_min over the requirement)

/// The one work bound of every command (study, optimize in each mode, uq, RBDO, tolerance checks):
/// the simulations a run may plan at its most, before anything is allocated or run.
inline constexpr std::size_t kMaxSimulations = 2000000;
/// Refuses at `where` (showing value) a run of `command` ("study", "optimization", ...) that may plan
/// more than limit (kMaxSimulations unless a test lowers it) simulations; product names the factors, e.g. "starts x max_evaluations
/// x scenarios x variants". One wording for every command.
void check_work_bound(const std::string& where, const nlohmann::json& value, const std::string& command, double simulations,
                      const std::string& product, std::size_t limit = kMaxSimulations);

/// A file's impact_laws at `where`: 1 to 3 distinct names, each case then running under each law
/// (model-form uncertainty; the names themselves are checked with the simulate input).
std::vector<std::string> impact_law_list(const nlohmann::json& laws, const std::string& where);

/// The name of a case run under an impact law of a file's impact_laws: "NAME [LAW]".
std::string case_under_law(const std::string& name, const std::string& law);

/// Writes src over dst: objects merge key by key (recursively); any other value replaces what dst
/// held, so a type mismatch is left for the simulate-input mapping to report with its key path.
void overlay(nlohmann::json& dst, const nlohmann::json& src);

}  // namespace sadfor::app
