// The JSON reader for every document a user hands to sadfor (simulate inputs, study and optimize
// files, --set values). Hostile input must end in one error line, never in a crash or a stall, so
// the limits are enforced by the parser itself while it reads: the document's size, the nesting
// depth (nlohmann::json recurses when it dumps or compares, so a deep document would overflow the
// stack later), the length of keys and strings, and duplicate keys (which nlohmann would silently
// resolve to the last one). It is an event (SAX) parser without nlohmann's parser callback, whose
// bookkeeping rescans a container at every nested object's end and so makes parsing quadratic.
#pragma once

#include <atomic>
#include <cstddef>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace sadfor::app {

struct JsonLimits {
  std::size_t max_bytes = 16u << 20;   ///< a whole document (the largest committed study is about 10 kB)
  std::size_t max_depth = 64;          ///< nested arrays and objects (the schemas need at most 6)
  std::size_t max_key_bytes = 256;     ///< one object key
  std::size_t max_string_bytes = 65536;  ///< one string value (notes and titles are prose)
};

/// The limits of every user document.
inline constexpr JsonLimits kInputLimits{};

enum class JsonOutcome {
  Ok,
  Syntax,  ///< not JSON (malformed, truncated, empty)
  Limit,   ///< JSON that breaks a limit, a duplicate key, or a number outside the range of a double
  Interrupted,  ///< the cancel flag was seen set while parsing
};

struct JsonParse {
  JsonOutcome outcome = JsonOutcome::Ok;
  nlohmann::json value;
  /// When not Ok: the key path of the offending value ("" at the top, "design.b_mm", "rows[2].no"),
  /// and the message's "value V: rule" part (or, for Syntax, nlohmann's description with the byte).
  std::string path, detail;
  std::size_t byte = 0;  ///< the offset at which the parser stopped
};

/// Parses text under limits. Never throws for bad input. With cancel (the interrupt flag), the
/// flag is read every 1024 parser events, and once it is set the parse stops as Interrupted: a
/// document of 16 MiB takes about a second to parse.
JsonParse parse_bounded_json(std::string_view text, const JsonLimits& limits = kInputLimits, const std::atomic<bool>* cancel = nullptr);

/// Parses text and throws InputError "WHERE: PATH: value V: rule" (or "WHERE: malformed JSON at byte
/// N: ...") unless it is an acceptable JSON document; PlanningInterrupted (config_json.h) when
/// cancel stopped it.
nlohmann::json parse_document(std::string_view text, const std::string& where, const JsonLimits& limits = kInputLimits,
                              const std::atomic<bool>* cancel = nullptr);

/// Reads and parses a file: it must be a regular file of at most limits.max_bytes, not empty.
/// Throws InputError naming the file, PlanningInterrupted when cancel stopped it.
nlohmann::json read_document_file(const std::string& path, const JsonLimits& limits = kInputLimits,
                                  const std::atomic<bool>* cancel = nullptr);

}  // namespace sadfor::app
