// Reliability-based design in `sadfor optimize`: an optimize file whose requirement holds a
// "probability" object and whose top level names uncertain inputs (the schema of a uq file's
// "inputs" and "correlation") is run here instead of as a worst-case robust optimization. Every
// candidate design is judged on one common-random-number sample of the inputs (uq/reliability_problem),
// the runs go through the one evaluator and the crash-safe log, and the chosen design's probability
// is estimated again on a fresh independent sample. README.md ("sadfor optimize") gives the schema,
// docs/reliability.md section 6 the formulation.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "commands/optimize/optimize.h"
#include "commands/uq/uq.h"
#include "uq/reliability_problem.h"
#include "uq/sample_design.h"
#include "uq/subset_simulation.h"

namespace sadfor::app {

struct RbdoOptions {
  /// The uncertain inputs as `sadfor uq` parses them (inputs, base_values, integer_input, correlation).
  UqOptions inputs;
  /// Input i is a deviation around the candidate's own value (a varied design key or a pallet
  /// dimension constructed from it): value = candidate + (sample - base value). Otherwise the
  /// sampled value replaces the key's value.
  std::vector<bool> centred;
  double early_max = 1e-3;  ///< allowed P(early) (alias below_min_max)
  double dud_max = 1e-2;    ///< allowed P(dud)
  /// The early_max quantile of the engagement margin must be at least this, mm (docs/reliability.md
  /// 6.1): it keeps the design off the runaway cliff, which the median and the tail of s do not
  /// see. None (the key given as null): no margin constraint.
  std::optional<double> min_engagement_margin_mm = 0.0;
  /// The dud_max quantile of the double-contact clearance must be at least this, mm (docs/reliability.md
  /// 6.1): it keeps the design off the jam boundary, where two teeth lock the pallet and which the
  /// dud count of a small sample sees only as a step. None (the default, or null): no such constraint.
  std::optional<double> min_double_contact_clearance_mm;
  std::size_t samples = 0;
  uq::SamplingMethod method = uq::SamplingMethod::Sobol;
  std::uint64_t seed = 1;
  uq::TailEstimator estimator = uq::TailEstimator::Normal;
  bool limit_force = true;  ///< the file's max_force_N applies to the largest peak force over the sample
  /// The fresh sample of the chosen design: a sampling method or subset simulation.
  std::string verify_method = "sobol";
  std::size_t verify_samples = 0;
  std::uint64_t verify_seed = 2;
  uq::SubsetOptions verify_subset;
  /// Sequential RBDO: at most this many rounds; when a round's design is not verified, the next
  /// searches again with the in-loop early_max and dud_max halved and verifies on the same sample.
  std::size_t rounds = 1;
};

/// The reliability options of an optimize file, or nothing when its requirement has no
/// "probability". Throws InputError "FILE: key.path: value V: rule" for any bad entry.
std::optional<RbdoOptions> load_rbdo_options(const OptimizeFile& f);

/// Runs the reliability-based optimization and writes DIR/best.json, best.input.json, history.csv
/// (with the log DIR/evaluations.log); the result is Interrupted when the run was, NotVerified
/// (exit 3, every output written) when the last round's design is not verified or not feasible.
CommandResult run_rbdo(const OptimizeFile& f, const RbdoOptions& r, const std::string& out_dir, const LoggedRunOptions& opt);

}  // namespace sadfor::app
