// The evaluator of a distributed run: task(i) for every index of a batch, shared dynamically among
// the ranks of a Session, each rank running its share on its own oneTBB arena (opt::for_each_index).
// Results are byte strings (a serialised simulation result), placed by index, and returned on every
// rank: all ranks then continue with the same data, so an algorithm with several batches (an
// optimizer's iterations, subset simulation's levels) takes the same path on every rank and its
// outputs do not depend on the number of ranks or threads.
//
// Scheduling: rank 0 hands out chunks of indices on request and computes chunks of its own between
// requests; each other rank keeps two requests outstanding, so its next chunk is already there when
// it finishes one. A slow design delays only the rank that has it. Every message goes by MPI_Isend
// and completes between evaluations: no rank waits for another to finish the evaluation it is
// busy with before it can go on.
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "cluster/session.h"
#include "optimizer/evaluator.h"

namespace sadfor::cluster {

struct MapResult {
  /// results[i] is task(i)'s string, or empty when index i never ran (a cancelled batch).
  std::vector<std::string> results;
  std::vector<bool> present;
  std::size_t ran = 0;  ///< indices that ran, over all ranks
  bool cancelled = false;
};

struct MapOptions {
  opt::EvaluatorOptions evaluator;  ///< threads per rank; cancel is read on rank 0 only
  /// Indices handed to another rank at a time; 0 = twice the rank's threads.
  std::size_t chunk = 0;
  /// true: every rank receives every result (an algorithm whose next batch depends on this one).
  /// false: only rank 0 does (a study, where only rank 0 writes); the other ranks then get the
  /// counts and the cancelled flag only, and empty results.
  bool results_on_every_rank = true;
  /// Requests each other rank keeps outstanding: 2 (the default) has the next chunk there when one
  /// ends; 1 suits long tasks (an optimizer start), where a prefetched one would wait on a busy rank.
  int requests_in_flight = 2;
};

/// What a running task may do besides returning its result: send rank 0 a message at once (a log
/// record of a finished simulation, so that a killed job loses nothing that finished). The messages
/// of one task reach on_emit before its result reaches on_result.
class TaskContext {
 public:
  virtual void emit(std::string bytes) = 0;
  /// Lets the rank serve the others' requests now (rank 0's main thread; a no-op elsewhere): a task
  /// that may run long without emitting (replaying a log) calls it between steps.
  virtual void poll() {}

 protected:
  ~TaskContext() = default;
};

/// Runs task(i) once for every i in [0, n) over the session (collective: every rank calls it with
/// the same n). on_result(i, s), if given, is called on rank 0 only, as results arrive, possibly
/// from several threads at once (it must be thread-safe): that is where the crash-safe log is
/// written, so that rank 0 stays its only writer. When rank 0's cancel flag becomes true, no further
/// chunk is handed out; chunks already running finish. An exception from a task on any rank stops
/// the handing out and is rethrown on every rank as std::runtime_error with its message; in one
/// process an opt::LogWriteError from on_result (the log could not be written) keeps its type.
MapResult distributed_map(const Session& session, std::size_t n, const std::function<std::string(std::size_t)>& task,
                          const MapOptions& options,
                          const std::function<void(std::size_t, const std::string&)>& on_result = {});

/// The same with a task that may emit messages while it runs: on_emit(bytes) is called on rank 0
/// only (possibly from several threads at once), for rank 0's own tasks as they emit and for the
/// other ranks' as their messages arrive. Rank 0 also answers the other ranks' requests whenever
/// one of its own tasks emits from its main thread, so a long task there does not idle them.
MapResult distributed_map(const Session& session, std::size_t n, const std::function<std::string(std::size_t, TaskContext&)>& task,
                          const MapOptions& options, const std::function<void(std::size_t, const std::string&)>& on_result,
                          const std::function<void(const std::string&)>& on_emit);

/// Packing of a batch's results for one broadcast: for each index a present flag and the bytes.
/// Exposed for testing; unpack throws std::invalid_argument on a malformed buffer.
std::string pack_results(const std::vector<std::string>& results, const std::vector<bool>& present);
void unpack_results(const std::string& buffer, std::vector<std::string>& results, std::vector<bool>& present);

}  // namespace sadfor::cluster
