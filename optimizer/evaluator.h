// The one place where sadfor runs work in parallel: a oneTBB arena of a chosen size that calls a task
// for every index of a batch (pagmo's thread_bfe pattern). Tasks write into slots the caller
// preallocated, so results never depend on the thread count or on the order tasks finish in.
#pragma once

#include <atomic>
#include <cstddef>
#include <functional>

namespace sadfor::opt {

struct EvaluatorOptions {
  int threads = 0;  ///< worker threads; 0 = one per hardware thread
  /// When set and becoming true (for example from a SIGINT handler), no further task is started;
  /// tasks already running finish normally.
  const std::atomic<bool>* cancel = nullptr;
};

/// Number of threads `opt` resolves to (threads, or the hardware concurrency when 0).
int resolved_threads(const EvaluatorOptions& opt);

/// Calls task(i) once for every i in [0, n) unless cancelled first, on resolved_threads(opt) threads.
/// One index per task (each is a whole simulation, milliseconds long, so scheduling overhead is
/// negligible and load balance is best). task must be safe to call concurrently for different i.
/// Returns the number of tasks that ran. An exception from a task cancels the rest and is rethrown.
std::size_t for_each_index(std::size_t n, const EvaluatorOptions& opt, const std::function<void(std::size_t)>& task);

}  // namespace sadfor::opt
