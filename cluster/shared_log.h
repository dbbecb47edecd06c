// The crash-safe evaluation log of a distributed run. Rank 0 opens it (opt::EvaluationLog) and is
// its only writer; the records it held when the run started are sent to every other rank, so that
// a rank replays a logged simulation instead of repeating it (what --resume means on one process),
// and no rank needs to see rank 0's file system. On one process it is the EvaluationLog itself.
// Rank 0 learns which records the other ranks reused (note_reused), so that --resume's audit draws
// from every record the run reused.
#pragma once

#include <optional>
#include <string>
#include <unordered_map>

#include "cluster/session.h"
#include "core/simulator.h"
#include "optimizer/evaluation_log.h"

namespace sadfor::cluster {

class SharedLog {
 public:
  /// Collective: every rank calls it. Rank 0 opens path as EvaluationLog(path, resume, base) does;
  /// when that fails, every rank throws opt::LogError with rank 0's message.
  SharedLog(const Session& session, const std::string& path, bool resume, const std::string& base_document = "{}");
  /// The same, rank 0 opening the file name in the directory open as dir_fd (see EvaluationLog).
  SharedLog(const Session& session, int dir_fd, const std::string& name, const std::string& path, bool resume,
            const std::string& base_document = "{}");

  /// Valid records found at open time (the same number on every rank).
  std::size_t size() const { return size_; }
  /// The logged result of input_document (compact JSON of the resolved input) as found at open
  /// time, or nothing. On rank 0 a record found is marked reused (EvaluationLog::find).
  std::optional<SimulationResult> find(const std::string& input_document) const;
  /// Rank 0: a rank replayed the record of key (EvaluationLog::mark_reused); elsewhere nothing.
  void note_reused(const std::string& key) const;
  /// The log itself on rank 0 (for --resume's audit, after the evaluations); nullptr elsewhere.
  opt::EvaluationLog* local() { return log_ ? &*log_ : nullptr; }
  /// True on the rank that writes (rank 0).
  bool writer() const { return log_.has_value(); }
  /// Appends a record made by EvaluationLog::record_line (rank 0 only; thread-safe). Throws
  /// std::logic_error on another rank.
  void append_line(const std::string& line);

 private:
  std::optional<opt::EvaluationLog> log_;
  std::unordered_map<std::string, SimulationResult> replay_;  ///< other ranks: input document -> result
  std::size_t size_ = 0;
};

/// The records of a log, one canonical record_line per distinct valid record, in file order: what
/// rank 0 sends. Exposed for testing.
std::string canonical_records(const opt::EvaluationLog& log);

}  // namespace sadfor::cluster
