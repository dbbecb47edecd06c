#include "uq/reliability_problem.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <boost/math/distributions/normal.hpp>

#include "uq/statistics.h"

namespace sadfor::uq {

namespace {

[[noreturn]] void bad(const std::string& field, double v, const std::string& rule) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  throw std::invalid_argument(field + ": value " + buf + ": " + rule);
}

/// The objective of a case none of whose runs armed: above any median a real design can have
/// (the threshold is 1 in these units; no fuze arms at ten times its requirement), so COBYLA moves away.
constexpr double kNoArmingObjective = 10.0;

/// The quantile standing for the margin of a case none of whose runs caught a tooth, mm: a finite
/// violation (COBYLA takes no infinity), a full millimetre on the losing side.
constexpr double kNoMarginMm = -1.0;
/// The margin constraint's scale, mm: (min - q) / 0.01 mm, so a hundredth of a millimetre of lock
/// weighs as much as the whole threshold in the distance constraints.
constexpr double kMarginScaleMm = 0.01;

/// The p-quantile of one margin (the engagement margin, the double-contact clearance) over the runs
/// of a case that have it, from a normal fit (docs/reliability.md 6.1).
double margin_quantile(const std::vector<SampleRun>& runs, std::optional<double> SampleRun::*margin, double p, std::size_t& count) {
  std::vector<double> m;
  for (const SampleRun& r : runs)
    if (r.*margin) m.push_back(*(r.*margin));
  count = m.size();
  if (m.empty()) return kNoMarginMm;
  if (m.size() == 1) return m.front();
  return mean(m) - boost::math::quantile(boost::math::normal(), 1.0 - p) * stddev(m);
}

}  // namespace

const char* to_string(TailEstimator e) {
  switch (e) {
    case TailEstimator::Normal: return "normal";
    case TailEstimator::Lognormal: return "lognormal";
    case TailEstimator::LowerNormal: return "lower_normal";
    case TailEstimator::Empirical: return "empirical";
    case TailEstimator::Count: return "count";
  }
  return "?";
}

std::optional<TailEstimator> parse_tail_estimator(const std::string& s) {
  for (TailEstimator e : {TailEstimator::Normal, TailEstimator::Lognormal, TailEstimator::LowerNormal, TailEstimator::Empirical, TailEstimator::Count})
    if (s == to_string(e)) return e;
  return std::nullopt;
}

void ReliabilitySpec::validate() const {
  if (lower.empty() || lower.size() != upper.size()) throw std::invalid_argument("bounds: value size: one [min, max] per variable");
  for (std::size_t i = 0; i < lower.size(); ++i)
    if (!(std::isfinite(lower[i]) && std::isfinite(upper[i]) && upper[i] > lower[i]))
      bad("bounds[" + std::to_string(i) + "][1]", upper[i], "must be finite and greater than min");
  if (samples < 2) bad("requirement.probability.samples", static_cast<double>(samples), "must be >= 2");
  if (cases < 1) bad("cases", static_cast<double>(cases), "must be >= 1");
  if (!(threshold_calibers > 0)) bad("requirement.min_calibers", threshold_calibers, "must be > 0");
  if (max_calibers && !(*max_calibers > threshold_calibers)) bad("requirement.max_calibers", *max_calibers, "must exceed the minimum");
  if (!(early_max > 0 && early_max < 0.5)) bad("requirement.probability.early_max", early_max, "must be in (0, 0.5)");
  if (!(dud_max > 0 && dud_max < 0.5)) bad("requirement.probability.dud_max", dud_max, "must be in (0, 0.5)");
  if (max_force_N && !(*max_force_N > 0)) bad("requirement.max_force_N", *max_force_N, "must be > 0");
  if (min_engagement_margin_mm && !(*min_engagement_margin_mm >= 0 && *min_engagement_margin_mm < 1))
    bad("requirement.probability.min_engagement_margin_mm", *min_engagement_margin_mm, "must be in [0, 1) mm");
  if (min_double_contact_clearance_mm && !(*min_double_contact_clearance_mm >= 0 && *min_double_contact_clearance_mm < 1))
    bad("requirement.probability.min_double_contact_clearance_mm", *min_double_contact_clearance_mm, "must be in [0, 1) mm");
}

FailureMode run_mode(const SampleRun& run, const ReliabilitySpec& spec) {
  if (!run.status) return FailureMode::Invalid;
  return failure_mode(*run.status, run.s_calibers, ArmingWindow{spec.threshold_calibers, spec.max_calibers});
}

CaseTail case_tail(const std::vector<SampleRun>& runs, const ReliabilitySpec& spec) {
  CaseTail t;
  t.samples = runs.size();
  std::vector<double> armed, with_failures;
  for (const SampleRun& r : runs) {
    t.peak_force_N = std::max(t.peak_force_N, r.peak_force_N);
    const FailureMode m = run_mode(r, spec);
    t.early += m == FailureMode::Early;
    t.dud += m == FailureMode::Dud;
    t.late += m == FailureMode::Late;
    t.invalid += m == FailureMode::Invalid;
    if (!r.armed()) {
      ++t.failed;
      t.early_failed += m == FailureMode::Early;
      // An escapement failure or an invalid run is an early arming for the tail (s = 0); a dud
      // never arms and has no place in the tail of s.
      if (m != FailureMode::Dud) with_failures.push_back(0.0);
      continue;
    }
    armed.push_back(r.s_calibers);
    with_failures.push_back(r.s_calibers);
  }
  // The early side of the requirement: every early run and every invalid one (the model could not
  // show that it arms regularly).
  const std::size_t early_side = t.early + t.invalid, early_failures = t.early_failed + t.invalid;
  const double n = static_cast<double>(t.samples);
  const double p = spec.early_max;
  t.q_margin_mm = margin_quantile(runs, &SampleRun::engagement_margin_mm, p, t.margin_runs);
  t.q_clearance_mm = margin_quantile(runs, &SampleRun::double_contact_clearance_mm, spec.dud_max, t.clearance_runs);
  std::sort(armed.begin(), armed.end());
  std::sort(with_failures.begin(), with_failures.end());
  if (!armed.empty()) {
    t.mean_calibers = mean(armed);
    t.std_calibers = stddev(armed);
    t.median_calibers = quantile_sorted(armed, 0.5);
  }
  switch (spec.estimator) {
    case TailEstimator::Normal: {
      // z = Phi^-1(1 - p) (3.09 at p = 1e-3): the p-quantile of a normal fitted to the armed runs.
      const double z = boost::math::quantile(boost::math::normal(), 1.0 - p);
      if (armed.size() >= 2) {
        t.q_low_calibers = t.mean_calibers - z * t.std_calibers;
        t.q_high_calibers = t.mean_calibers + z * t.std_calibers;
      } else if (armed.size() == 1) {
        t.q_low_calibers = 0;  // one armed run says nothing about a spread: no tail may be claimed
        t.q_high_calibers = armed.front();
      }
      double tail = 0;
      if (armed.size() >= 2 && t.std_calibers > 0)
        tail = boost::math::cdf(boost::math::normal(), (spec.threshold_calibers - t.mean_calibers) / t.std_calibers);
      else if (!armed.empty())
        tail = t.mean_calibers < spec.threshold_calibers ? 1.0 : 0.0;
      t.p_early_model = (static_cast<double>(early_failures) + static_cast<double>(armed.size()) * tail) / n;
      break;
    }
    case TailEstimator::Lognormal: {
      // The normal form in log s (every armed run has s > 0: it armed after leaving the muzzle).
      std::vector<double> logs;
      for (double v : armed) logs.push_back(std::log(std::max(v, 1e-12)));
      const double z = boost::math::quantile(boost::math::normal(), 1.0 - p);
      double tail = 0;
      if (logs.size() >= 2) {
        const double m = mean(logs), sd = stddev(logs);
        t.q_low_calibers = std::exp(m - z * sd);
        t.q_high_calibers = std::exp(m + z * sd);
        tail = sd > 0 ? boost::math::cdf(boost::math::normal(), (std::log(spec.threshold_calibers) - m) / sd) : (m < std::log(spec.threshold_calibers) ? 1.0 : 0.0);
      } else if (logs.size() == 1) {
        t.q_high_calibers = armed.front();
        tail = armed.front() < spec.threshold_calibers ? 1.0 : 0.0;
      }
      t.p_early_model = (static_cast<double>(early_failures) + static_cast<double>(armed.size()) * tail) / n;
      break;
    }
    case TailEstimator::LowerNormal: {
      // The half-spreads below and above the median, read at the 10 % and 90 % quantiles
      // (z_0.9 = 1.2816), scaled to the p-quantile of a normal with those half-spreads.
      const boost::math::normal n01;
      const double z = boost::math::quantile(n01, 1.0 - p), z90 = boost::math::quantile(n01, 0.9);
      const double med = with_failures.empty() ? 0.0 : quantile_sorted(with_failures, 0.5);
      const double sigma_low = with_failures.empty() ? 0.0 : (med - quantile_sorted(with_failures, 0.1)) / z90;
      t.q_low_calibers = med - z * sigma_low;
      if (!armed.empty()) t.q_high_calibers = t.median_calibers + z * (quantile_sorted(armed, 0.9) - t.median_calibers) / z90;
      // Every run a dud: no arming to fit (q_low = 0 keeps the early constraint violated), no tail.
      const double tail = with_failures.empty() ? 0.0
                          : sigma_low > 0       ? boost::math::cdf(n01, (spec.threshold_calibers - med) / sigma_low)
                                                : (med < spec.threshold_calibers ? 1.0 : 0.0);
      t.p_early_model = std::max(static_cast<double>(early_side) / n, tail);
      break;
    }
    case TailEstimator::Empirical:
    case TailEstimator::Count:
      t.q_low_calibers = with_failures.empty() ? 0.0 : quantile_sorted(with_failures, p);
      t.q_high_calibers = armed.empty() ? 0.0 : quantile_sorted(armed, 1.0 - p);
      t.p_early_model = static_cast<double>(early_side) / n;
      break;
  }
  return t;
}

bool ReliabilityOutcome::feasible() const {
  return std::all_of(constraints.begin(), constraints.end(), [](double c) { return c <= 0; });
}

ReliabilityProblem::ReliabilityProblem(ReliabilitySpec spec, BatchFn batch) : spec_(std::move(spec)), batch_(std::move(batch)) {
  spec_.validate();
  if (!batch_) throw std::invalid_argument("batch: value empty: a batch function is required");
}

std::vector<std::string> ReliabilityProblem::constraint_names() const {
  std::vector<std::string> n{"early"};
  if (spec_.max_calibers) n.push_back("late");
  n.push_back("early_failures");
  n.push_back("dud");
  if (spec_.max_force_N) n.push_back("force");
  if (spec_.min_engagement_margin_mm) n.push_back("engagement_margin");
  if (spec_.min_double_contact_clearance_mm) n.push_back("double_contact_clearance");
  return n;
}

ReliabilityOutcome ReliabilityProblem::evaluate(const std::vector<double>& x) const { return judge(batch_(x)); }

ReliabilityOutcome ReliabilityProblem::judge(std::vector<SampleRun> runs) const {
  const std::size_t nc = spec_.cases, ns = spec_.samples;
  if (runs.size() != nc * ns) throw std::runtime_error("batch: returned " + std::to_string(runs.size()) + " runs, expected samples x cases");
  ReliabilityOutcome o;
  o.runs = std::move(runs);
  for (std::size_t k = 0; k < nc; ++k) {
    std::vector<SampleRun> rk;
    rk.reserve(ns);
    for (std::size_t j = 0; j < ns; ++j) rk.push_back(o.runs[j * nc + k]);
    o.cases.push_back(case_tail(rk, spec_));
  }
  const double p = spec_.early_max, pd = spec_.dud_max, thr = spec_.threshold_calibers, n = static_cast<double>(ns);
  double objective = 0, early = -INFINITY, late = -INFINITY, early_failures = -INFINITY, dud = -INFINITY, force = 0, margin = -INFINITY,
         clearance = -INFINITY;
  for (const CaseTail& t : o.cases) {
    objective = std::max(objective, t.failed == t.samples ? kNoArmingObjective : t.median_calibers / thr);
    // Quantile forms: the normalised distance of the tail quantile from its limit (smooth where
    // the estimate is); the count form: the relative excess of k/N over early_max (a step function).
    if (spec_.estimator == TailEstimator::Count) {
      early = std::max(early, (static_cast<double>(t.early + t.invalid) / n - p) / p);
      if (spec_.max_calibers) late = std::max(late, (static_cast<double>(t.late) / n - p) / p);
    } else {
      early = std::max(early, (thr - t.q_low_calibers) / thr);
      if (spec_.max_calibers) late = std::max(late, (t.q_high_calibers - *spec_.max_calibers) / *spec_.max_calibers);
    }
    // The early runs no tail fit sees (runaway, tooth skip) and the invalid ones, and the duds.
    early_failures = std::max(early_failures, (static_cast<double>(t.early_failed + t.invalid) / n - p) / p);
    dud = std::max(dud, (static_cast<double>(t.dud) / n - pd) / pd);
    force = std::max(force, t.peak_force_N);
    if (spec_.min_engagement_margin_mm) margin = std::max(margin, (*spec_.min_engagement_margin_mm - t.q_margin_mm) / kMarginScaleMm);
    if (spec_.min_double_contact_clearance_mm)
      clearance = std::max(clearance, (*spec_.min_double_contact_clearance_mm - t.q_clearance_mm) / kMarginScaleMm);
  }
  o.objective = objective;
  o.constraints.push_back(early);
  if (spec_.max_calibers) o.constraints.push_back(late);
  o.constraints.push_back(early_failures);
  o.constraints.push_back(dud);
  if (spec_.max_force_N) o.constraints.push_back((force - *spec_.max_force_N) / *spec_.max_force_N);
  if (spec_.min_engagement_margin_mm) o.constraints.push_back(margin);
  if (spec_.min_double_contact_clearance_mm) o.constraints.push_back(clearance);
  return o;
}

}  // namespace sadfor::uq
