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
  if (!(p_target > 0 && p_target < 0.5)) bad("requirement.probability.below_min_max", p_target, "must be in (0, 0.5)");
  if (max_force_N && !(*max_force_N > 0)) bad("requirement.max_force_N", *max_force_N, "must be > 0");
}

CaseTail case_tail(const std::vector<SampleRun>& runs, const ReliabilitySpec& spec) {
  CaseTail t;
  t.samples = runs.size();
  std::vector<double> armed, with_failures;
  for (const SampleRun& r : runs) {
    t.peak_force_N = std::max(t.peak_force_N, r.peak_force_N);
    if (!r.armed) {
      ++t.failed;
      ++t.below;
      with_failures.push_back(0.0);
      continue;
    }
    armed.push_back(r.s_calibers);
    with_failures.push_back(r.s_calibers);
    t.below += r.s_calibers < spec.threshold_calibers;
    t.above += spec.max_calibers && r.s_calibers > *spec.max_calibers;
  }
  const double n = static_cast<double>(t.samples);
  const double p = spec.p_target;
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
      t.p_below_model = (static_cast<double>(t.failed) + static_cast<double>(armed.size()) * tail) / n;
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
      t.p_below_model = (static_cast<double>(t.failed) + static_cast<double>(armed.size()) * tail) / n;
      break;
    }
    case TailEstimator::LowerNormal: {
      // The half-spreads below and above the median, read at the 10 % and 90 % quantiles
      // (z_0.9 = 1.2816), scaled to the p-quantile of a normal with those half-spreads.
      const boost::math::normal n01;
      const double z = boost::math::quantile(n01, 1.0 - p), z90 = boost::math::quantile(n01, 0.9);
      const double med = quantile_sorted(with_failures, 0.5);
      const double sigma_low = (med - quantile_sorted(with_failures, 0.1)) / z90;
      t.q_low_calibers = med - z * sigma_low;
      if (!armed.empty()) t.q_high_calibers = t.median_calibers + z * (quantile_sorted(armed, 0.9) - t.median_calibers) / z90;
      const double tail = sigma_low > 0 ? boost::math::cdf(n01, (spec.threshold_calibers - med) / sigma_low) : (med < spec.threshold_calibers ? 1.0 : 0.0);
      t.p_below_model = std::max(static_cast<double>(t.below) / n, tail);
      break;
    }
    case TailEstimator::Empirical:
    case TailEstimator::Count:
      t.q_low_calibers = quantile_sorted(with_failures, p);
      t.q_high_calibers = armed.empty() ? 0.0 : quantile_sorted(armed, 1.0 - p);
      t.p_below_model = static_cast<double>(t.below) / n;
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
  std::vector<std::string> n{"below_min"};
  if (spec_.max_calibers) n.push_back("above_max");
  n.push_back("not_armed");
  if (spec_.max_force_N) n.push_back("force");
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
  const double p = spec_.p_target, thr = spec_.threshold_calibers, n = static_cast<double>(ns);
  double objective = 0, below = -INFINITY, above = -INFINITY, failed = -INFINITY, force = 0;
  for (const CaseTail& t : o.cases) {
    objective = std::max(objective, t.failed == t.samples ? kNoArmingObjective : t.median_calibers / thr);
    // Quantile forms: the normalised distance of the tail quantile from its limit (smooth where
    // the estimate is); the count form: the relative excess of k/N over p_target (a step function).
    if (spec_.estimator == TailEstimator::Count) {
      below = std::max(below, (static_cast<double>(t.below) / n - p) / p);
      if (spec_.max_calibers) above = std::max(above, (static_cast<double>(t.above) / n - p) / p);
    } else {
      below = std::max(below, (thr - t.q_low_calibers) / thr);
      if (spec_.max_calibers) above = std::max(above, (t.q_high_calibers - *spec_.max_calibers) / *spec_.max_calibers);
    }
    failed = std::max(failed, (static_cast<double>(t.failed) / n - p) / p);
    force = std::max(force, t.peak_force_N);
  }
  o.objective = objective;
  o.constraints.push_back(below);
  if (spec_.max_calibers) o.constraints.push_back(above);
  o.constraints.push_back(failed);
  if (spec_.max_force_N) o.constraints.push_back((force - *spec_.max_force_N) / *spec_.max_force_N);
  return o;
}

}  // namespace sadfor::uq
