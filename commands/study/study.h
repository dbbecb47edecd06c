// Study files: a design space (rows, listed or gridded variables, sampled variables), named launch
// cases and a sampling, expanded into the list of simulations `sadfor study` runs. The JSON schema is
// documented in README.md ("sadfor study"); this is the one place where a study document maps to
// simulation inputs (through config_json's mapping of each resolved simulate document).
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cluster/session.h"
#include "core/simulator.h"
#include "io/safe_output.h"

namespace sadfor::app {

/// One design variable. Listed (values) and gridded (min, max, count) variables span a full grid;
/// sampled ones (min, max only) are drawn by the study's sampling method.
struct StudyVariable {
  std::string key;                    ///< dotted path into the simulate document, e.g. design.lambda_deg
  std::vector<nlohmann::json> values;  ///< grid levels (listed or linspace(min, max, count)); empty when sampled
  bool sampled = false;
  double min = 0, max = 0;
};

struct StudyCase {
  std::string name;
  nlohmann::json launch;  ///< LaunchConditions fields (spin_rpm, muzzle_velocity_mps, caliber_mm)
};

/// One simulation of the study: design `design` under case `case_index`.
struct StudyEvaluation {
  std::size_t design = 0, case_index = 0;
  SimulationInput input;
  std::string key;  ///< opt::evaluation_key(resolved input document): identity in the evaluation log
};

/// A study's optional requirement (the optimize file's, as a filter): a run passes when it arms
/// (status armed) inside [min_calibers d + margin_m, max_calibers d] and its peak force is at most
/// max_force_N; max_calibers and max_force_N 0 mean no limit.
struct StudyRequirement {
  double min_calibers = 400, margin_m = 0, max_calibers = 0, max_force_N = 0;
  std::string force = "Pn";  ///< "Pn", "F12", "F23" or "largest"
  double peak_force_N(const SimulationResult& r) const;
  /// "" when r passes, else the first rule it breaks ("not armed", "below", "beyond", "force").
  std::string failure(const SimulationResult& r, double caliber_mm) const;
};

struct StudyPlan {
  std::string file, name, title, layout;  ///< layout: "list" | "designs" | "variants" | "cases"
  nlohmann::json doc;                     ///< the study document, rows_from resolved
  std::vector<StudyVariable> variables;
  std::vector<StudyCase> cases;
  std::string sampling = "grid";          ///< "grid" | "lhs" | "sobol"
  std::size_t samples = 0;
  std::uint64_t seed = 0;
  std::optional<StudyRequirement> requirement;
  std::size_t designs = 0;
  /// Per design: the row number ("no" of its row, or 0 when the study has no rows) and the value
  /// of every variable, by key.
  std::vector<int> design_row;
  std::vector<nlohmann::json> design_values;
  std::vector<StudyEvaluation> evaluations;  ///< design-major, case-minor: index = design * cases + case
};

/// Reads, checks and expands a study file. Order of designs: the grid of listed/gridded variables
/// (first variable slowest), then the rows, then the samples. Throws InputError naming
/// "FILE: key.path: value V: rule" for any structural error and for a design whose resolved input
/// fails validation.
/// With progress, planning a large study shows its progress on stderr. max_evaluations caps the
/// study's size (the documented limit is 2e6; the fuzz harness uses a smaller one).
inline constexpr std::size_t kMaxStudyEvaluations = 2000000;
StudyPlan load_study_plan(const std::string& path, bool progress = false, std::size_t max_evaluations = kMaxStudyEvaluations);

struct StudyRunOptions {
  int threads = 0;  ///< 0 = all hardware threads
  bool resume = false;
  bool restart = false;  ///< discard DIR/evaluations.log (see refuse_to_truncate_log)
  bool progress = true;  ///< progress on stderr (bar on a terminal, a line per 10 % otherwise)
  const std::atomic<bool>* cancel = nullptr;
  /// The process group; nullptr or a single process: evaluated here. Distributed: every rank calls
  /// evaluate_study, the ranks share the evaluations (cluster/distributed_map), rank 0 alone opens
  /// the log and writes outputs, and every rank receives every result.
  const cluster::Session* session = nullptr;
};

struct StudyRun {
  std::vector<std::optional<SimulationResult>> results;  ///< per evaluation; empty when interrupted before it
  std::size_t reused = 0, ran = 0;
  bool interrupted = false;
  double seconds = 0;
  int threads = 0;
};

/// Evaluates the plan with the crash-safe log DIR/evaluations.log (opened for resume or truncated).
StudyRun evaluate_study(const StudyPlan& plan, const std::string& out_dir, const StudyRunOptions& opt);

/// DIR/evaluations.csv: one row per evaluation in plan order. Every result must be present.
std::string evaluations_csv(const StudyPlan& plan, const std::vector<SimulationResult>& results);

/// Checks, before a run starts, that out_dir holds no outputs of another study or optimization
/// (study.resolved.json, best.json, pareto.json name their owner) and that each of files can be
/// written there (check_output_target). Throws InputError naming --out.
void claim_output_directory(const std::string& out_dir, const std::string& kind, const std::string& name,
                            const std::vector<std::string>& files);

/// Throws InputError naming --out when DIR/evaluations.log holds records and neither resume nor
/// restart is set, so that a rerun never silently discards an earlier run; with restart the log is
/// removed.
void refuse_to_truncate_log(const std::string& out_dir, bool resume, bool restart);

/// What the ranks of a logged command (study, optimize, uq) must agree on before any work.
struct StartCheck {
  std::string command;  ///< "study", "optimize" or "uq"
  std::string file;     ///< the input file as given (named in rank 0's message)
  std::string out_dir;
  bool resume = false, restart = false;
  int threads = 0;  ///< --threads (0 = all hardware threads); not agreed on, it does not change results
};

/// The start of every logged command, before claim_on_writer. Refuses --resume with --restart, then
/// runs parse: the command's reading and checking of its input. In one process that is all (an
/// exception from parse goes on unchanged) and the result is the threads of the run. Under MPI every rank then takes part in the start
/// agreement (cluster/agreement) whether parse succeeded or threw: its build, plan_fingerprint()
/// (called after a successful parse: a cluster::fingerprint of what determines the work, the
/// resolved plan) and the options --out, --resume and --restart must match rank 0's, and every
/// rank's parse must have succeeded; otherwise every rank throws InputError with one message naming
/// the first offending rank. The result is then the threads the job has (cluster/rank_threads), and
/// rank 0 warns on stderr when a rank has fewer cores than --threads.
int parse_and_agree(const cluster::Session* session, const StartCheck& check, const std::function<void()>& parse,
                    const std::function<std::uint64_t()>& plan_fingerprint);

/// The start of every logged command (study, optimize, uq): the writing process (rank 0 under MPI,
/// or the one process; session may be null) locks out_dir into lock, runs claim (the command's own
/// checks of the directory, throwing InputError) and then refuse_to_truncate_log. Every rank gets
/// the writer's verdict, so a refused --out stops every rank with the same single InputError.
void claim_on_writer(const cluster::Session* session, const std::string& out_dir, bool resume, bool restart,
                     std::optional<OutputDirectoryLock>& lock, const std::function<void()>& claim);

/// `sadfor study FILE --out DIR`: locks DIR (OutputDirectoryLock), claims it, evaluates, then writes evaluations.csv, study.resolved.json, the
/// layout's table (.md, .csv) and the figure (.csv, .png, .svg) when the study declares one.
/// Returns 0, or 130 when interrupted (finished evaluations stay in the log for --resume).
int run_study_command(const std::string& file, const std::string& out_dir, const StudyRunOptions& opt);

}  // namespace sadfor::app
