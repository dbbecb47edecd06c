// Crash-safe record of finished evaluations: one JSON line per simulation, keyed by a hash of the
// model version and its resolved input, appended as soon as the simulation ends. A record carries
// its input (as a patch against a base document written once, in the log's first line) and a
// checksum, and is reused only for exactly that input under exactly this version. A study restarted
// with --resume streams the log (memory: an index of 24 bytes per record, never the log's text) and
// repeats no finished evaluation; since a record holds every number at full precision, the outputs
// written after a resume are identical to those of an uninterrupted run. The checksum detects
// accidental damage only; a sample of the records a run reused is re-run (audit) to refuse a forged
// log.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/simulator.h"
#include "optimizer/evaluator.h"

namespace sadfor::opt {

/// 64-bit FNV-1a hash (a fixed, documented function, so keys are stable across builds and machines).
std::uint64_t fnv1a64(std::string_view bytes);

/// The hash as 16 lower-case hex digits.
std::string key_hex(std::uint64_t h);

/// The model and record-format version that every evaluation key covers. Change it whenever the
/// physics or the result summary changes: records of another version then no longer match and are
/// run again instead of being reused.
inline constexpr std::string_view kModelVersion = "sadfor-0.1 model-2026-12-densities log-3";

/// The format of a log that starts with a header line {"format", "base", "check"} and stores each
/// record's input as an RFC 6902 JSON Patch against that base. A log without the header (the format
/// before it, "log-3", whose records carry the whole input) is still read, and continued in its own
/// format; a header of another format is refused.
inline constexpr std::string_view kLogFormat = "sadfor-evaluation-log-4";

/// The longest log line read on resume (a record is a few kilobytes); a longer line is skipped as
/// damaged without being held in memory.
inline constexpr std::size_t kMaxLogLineBytes = std::size_t{1} << 20;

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

/// What --resume's audit does: re-run a random sample of the records this run reused and compare.
struct AuditOptions {
  bool enabled = true;     ///< false only through the documented test hook (a synthesized log)
  std::uint64_t seed = 0;  ///< chooses the sample; reported so that an audit can be repeated
  EvaluatorOptions evaluator;
};

/// What the audits of a log did so far (the counts add up over its audit rounds). audited < sample
/// only when an audit was interrupted (cancel).
struct AuditReport {
  bool enabled = false;
  std::uint64_t seed = 0;
  std::size_t records = 0;  ///< distinct valid records in the log at open time
  std::size_t reused = 0;   ///< of them, distinct records this run reused (find, mark_reused)
  std::size_t sample = 0;   ///< per round max(8, ceil(1 % of the records reused since the last)), at most those
  std::size_t audited = 0;  ///< re-run and found bit-identical
};

/// Re-runs the evaluation of a resolved input document (compact JSON); throws when it cannot.
using Rerun = std::function<SimulationResult(const std::string& input_document)>;

class EvaluationLog {
 public:
  /// Opens (creating) the log at path, never through a symbolic link (O_NOFOLLOW) and only when it
  /// is a regular file with a single link, so the log cannot be pointed at another file. With
  /// resume, streams the records already there first, keeping only each valid record's place in the
  /// file; lines that do not parse (the torn last line of a killed run), lines longer than
  /// kMaxLogLineBytes, records of another kModelVersion and records whose checksum does not match
  /// their content are ignored, and a missing final newline is added so the next record starts on a
  /// line of its own. Without resume the file is truncated. base_document (compact JSON) is the base
  /// of a new log's record patches: the closer to the inputs, the shorter the records. Throws
  /// LogError naming the path when it cannot be opened or holds a header of another format.
  EvaluationLog(const std::string& path, bool resume, const std::string& base_document = "{}");
  /// The same for the file name in the directory open as dir_fd (the output directory opened at
  /// start, so that a later swap of its path redirects nothing); path names it in messages.
  EvaluationLog(int dir_fd, const std::string& name, const std::string& path, bool resume,
                const std::string& base_document = "{}");
  ~EvaluationLog();
  EvaluationLog(const EvaluationLog&) = delete;
  EvaluationLog& operator=(const EvaluationLog&) = delete;

  /// Number of distinct valid records found at open time.
  std::size_t size() const { return index_.size(); }

  /// The result recorded for input_document (compact JSON of the resolved input), read again from
  /// the file, or nothing: a record is reused only when its stored input equals input_document.
  /// A record returned is marked reused (the audit samples those). Thread-safe.
  std::optional<SimulationResult> find(const std::string& input_document) const;

  /// Marks the record of key (16 hex digits) reused: another rank replayed it from the records this
  /// log sent (for_each_record). Returns false when the log holds no record of key. Thread-safe.
  bool mark_reused(const std::string& key) const;

  /// Calls visit(input document, result) for each distinct valid record found at open time whose
  /// input is the one its key names (the records find can return), in file order.
  void for_each_record(const std::function<void(const std::string&, const SimulationResult&)>& visit) const;

  /// Re-runs a random sample of the records reused since the previous audit (max(8, ceil(1 %)) of
  /// them, all when fewer than 8; chosen by the first round's options.seed and the round) through rerun on
  /// options.evaluator's threads and compares each result with the logged one bit for bit. Records
  /// in the log that the run did not reuse are never drawn: they cannot dilute the sample. Throws
  /// LogError naming the first mismatching record in file order (its line, key and first differing
  /// field). Disabled, it re-runs nothing. Returns the counts of every round so far. Not to be called
  /// while another thread looks records up.
  AuditReport audit(const Rerun& rerun, const AuditOptions& options);

  /// Appends the record of input_document and r with one write(2) on an O_APPEND descriptor (a new
  /// log's header goes in the same write as its first record), so a killed process leaves whole
  /// lines plus at most one torn last line. Safe to call from several threads. Throws LogError when
  /// the write fails.
  void append(const std::string& input_document, const SimulationResult& r);

  /// A record {"key", "version", "input", "result", "check"} with the whole input, built without
  /// touching the file (pure, thread-safe): in a distributed run each rank builds the records of
  /// its own evaluations and rank 0 appends them.
  static std::string record_line(const std::string& input_document, const SimulationResult& r);
  /// The result of a record made by record_line. Throws on a malformed line.
  static SimulationResult result_of_line(const std::string& line);
  /// Appends a record made by record_line, as append does (one write(2), thread-safe), with its
  /// input as a patch against the base in a log of kLogFormat. Throws LogError when the line is not
  /// exactly one newline-terminated record or the write fails.
  void append_line(const std::string& line);

 private:
  /// Where a valid record is: its key, the offset and length of its line, and its line number.
  struct Entry {
    std::uint64_t key = 0;
    std::uint64_t offset = 0;
    std::uint32_t length = 0;
    std::uint32_t line = 0;
  };
  /// A record read again from the file: its input document and its result as JSON.
  struct Stored {
    std::string input;
    nlohmann::json result;
  };
  bool read_existing();
  void index_line(const std::string& line, std::uint64_t offset, std::uint32_t number);
  std::optional<Stored> read_record(const Entry& e) const;
  const Entry* entry_of(std::uint64_t key) const;
  void mark(const Entry& e) const;
  std::string disk_line(const std::string& record) const;

  std::string path_;
  int fd_ = -1;
  std::mutex mutex_;
  bool patched_ = true;       ///< records store a patch against base_ (kLogFormat), else the whole input
  bool header_due_ = false;   ///< the header is written with the first record
  nlohmann::json base_;
  std::vector<Entry> index_;  ///< sorted by key, one entry per key (its last valid record)
  /// Per entry of index_: kUnused, kReused (not yet in an audit round) or kConsidered.
  mutable std::vector<std::atomic<unsigned char>> use_;
  AuditReport audit_total_;
  std::uint64_t audit_rounds_ = 0;
};

}  // namespace sadfor::opt
