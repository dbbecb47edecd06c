// `sadfor optimize FILE --out DIR`: robust optimization of the pallet geometry (b, lambda, L') for a
// calibre with NLopt (mode "optimize"), or the Pareto front of a sampled design space (mode
// "pareto"). The optimize-file schema is documented in README.md ("sadfor optimize"); this is the one
// place where it maps to the optimizer's value types.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cluster/session.h"
#include "commands/common/progress.h"
#include "optimizer/evaluation_log.h"
#include "optimizer/multistart.h"
#include "optimizer/nsga2.h"
#include "optimizer/robust_problem.h"

namespace sadfor::app {

/// pareto.epsilon: the epsilon-constraint sweep's levels and the NLopt budget per level.
struct EpsilonSettings {
  int levels = 6, starts = 2, max_evaluations = 30;
  std::uint64_t seed = 1;
};

struct OptimizeFile {
  std::string file, name, title, mode;  ///< mode "optimize" | "pareto"
  nlohmann::json doc;
  std::vector<std::string> variants;    ///< enumerated outside NLopt, one problem each
  std::vector<opt::RobustSpec> specs;   ///< one per variant
  opt::MultistartSettings settings;     ///< optimize mode
  std::string pareto_method = "sobol";  ///< pareto mode: "sobol" | "lhs"
  std::size_t pareto_samples = 0;
  std::uint64_t pareto_seed = 1;
  std::optional<opt::Nsga2Settings> nsga2;                ///< pareto mode: NSGA-II after the sample
  std::optional<EpsilonSettings> epsilon;                 ///< pareto mode: epsilon-constraint sweep after the sample
  std::array<std::optional<double>, 3> pareto_reference;  ///< hypervolume reference (safety_margin, max_distance_m, peak_force_N)
};

/// Reads and checks an optimize file. Throws InputError ("FILE: key.path: value V: rule").
OptimizeFile load_optimize_file(const std::string& path);

struct OptimizeOptions {
  int threads = 0;
  bool resume = false;   ///< reuse the simulations in DIR/evaluations.log (the runs then repeat exactly)
  bool restart = false;  ///< discard DIR/evaluations.log; without either, a non-empty log is refused
  bool progress = true;
  const std::atomic<bool>* cancel = nullptr;
  /// The process group (null: one process). Under MPI only mode "optimize" without a reliability
  /// requirement is distributed: its multistarts (cluster/distributed_multistart).
  const cluster::Session* session = nullptr;
};

/// The outcome of every evaluation of a multistart by (problem, x), recorded from several threads,
/// so that history.csv and best.json can show each evaluation's scenarios; an x met twice is the
/// same deterministic outcome (the first one is kept).
template <class Outcome>
class OutcomeMemo {
 public:
  explicit OutcomeMemo(std::size_t problems) : by_problem_(problems) {}
  void record(std::size_t problem, const std::vector<double>& x, Outcome o) {
    std::lock_guard<std::mutex> lk(mutex_);
    by_problem_[problem].emplace(x, std::move(o));
  }
  bool contains(std::size_t problem, const std::vector<double>& x) const { return by_problem_[problem].count(x) > 0; }
  const Outcome& at(std::size_t problem, const std::vector<double>& x) const { return by_problem_[problem].at(x); }

 private:
  std::mutex mutex_;
  std::vector<std::map<std::vector<double>, Outcome>> by_problem_;
};

/// The function NLopt minimises for problem `problem`: evaluate(x) gives the outcome, which is
/// recorded in memo, counted on progress and mapped to the optimizer's Evaluation by to_evaluation.
template <class Outcome, class Evaluate, class ToEvaluation>
opt::EvaluateFn memoised_objective(std::size_t problem, Evaluate evaluate, ToEvaluation to_evaluation, OutcomeMemo<Outcome>& memo,
                                   Progress& progress) {
  return [problem, evaluate, to_evaluation, &memo, &progress](const std::vector<double>& x) {
    Outcome o = evaluate(x);
    const opt::Evaluation e = to_evaluation(o);
    memo.record(problem, x, std::move(o));
    progress.tick();
    return e;
  };
}

/// "invalid" for a geometry that failed validation, else the run status's name.
std::string scenario_status(const opt::ScenarioOutcome& so);

/// best.json's and pareto.json's per-case objects: launch, status, s in metres and calibres, forces,
/// pass (armed inside the window and under the force limit) and the ready simulate document "input".
nlohmann::json outcome_cases(const opt::RobustPalletProblem& p, const opt::RobustOutcome& o, const std::vector<double>& x);

/// Adds the requirement's report of o to j: "constraints" (name, relation, value, limit,
/// normalized, satisfied), "active_constraint", min/max_distance_m and _calibers, the window and
/// the force limit.
void add_requirement_report(nlohmann::json& j, const opt::RobustPalletProblem& p, const opt::RobustOutcome& o);

/// A simulate function that returns the log's record of an input when there is one and otherwise
/// simulates and appends the result (thread-safe: the log is).
opt::RobustPalletProblem::SimulateFn logged_simulate(opt::EvaluationLog& log);

/// Runs the file and writes DIR/best.json, DIR/best.input.json and DIR/history.csv (optimize), or
/// DIR/pareto.json, .csv, .md and the front's plot (pareto); best.json and pareto.json echo the
/// resolved input and sadfor's version. Every simulation is appended to DIR/evaluations.log.
/// Returns 0, or 130 when interrupted (only the log is written then; --resume continues).
int run_optimize_command(const std::string& file, const std::string& out_dir, const OptimizeOptions& opt);

}  // namespace sadfor::app
