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
#include "commands/common/logged_run.h"
#include "commands/common/progress.h"
#include "optimizer/evaluation_log.h"
#include "optimizer/multistart.h"
#include "optimizer/nsga2.h"
#include "commands/optimize/tolerance_check.h"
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
  ToleranceCheckOptions tolerance;                        ///< optimize mode without requirement.probability: the check of the chosen design
};

/// Reads and checks an optimize file. Throws InputError ("FILE: key.path: value V: rule"), and
/// PlanningInterrupted (io/config_json.h) once cancel is set while the file is parsed or its lists
/// compared.
OptimizeFile load_optimize_file(const std::string& path, const std::atomic<bool>* cancel = nullptr);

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
/// simulates and appends the result (thread-safe: the log is). With cancel, a run still in flight
/// when the flag is set is abandoned (SimulationCancelled, core/simulator.h): it is neither logged
/// nor returned.
opt::RobustPalletProblem::SimulateFn logged_simulate(opt::EvaluationLog& log, const std::atomic<bool>* cancel = nullptr);

/// Runs the file and writes DIR/best.json, DIR/best.input.json and DIR/history.csv (optimize), or
/// DIR/pareto.json, .csv, .md and the front's plot (pareto); best.json and pareto.json echo the
/// resolved input and sadfor's version. Every simulation is appended to DIR/evaluations.log.
/// Goes through run_logged; interrupted, only the log is written (--resume continues).
CommandResult run_optimize_command(const std::string& file, const std::string& out_dir, const LoggedRunOptions& opt);

}  // namespace sadfor::app
