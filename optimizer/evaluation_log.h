// Crash-safe record of finished evaluations: one JSON line per simulation, keyed by a hash of its
// resolved input, appended as soon as the simulation ends. A study restarted with --resume reads the
// log and repeats no finished evaluation; since a record holds every number at full precision, the
// outputs written after a resume are identical to those of an uninterrupted run.
#pragma once

#include <cstdint>
#include <mutex>
#include <stdexcept>
#include <string>
#include <string_view>
#include <unordered_map>

#include <nlohmann/json.hpp>

#include "core/simulator.h"

namespace sadfor::opt {

/// 64-bit FNV-1a hash (a fixed, documented function, so keys are stable across builds and machines).
std::uint64_t fnv1a64(std::string_view bytes);

/// The hash as 16 lower-case hex digits.
std::string key_hex(std::uint64_t h);

/// The summary of a result (everything except history and impact log) as a JSON object. Doubles
/// are written by nlohmann's shortest round-trip formatting, so summary_from_json restores them bit
/// for bit.
nlohmann::json summary_to_json(const SimulationResult& r);

/// Inverse of summary_to_json. Throws std::invalid_argument on a malformed or incomplete record.
SimulationResult summary_from_json(const nlohmann::json& j);

/// The status named by to_string(RunStatus); false when s names none.
bool parse_status(const std::string& s, RunStatus& out);

/// The log file cannot be opened or written. what() is one line naming the path and the reason.
class LogError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class EvaluationLog {
 public:
  /// Opens (creating) the log at path. With resume, reads the records already there first; lines
  /// that do not parse (the torn last line of a killed run) are ignored and a missing final newline
  /// is added so the next record starts on a line of its own. Without resume the file is truncated.
  /// Throws LogError naming the path when it cannot be opened.
  EvaluationLog(const std::string& path, bool resume);
  ~EvaluationLog();
  EvaluationLog(const EvaluationLog&) = delete;
  EvaluationLog& operator=(const EvaluationLog&) = delete;

  /// Records found at open time, by key.
  const std::unordered_map<std::string, SimulationResult>& finished() const { return finished_; }

  /// Appends {"key": key, "result": summary} and a newline with one write(2) on an O_APPEND
  /// descriptor, so a killed process leaves whole lines plus at most one torn last line. Safe to
  /// call from several threads. Throws LogError when the write fails.
  void append(const std::string& key, const SimulationResult& r);

 private:
  std::string path_;
  int fd_ = -1;
  std::mutex mutex_;
  std::unordered_map<std::string, SimulationResult> finished_;
};

}  // namespace sadfor::opt
