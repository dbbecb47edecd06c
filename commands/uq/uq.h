// `sadfor uq`: uncertainty and reliability of one design. A uq file names a base simulate document,
// launch cases, the requirement window on the safety distance and the uncertain inputs (any numeric
// key of the simulate document with a marginal distribution, optionally coupled by a Gaussian
// copula), and one method: sampling (monte_carlo, lhs, sobol), subset simulation, variance-based
// sensitivity or a deterministic tolerance stack (corners). This is the one place where a uq
// document maps to options (load_uq_options); the numerics live in uq/, the outputs in uq_outputs.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <unordered_map>
#include <vector>

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include "cluster/session.h"
#include "commands/common/logged_run.h"
#include "core/simulator.h"
#include "uq/failure_mode.h"
#include "uq/input_model.h"
#include "uq/sample_design.h"
#include "uq/sobol_indices.h"
#include "uq/subset_simulation.h"

namespace sadfor::app {

/// The window the safety distance s must fall in, in calibres of each launch case. Each run is
/// classified by uq::failure_mode against it: early (a runaway or tooth skip whatever its s, or a
/// regular arming below the threshold), dud (never arms), late (a regular arming beyond the
/// maximum) or invalid (the model failed, or the sampled input was refused).
struct UqRequirement {
  double min_calibers = 400;
  /// Relative margin on the minimum, a fraction (not metres, as an optimize or study file's
  /// margin_m): the threshold is min_calibers (1 + margin_fraction).
  double margin_fraction = 0;
  std::optional<double> max_calibers;
  double threshold_calibers() const { return min_calibers * (1.0 + margin_fraction); }
  /// The window in metres for a launch case of this calibre.
  uq::ArmingWindow window(double caliber_mm) const;
};

enum class UqMethod { MonteCarlo, Lhs, Sobol, Subset, Sensitivity, Corners };
const char* to_string(UqMethod m);

struct UqCase {
  std::string name;
  nlohmann::json launch;  ///< LaunchConditions fields; caliber_mm > 0 is required
  double caliber_mm = 0;
  /// Model options of this case's runs, laid over the base document's model before the sampled
  /// inputs are set (impact_laws: {"impact_law": LAW}; the tolerance check of optimize: the
  /// scenario's model). Empty: the base's.
  nlohmann::json model = nlohmann::json::object();
};

struct UqOptions {
  std::string file, name, title, note;
  nlohmann::json doc;   ///< the uq document as read
  nlohmann::json base;  ///< the resolved base simulate document (design, model, train, materials)
  std::vector<UqCase> cases;
  UqRequirement requirement;
  std::vector<uq::UncertainInput> inputs;
  std::vector<double> base_values;   ///< value of each input's key in the base document
  std::vector<bool> integer_input;   ///< the key holds an integer (a discrete distribution of integers)
  Eigen::MatrixXd correlation;       ///< empty: independent
  UqMethod method = UqMethod::MonteCarlo;
  std::size_t samples = 0;      ///< sampling: points per replicate; sensitivity: N of the Saltelli design
  std::size_t replicates = 1;   ///< sampling only
  std::uint64_t seed = 1;
  uq::SubsetOptions subset;     ///< subset only (seed copied from seed)
  std::size_t bootstrap = 1000; ///< sensitivity only
  bool corners_one_at_a_time = false;  ///< corners: one-at-a-time +- instead of every vertex
  double corners_sigmas = 3;    ///< corners: half-width of the box of an unbounded marginal, in std
};

/// Reads and checks a uq file. Throws InputError "FILE: key.path: value V: rule" for any structural
/// error, an unknown distribution, an invalid marginal (sigma <= 0, ...), a correlation matrix that
/// is not a positive-definite correlation, an input key that is absent from the base document or
/// not numeric, and a base design that fails validation in any launch case. PlanningInterrupted
/// (io/config_json.h) once cancel is set while the file is parsed.
UqOptions load_uq_options(const std::string& path, const std::atomic<bool>* cancel = nullptr);

/// Parses the uncertain inputs (a uq file's "inputs" array and optional "correlation") against the
/// base simulate document into o.inputs, o.base_values, o.integer_input and o.correlation, and checks
/// that they form a valid input model. W is the file name that prefixes every message. The one
/// parser of uncertain inputs: `sadfor uq` and the reliability requirement of `sadfor optimize`.
/// An input whose key cannot change any run is refused, naming the key and why (L' of a given
/// pallet, a pallet deviation of a given pallet, a density no part of the variants is made of, the
/// rotor's fixed fraction where the rotor's density ratio stays 1; docs/uq.md 1). variants are
/// the material variants the inputs are run in; empty: the base's design.variant.
void load_uq_inputs(const nlohmann::json& inputs, const nlohmann::json* correlation, const std::string& W,
                    const nlohmann::json& base, UqOptions& o, const std::vector<std::string>& variants = {});

/// The box of a marginal used by the corners method: its support where bounded, else mean +- sigmas std.
std::pair<double, double> corner_box(const uq::Distribution& d, double sigmas);

/// Status of an evaluation: a RunStatus name, or "invalid_input" when the sampled document fails
/// the simulate input checks (a failure too, never a crash).
inline constexpr const char* kInvalidInput = "invalid_input";

/// What the outputs use of a simulation's result (samples.csv, the summary, the plots), kept per
/// evaluation instead of the whole SimulationResult: a 2e6-evaluation run keeps 2e6 of them.
struct UqOutcome {
  RunStatus status = RunStatus::TimeLimit;
  int tooth_skips = 0, cycles = 0;
  double arming_time_s = 0, revolutions_to_arm = 0, safety_distance_m = 0;
  std::optional<double> engagement_margin_mm, double_contact_clearance_mm;
  static UqOutcome of(const SimulationResult& r);
};

/// One simulation of the uq run: input point `point` (its x is UqRun::x) under case
/// `case_index`. 104 bytes, its message in the run's table, so that the 2e6 evaluations of the
/// work bound fit in memory.
struct UqEvaluation {
  std::uint32_t point = 0, case_index = 0;
  std::uint32_t group = 0;  ///< replicate (sampling), level (subset), block (sensitivity: 0 A, 1 B, 2+i AB_i), 0 otherwise
  std::uint32_t run = 0;    ///< subset: which limit state (see UqRun::subset_runs); 0 otherwise
  bool invalid_input = false;  ///< the sampled document failed the simulate input checks
  std::uint32_t message = 0;  ///< index in UqRun::messages
  std::uint64_t key = 0;    ///< fnv1a64 evaluation key of the resolved input (0 for an invalid input)
  UqOutcome result;         ///< meaningful only when not invalid_input
  /// A RunStatus name, or kInvalidInput.
  std::string status() const;
  bool armed() const { return !invalid_input && result.status == RunStatus::Armed; }
  /// The run reached the arming angle, regulated (armed) or not (runaway): its t and s are real.
  bool reached_arming() const { return !invalid_input && (result.status == RunStatus::Armed || result.status == RunStatus::Runaway); }
};

/// An evaluation key (16 hex digits, opt::evaluation_key) as the number UqEvaluation keeps.
std::uint64_t evaluation_key_number(const std::string& hex);

/// The failure mode of an evaluation against the requirement window of its case.
uq::FailureMode failure_mode_of(const UqOptions& o, const UqEvaluation& e);

/// One subset-simulation run and what it estimates.
struct UqSubsetRun {
  std::string event;        ///< "early" | "late"
  std::optional<std::size_t> case_index;  ///< empty: every case (g is the minimum over the cases)
  uq::SubsetResult result;
};

struct UqRun {
  std::vector<UqEvaluation> evaluations;  ///< in evaluation order, and so by point
  std::size_t points = 0;
  std::size_t dim = 0;          ///< inputs per evaluation
  /// The values the inputs took in each evaluation, evaluation-major: evaluations x dim (in the
  /// uq command the same for every case of a point; the RBDO verification's centred inputs are
  /// deviations around each case's own nominal value).
  std::vector<double> xs;
  /// The inputs of an evaluation of this run, in input order.
  std::span<const double> x(const UqEvaluation& e) const {
    return {xs.data() + static_cast<std::size_t>(&e - evaluations.data()) * dim, dim};
  }
  /// The distinct messages of the evaluations (MessageTable); most runs share a handful.
  std::vector<std::string> messages = {""};
  const std::string& message(const UqEvaluation& e) const { return messages[e.message]; }
  std::vector<UqSubsetRun> subset_runs;
  std::vector<std::vector<double>> corner_points;  ///< corners: the points, in order
  std::size_t reused = 0, ran = 0;
  bool interrupted = false;
  double seconds = 0;
  int threads = 0;
  std::string audit;  ///< --resume's log audit line (logged_run: audit_log), "" without --resume
  nlohmann::json audit_report;  ///< summary.json's log_audit: what the audit checked (LogAudit::report)
};

/// Keeps each distinct message of a run once, in run.messages; thread-safe.
class MessageTable {
 public:
  explicit MessageTable(UqRun& run);
  /// The index of m in run.messages, added when new.
  std::uint32_t id(const std::string& m);

 private:
  std::vector<std::string>& messages_;
  std::mutex mutex_;
  std::unordered_map<std::string, std::uint32_t> ids_;
};

/// Runs the method with the crash-safe log DIR/evaluations.log. Deterministic for any thread count
/// and number of ranks (collective under MPI; the evaluations' results are complete on rank 0).
UqRun run_uq(const UqOptions& o, const std::string& out_dir, const LoggedRunOptions& opt);

/// `sadfor uq FILE --out DIR`: locks and claims DIR, runs, writes samples.csv, summary.json,
/// summary.md and the plots, through run_logged (interrupted, the log keeps what finished).
CommandResult run_uq_command(const std::string& file, const std::string& out_dir, const LoggedRunOptions& opt);

}  // namespace sadfor::app
