// The multistart of opt::multistart over the ranks of a session: one task per (problem, start),
// handed to whichever rank is free (one start at a time), each start one NLopt run on that rank.
// A run is deterministic given its start point and seed, so every StartResult equals
// opt::multistart's whatever the number of ranks and threads, and so does the best start
// (opt::best_start: a total order ending in the start index, never the order of arrival).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "cluster/distributed_map.h"
#include "optimizer/multistart.h"

namespace sadfor::cluster {

/// The function a start evaluates, for problem `problem`, bound to the running task's context (so
/// that it can send rank 0 the log record of every simulation it runs, as it runs it).
using EvaluateFactory = std::function<opt::EvaluateFn(std::size_t problem, TaskContext& ctx)>;

/// Runs every planned start (opt::plan_starts) of problems (their bounds and constraint counts;
/// their f is not used) with make_f's functions. Collective. On rank 0: the results in (problem,
/// start) order, a start that never ran (interrupted) with ran = false; on_emit as in
/// distributed_map, on_start(i, result) as each start's result arrives. Other ranks: an empty vector.
std::vector<opt::StartResult> distributed_multistart(const Session& session, const std::vector<opt::BoxProblem>& problems,
                                                     const opt::MultistartSettings& s, const EvaluateFactory& make_f,
                                                     const std::function<void(const std::string&)>& on_emit,
                                                     const std::function<void(std::size_t, const opt::StartResult&)>& on_start = {});

/// A StartResult as bytes and back, every double bit for bit. Exposed for testing; unpack throws
/// std::invalid_argument on a malformed buffer.
std::string pack_start(const opt::StartResult& r);
opt::StartResult unpack_start(const std::string& bytes);

}  // namespace sadfor::cluster
