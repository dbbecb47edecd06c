// Seeded multistart of the NLopt driver: several local runs per problem from reproducible start
// points, spread over the evaluator's threads with one nlopt::opt per run. The outcome depends on the
// seed only, never on the thread count: every run is deterministic and the best is chosen by a
// total order (feasibility, objective, violation, then problem and start index).
#pragma once

#include <atomic>
#include <cstdint>
#include <vector>

#include "optimizer/nlopt_driver.h"

namespace sadfor::opt {

struct BoxProblem {
  EvaluateFn f;
  std::size_t n_constraints = 0;
  std::vector<double> lower, upper;
};

struct MultistartSettings {
  NloptSettings nlopt;
  int starts = 4;           ///< runs per problem: start 0 at the centre of the box, the rest a seeded Latin hypercube
  std::uint64_t seed = 1;
  int threads = 0;          ///< evaluator threads (0 = all)
  const std::atomic<bool>* cancel = nullptr;
};

struct StartResult {
  std::size_t problem = 0, start = 0;
  std::vector<double> x0;
  NloptRun run;
  bool ran = false;  ///< false when cancelled before it started
};

/// Start points of one problem: the centre, then starts - 1 Latin-hypercube points (seed, problem).
std::vector<std::vector<double>> start_points(const BoxProblem& p, int starts, std::uint64_t seed, std::size_t problem_index);

/// Every (problem, start) pair, in (problem, start) order, with its start point and not yet run.
std::vector<StartResult> plan_starts(const std::vector<BoxProblem>& problems, const MultistartSettings& s);

/// Runs one planned start r of its problem with f (the problem's own f, or a stand-in that computes
/// the same function, e.g. on another MPI rank), exactly as multistart runs it.
void run_start(const EvaluateFn& f, const BoxProblem& p, StartResult& r, const MultistartSettings& s);

/// Runs every (problem, start) pair; results in (problem, start) order.
std::vector<StartResult> multistart(const std::vector<BoxProblem>& problems, const MultistartSettings& s);

/// Index of the best run that ran (see the order above); results.size() when none ran.
std::size_t best_start(const std::vector<StartResult>& results);

}  // namespace sadfor::opt
