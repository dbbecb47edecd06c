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
#include "commands/common/logged_run.h"
#include "core/simulator.h"
#include "io/doc_rules.h"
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
  std::string impact_law;  ///< the file's impact_laws entry this case runs under ("": the design's own)
};

/// One simulation of the study: design `design` under case `case_index`.
struct StudyEvaluation {
  std::size_t design = 0, case_index = 0;
  SimulationInput input;
  std::string key;  ///< opt::evaluation_key(resolved input document): identity in the evaluation log
};

/// A study's optional requirement (the optimize file's, as a filter): a run passes when it arms
/// (status armed) inside [min_calibers d + margin_m, max_calibers d] and its peak force is at most
/// max_force_N; an empty max_calibers or max_force_N is no limit.
struct StudyRequirement {
  double min_calibers = 400, margin_m = 0;
  std::optional<double> max_calibers, max_force_N;
  std::string force = "Pn";  ///< "Pn", "F12", "F23" or "largest"
  double peak_force_N(const SimulationResult& r) const;
  /// "" when r passes, else its failure mode (uq/failure_mode.h) and why: "early: runaway", "early:
  /// below min_calibers", "dud: stalled", "late: beyond max_calibers", "invalid: penetration", or
  /// "force over max_force_N" for a regular arming inside the window.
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
/// study's size (the documented limit is the work bound of every command, 2e6; the fuzz harness
/// uses a smaller one). The count is made before any value list is compared or any design resolved.
/// With cancel, a set flag ends the reading (the parse, the comparison of value lists) and the
/// planning with PlanningInterrupted (io/config_json.h).
inline constexpr std::size_t kMaxStudyEvaluations = kMaxSimulations;
StudyPlan load_study_plan(const std::string& path, bool progress = false, std::size_t max_evaluations = kMaxStudyEvaluations,
                          const std::atomic<bool>* cancel = nullptr);

struct StudyRun {
  std::vector<SimulationResult> results;  ///< per evaluation; meaningful where done
  std::vector<char> done;                 ///< per evaluation: 1 when its result is there (not interrupted before it)
  std::size_t reused = 0, ran = 0;
  bool interrupted = false;
  double seconds = 0;
  int threads = 0;
  std::string audit;  ///< --resume's log audit line (logged_run: audit_log), "" without --resume
  bool audit_interrupted = false;  ///< the interrupt stopped the audit (then the run counts as interrupted)
};

/// Evaluates the plan with the crash-safe log DIR/evaluations.log (opened for resume or truncated).
StudyRun evaluate_study(const StudyPlan& plan, const std::string& out_dir, const LoggedRunOptions& opt);

/// DIR/evaluations.csv: one row per evaluation in plan order. Every result must be present.
std::string evaluations_csv(const StudyPlan& plan, const std::vector<SimulationResult>& results);
/// Writes the same to path, streamed (StreamedFile): a 2e6-row table is never held whole.
void write_evaluations_csv(const StudyPlan& plan, const std::vector<SimulationResult>& results, const std::string& path);

/// `sadfor study FILE --out DIR`: locks DIR (OutputDirectoryLock), claims it, evaluates, then writes evaluations.csv, study.resolved.json, the
/// layout's table (.md, .csv) and the figure (.csv, .png, .svg) when the study declares one.
/// Goes through run_logged; interrupted, the finished evaluations stay in the log for --resume.
CommandResult run_study_command(const std::string& file, const std::string& out_dir, const LoggedRunOptions& opt);

}  // namespace sadfor::app
