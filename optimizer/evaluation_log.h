// Crash-safe record of finished evaluations: one JSON line per simulation, keyed by a hash of the
// model version and its resolved input, appended as soon as the simulation ends. A record carries
// its input and a checksum, and is reused only for exactly that input under exactly this version. A study restarted with --resume reads the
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

/// The model and record-format version that every evaluation key covers. Change it whenever the
/// physics or the result summary changes: records of another version then no longer match and are
/// run again instead of being reused.
inline constexpr std::string_view kModelVersion = "sadfor-0.1 model-2026-12-densities log-3";

/// The identity of one evaluation in the log and in evaluations.csv: key_hex(fnv1a64(kModelVersion,
/// a newline, the resolved input document as compact JSON)).
std::string evaluation_key(const std::string& input_document);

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

/// A record could not be appended (a full disk, a file-size limit, an I/O error): the log was
/// accepted, writing it failed.
class LogWriteError : public LogError {
 public:
  using LogError::LogError;
};

class EvaluationLog {
 public:
  /// Opens (creating) the log at path, never through a symbolic link (O_NOFOLLOW) and only when it
  /// is a regular file with a single link, so the log cannot be pointed at another file. With
  /// resume, reads the records already there first; lines that do not parse (the torn last line of
  /// a killed run), records of another kModelVersion and records whose key or checksum does not
  /// match their content are ignored, and a missing final newline is added so the next record
  /// starts on a line of its own. Without resume the file is truncated. Throws LogError naming the
  /// path when it cannot be opened.
  EvaluationLog(const std::string& path, bool resume);
  /// The same for the file name in the directory open as dir_fd (the output directory opened at
  /// start, so that a later swap of its path redirects nothing); path names it in messages.
  EvaluationLog(int dir_fd, const std::string& name, const std::string& path, bool resume);
  ~EvaluationLog();
  EvaluationLog(const EvaluationLog&) = delete;
  EvaluationLog& operator=(const EvaluationLog&) = delete;

  /// Number of valid records found at open time.
  std::size_t size() const { return finished_.size(); }

  /// The result recorded for input_document (compact JSON of the resolved input), or nullptr when
  /// there is none: a record is reused only when its stored input equals input_document.
  const SimulationResult* find(const std::string& input_document) const;

  /// Appends {"key", "version", "input", "result", "check"} and a newline with one write(2) on an
  /// O_APPEND descriptor, so a killed process leaves whole lines plus at most one torn last line.
  /// Safe to call from several threads. Throws LogError when the write fails.
  void append(const std::string& input_document, const SimulationResult& r);

  /// The record append writes, built without touching the file (pure, thread-safe): in a
  /// distributed run each rank builds the records of its own evaluations and rank 0 appends them.
  static std::string record_line(const std::string& input_document, const SimulationResult& r);
  /// The result of a record made by record_line. Throws on a malformed line.
  static SimulationResult result_of_line(const std::string& line);
  /// Appends a record made by record_line, as append does (one write(2), thread-safe). Throws
  /// LogError when the line is not exactly one newline-terminated line or the write fails.
  void append_line(const std::string& line);

 private:
  std::string path_;
  int fd_ = -1;
  std::mutex mutex_;
  struct Record {
    std::string input;  ///< compact JSON of the input the result belongs to
    SimulationResult result;
  };
  std::unordered_map<std::string, Record> finished_;
};

}  // namespace sadfor::opt
