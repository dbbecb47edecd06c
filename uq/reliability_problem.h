// Reliability-based design (RBDO) of a design vector x in a box: every candidate is judged on one
// fixed common-random-number (CRN) sample of the uncertain inputs, so that the judgement is a
// deterministic function of x. Objective: the largest median safety distance over the cases (arm as
// early as the requirement allows), normalised by the threshold. Each run is classified by
// uq/failure_mode (early, dud, late, invalid). Constraints: the lower tail of s reaches the
// threshold with probability at most early_max (a tail quantile q_p(s) >= threshold, or the
// indicator count), the same for the window's upper end when set, the share of escapement failures
// (runaway, tooth skip) and invalid runs at most early_max, the share of duds at most dud_max, and
// the largest peak force under its limit, and optionally the tails of the engagement margin (early
// side) and of the double-contact clearance (dud side). docs/reliability.md section 6 derives the estimators and
// says why the quantile forms suit COBYLA better than the count.
//
// A value type: evaluate(x) calls the batch function once (samples x cases runs at x) and is pure
// otherwise; the caller's batch function decides how the runs are parallelised and logged.
#pragma once

#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/simulator.h"
#include "optimizer/nlopt_driver.h"
#include "uq/failure_mode.h"

namespace sadfor::uq {

/// How the tail of s at one design is estimated from the CRN sample (docs/reliability.md 6.2).
enum class TailEstimator {
  Normal,     ///< q_p = mean - z_{1-p} std of the armed runs (smooth in x; assumes a normal tail)
  /// q_p = exp(mean - z_{1-p} std) of log s over the armed runs: a lognormal tail, for an s that
  /// is a product of spread factors (friction, restitution) and so skewed upward (smooth in x)
  Lognormal,
  /// q_p = q_0.5 - z_{1-p} (q_0.5 - q_0.1) / z_0.9 from the type-7 sample quantiles (failures as
  /// s = 0): a normal tail matched to the lower half of the sample only, so a long upper tail does
  /// not widen it (continuous in x; assumes the lower tail keeps the shape of its body)
  LowerNormal,
  Empirical,  ///< q_p = the type-7 empirical quantile, failures as s = 0 (continuous; needs N p >~ 1)
  Count       ///< the indicator count k/N (piecewise constant in x)
};
const char* to_string(TailEstimator e);
std::optional<TailEstimator> parse_tail_estimator(const std::string& s);

/// One simulation of the sample. No status: the sampled input was refused by the checks (never
/// simulated), an invalid run. Only a regular arming (status armed) enters the tail of s.
struct SampleRun {
  std::optional<RunStatus> status;
  double s_calibers = 0;    ///< the run's own safety distance in calibres (a runaway's too)
  double peak_force_N = 0;  ///< peak contact force of the measure the requirement limits
  std::optional<double> engagement_margin_mm;  ///< the run's regulation margin (docs/model.md 9.7); none: no tooth caught
  /// The run's clearance to a double contact (docs/model.md (R3)): 0 where two teeth lock the pallet (a jam, a dud); none: no sample
  std::optional<double> double_contact_clearance_mm;
  bool armed() const { return status == RunStatus::Armed; }
};

struct ReliabilitySpec {
  std::vector<double> lower, upper;  ///< the design box
  std::size_t samples = 0;           ///< CRN sample size N
  std::size_t cases = 1;             ///< launch cases x restitution; each sample point runs in every case
  double threshold_calibers = 400;   ///< s must not fall below this (min_calibers plus margin)
  std::optional<double> max_calibers;
  double early_max = 1e-3;           ///< allowed P(early), and P(s > max) when a max is set
  double dud_max = 1e-2;             ///< allowed P(dud)
  TailEstimator estimator = TailEstimator::Normal;
  std::optional<double> max_force_N;  ///< limit on the largest peak force over the sample
  /// The early_max quantile of the engagement margin must be at least this, mm: a normal tail fitted
  /// to the margins of the sample, smooth in the design where the runaway is a cliff. None: no
  /// margin constraint.
  std::optional<double> min_engagement_margin_mm;
  /// The dud_max quantile of the double-contact clearance must be at least this, mm: the dud-side
  /// counterpart of the engagement margin, a normal tail fitted to the clearances of the sample,
  /// smooth in the design where the jam is a step. None: no clearance constraint.
  std::optional<double> min_double_contact_clearance_mm;
  /// Throws std::invalid_argument "field: value V: rule".
  void validate() const;
};

/// The failure mode of one run against the window [threshold, max] of the spec (uq/failure_mode;
/// the distances are compared in calibres, the unit both sides share here).
FailureMode run_mode(const SampleRun& run, const ReliabilitySpec& spec);

/// What the sample says about one case at one design.
struct CaseTail {
  std::size_t samples = 0;
  std::size_t failed = 0;  ///< runs that did not arm regularly (any status but armed, or refused)
  /// Runs per failure mode; early_failed counts the early runs that are escapement failures
  /// (runaway, tooth skip), so early - early_failed regular armings fell below the threshold.
  std::size_t early = 0, early_failed = 0, dud = 0, late = 0, invalid = 0;
  double mean_calibers = 0, std_calibers = 0, median_calibers = 0;  ///< over the armed runs
  /// Estimated early_max quantile of s; escapement failures and invalid runs enter Empirical, Count
  /// and LowerNormal as s = 0, duds not at all (they never arm).
  double q_low_calibers = 0;
  double q_high_calibers = 0;  ///< estimated 1 - early_max quantile of the armed runs
  double peak_force_N = 0;     ///< largest over the sample
  /// The engagement margins of the runs that caught a tooth: how many, and their early_max
  /// quantile from a normal fit (mean - z_{1-p} std; one value: itself; none: kNoMarginMm).
  std::size_t margin_runs = 0;
  double q_margin_mm = 0;
  /// The double-contact clearances of the runs that have one: how many, and their dud_max quantile
  /// from a normal fit (as the margin's).
  std::size_t clearance_runs = 0;
  double q_clearance_mm = 0;
  /// The estimate the estimator implies for P(early), an invalid run counted as early: (early +
  /// invalid)/N for Count and Empirical; for Normal (early_failed + invalid)/N + (armed/N)
  /// Phi((threshold - mean) / std).
  double p_early_model = 0;
};

/// Tail statistics of the runs of one case (pure; runs may be in any order).
CaseTail case_tail(const std::vector<SampleRun>& runs, const ReliabilitySpec& spec);

struct ReliabilityOutcome {
  std::vector<CaseTail> cases;
  std::vector<SampleRun> runs;  ///< sample-major: runs[j * cases + k]
  double objective = 0;
  std::vector<double> constraints;  ///< in ReliabilityProblem::constraint_names() order; <= 0 holds
  bool feasible() const;
};

class ReliabilityProblem {
 public:
  /// All samples x cases runs at x, sample-major (index j * cases + k).
  using BatchFn = std::function<std::vector<SampleRun>(const std::vector<double>& x)>;
  ReliabilityProblem(ReliabilitySpec spec, BatchFn batch);  ///< validates the spec
  const ReliabilitySpec& spec() const { return spec_; }
  std::pair<std::vector<double>, std::vector<double>> bounds() const { return {spec_.lower, spec_.upper}; }
  std::size_t dimension() const { return spec_.lower.size(); }
  std::vector<std::string> constraint_names() const;
  std::size_t constraint_count() const { return constraint_names().size(); }
  ReliabilityOutcome evaluate(const std::vector<double>& x) const;
  /// Objective and constraints of the runs of one design (what evaluate does after the batch).
  ReliabilityOutcome judge(std::vector<SampleRun> runs) const;
  opt::Evaluation evaluate_for_optimizer(const std::vector<double>& x) const { return to_evaluation(evaluate(x)); }
  static opt::Evaluation to_evaluation(const ReliabilityOutcome& o) { return {o.objective, o.constraints}; }

 private:
  ReliabilitySpec spec_;
  BatchFn batch_;
};

}  // namespace sadfor::uq
