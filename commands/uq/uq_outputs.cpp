#include "commands/uq/uq_outputs.h"

#include <algorithm>
#include <array>
#include <cstdio>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>

#include "commands/common/logged_run.h"
#include "io/doc_rules.h"
#include "io/plot.h"
#include "io/safe_output.h"
#include "io/text_format.h"
#include "optimizer/evaluation_log.h"
#include "uq/statistics.h"

namespace sadfor::app {

using nlohmann::json;

namespace {

const char* const kQuantiles[] = {"0.001", "0.01", "0.05", "0.5", "0.95", "0.99"};
constexpr const char* kFailureModeRule =
    "Each run has one failure mode: early (the escapement failed, status runaway or tooth_skip, whatever its s; or a "
    "regular arming below the threshold), dud (never arms: stalled, jam, event_limit, time_limit), late (a regular "
    "arming beyond max_calibers), invalid (the model failed, penetration, or the sampled input was refused, "
    "invalid_input), or none. failure is their union; below_min means exactly early and above_max exactly late; "
    "late_or_dud is the event 'does not arm by the maximum'";

double s_calibers(const UqOptions& o, const UqEvaluation& e) {
  return e.result.safety_distance_m * 1000.0 / o.cases[e.case_index].caliber_mm;
}

/// The events counted for every sample, in output order; a point (one draw of the inputs) has an
/// event when at least one of its runs (one per case) has it.
enum PointEvent { kEarly, kDud, kLate, kInvalid, kFailure, kLateOrDud, kEventCount };
constexpr const char* kEventNames[kEventCount] = {"early", "dud", "late", "invalid", "failure", "late_or_dud"};
using EventFlags = std::array<bool, kEventCount>;

EventFlags run_events(const UqOptions& o, const UqEvaluation& e) {
  const uq::FailureMode m = failure_mode_of(o, e);
  EventFlags f{};
  f[kEarly] = m == uq::FailureMode::Early;
  f[kDud] = m == uq::FailureMode::Dud;
  f[kLate] = m == uq::FailureMode::Late;
  f[kInvalid] = m == uq::FailureMode::Invalid;
  f[kFailure] = uq::is_failure(m);
  f[kLateOrDud] = f[kLate] || f[kDud];
  return f;
}

using Evals = std::vector<const UqEvaluation*>;

/// The evaluations that form a plain random sample of the inputs for a case (nullopt: every case):
/// every evaluation for sampling and corners, the A and B blocks for sensitivity, level 0 of the
/// early run of that target for subset simulation (later levels are conditional samples).
Evals sample_of(const UqOptions& o, const UqRun& run, std::optional<std::size_t> c) {
  std::optional<std::size_t> subset_run;
  if (o.method == UqMethod::Subset) {
    for (std::size_t r = 0; r < run.subset_runs.size(); ++r)
      if (run.subset_runs[r].event == "early" && (run.subset_runs[r].case_index == c || (o.cases.size() == 1 && !c))) {
        subset_run = r;
        break;
      }
  }
  Evals out;
  for (const UqEvaluation& e : run.evaluations) {
    if (c && e.case_index != *c) continue;
    if (o.method == UqMethod::Sensitivity && e.group > 1) continue;
    if (o.method == UqMethod::Subset && (!subset_run || e.run != *subset_run || e.group != 0)) continue;
    out.push_back(&e);
  }
  return out;
}

json moments(std::vector<double> v) {
  json j = {{"count", v.size()}};
  if (v.empty()) {
    j["mean"] = nullptr;
    j["std"] = nullptr;
    j["quantiles"] = nullptr;
    return j;
  }
  std::sort(v.begin(), v.end());
  j["mean"] = uq::mean(v);
  j["std"] = uq::stddev(v);
  json q = json::object();
  for (const char* p : kQuantiles) q[p] = uq::quantile_sorted(v, std::stod(p));
  j["quantiles"] = q;
  return j;
}

/// The regulation margins (docs/model.md 9.7) over every run of the sample that has one: a run
/// whose escapement failed has it too (<= 0), a run that never caught a tooth has none.
json margin_statistics(const Evals& ev) {
  std::vector<double> engagement, clearance;
  for (const UqEvaluation* e : ev) {
    if (e->invalid_input) continue;
    if (e->result.engagement_margin_mm) engagement.push_back(*e->result.engagement_margin_mm);
    if (e->result.double_contact_clearance_mm) clearance.push_back(*e->result.double_contact_clearance_mm);
  }
  return {{"over", "every run of the sample with a value (count), failures included; a run that caught no tooth has none"},
          {"engagement_margin_mm", moments(engagement)},
          {"double_contact_clearance_mm", moments(clearance)}};
}

json statistics(const UqOptions& o, const Evals& ev) {
  std::vector<double> s, t, n, cal;
  for (const UqEvaluation* e : ev) {
    if (!e->armed()) continue;
    s.push_back(e->result.safety_distance_m);
    t.push_back(e->result.arming_time_s);
    n.push_back(e->result.revolutions_to_arm);
    cal.push_back(s_calibers(o, *e));
  }
  return {{"over", "runs with status armed only (count); the other runs are failures, see probabilities"},
          {"safety_distance_m", moments(s)},
          {"arming_time_s", moments(t)},
          {"revolutions_to_arm", moments(n)},
          {"safety_distance_calibers", moments(cal)},
          {"margins", margin_statistics(ev)}};
}

json statuses(const Evals& ev) {
  std::map<std::string, std::size_t> counts;
  for (const UqEvaluation* e : ev) ++counts[e->status()];
  json j = json::object();
  for (const auto& [k, n] : counts) j[k] = n;
  return j;
}

json interval_entry(const uq::Interval& i, const std::string& method) {
  return {{"estimate", i.estimate}, {"lower95", i.lower}, {"upper95", i.upper}, {"method", method}};
}

json no_maximum() {
  return {{"estimate", 0.0}, {"lower95", 0.0}, {"upper95", 0.0}, {"method", "none: no max_calibers (the event is empty)"}};
}

/// The events of each point of a sample and the group (replicate) it was drawn in, in point order.
/// A sample is in evaluation order, which is point order (a point's runs are evaluated together),
/// so a point's runs are neighbours: one pass, no map of 2e6 points.
std::vector<std::pair<std::size_t, EventFlags>> point_events(const UqOptions& o, const Evals& ev) {
  std::vector<std::pair<std::size_t, EventFlags>> out;
  for (std::size_t i = 0; i < ev.size(); ++i) {
    if (i == 0 || ev[i]->point != ev[i - 1]->point) out.emplace_back(0, EventFlags{});
    auto& [group, f] = out.back();
    group = ev[i]->group;
    const EventFlags r = run_events(o, *ev[i]);
    for (int k = 0; k < kEventCount; ++k) f[k] = f[k] || r[k];
  }
  return out;
}

/// below_min and above_max are the names of early and late that earlier summaries used.
void add_aliases(json& j) {
  for (const auto& [alias, event] : {std::pair{"below_min", "early"}, std::pair{"above_max", "late"}}) {
    if (!j.contains(event)) continue;
    j[alias] = j.at(event);
    j[alias]["same_as"] = event;
  }
}

json sampled_probabilities(const UqOptions& o, const Evals& ev) {
  const auto pts = point_events(o, ev);
  json j = json::object();
  std::string method = "clopper_pearson";
  if (o.method == UqMethod::Lhs || o.method == UqMethod::Sobol)
    method += std::string(" (") + (o.replicates > 1 ? "pooled over the replicates of a " : "a ") + "randomised " + to_string(o.method) +
              " design, treated as independent draws)";
  if (o.method == UqMethod::Sensitivity) method += " (the A and B blocks of the Saltelli design, treated as independent draws)";
  if (pts.empty()) return j;
  const bool replicated = (o.method == UqMethod::Lhs || o.method == UqMethod::Sobol || o.method == UqMethod::MonteCarlo) && o.replicates >= 2;
  for (int k = 0; k < kEventCount; ++k) {
    if (k == kLate && !o.requirement.max_calibers) {
      j[kEventNames[k]] = no_maximum();
      continue;
    }
    std::size_t fails = 0;
    std::map<std::size_t, std::pair<std::size_t, std::size_t>> rep;  // replicate -> (fails, points)
    for (const auto& [group, f] : pts) {
      fails += f[k];
      rep[group].first += f[k];
      rep[group].second += 1;
    }
    json entry = interval_entry(uq::clopper_pearson(fails, pts.size()), method);
    entry["count"] = fails;
    entry["points"] = pts.size();
    // Replicates of a randomised design: R independent estimates give their own error bar.
    if (replicated) {
      std::vector<double> est;
      for (const auto& [r, c] : rep) est.push_back(static_cast<double>(c.first) / static_cast<double>(c.second));
      entry["replicate_estimates"] = est;
      entry["replicate_std_error"] = uq::stddev(est) / std::sqrt(static_cast<double>(est.size()));
    }
    j[kEventNames[k]] = entry;
  }
  add_aliases(j);
  return j;
}

json subset_entry(const uq::SubsetResult& r) {
  json j = {{"estimate", r.probability}, {"lower95", r.lower95}, {"upper95", r.upper95},
            {"method", r.reached_failure_domain ? "subset_simulation (lognormal interval from the c.o.v.)"
                                                : "subset_simulation stopped at max_levels: the estimate is an upper bound"},
            {"cov", r.cov}, {"evaluations", r.evaluations}, {"levels", r.levels.size()},
            {"reached_failure_domain", r.reached_failure_domain}};
  return j;
}

/// Sum of event probabilities (exact for the estimate of disjoint events, an upper bound of a
/// union): [largest lower95, sum of the upper95s], conservative by Bonferroni.
json summed(const json& j, std::initializer_list<const char*> parts, const std::string& method) {
  double p = 0, lo = 0, hi = 0;
  for (const char* k : parts) {
    p += j.at(k).at("estimate").get<double>();
    lo = std::max(lo, j.at(k).at("lower95").get<double>());
    hi += j.at(k).at("upper95").get<double>();
  }
  return {{"estimate", std::min(1.0, p)}, {"lower95", lo}, {"upper95", std::min(1.0, hi)}, {"method", method}};
}

/// early and late from their subset simulations; dud and invalid have no continuous limit state
/// (a run either arms or not), so they come from the crude Monte Carlo sample of the early run's
/// level 0 (Clopper-Pearson, resolving no less than about 3/N).
json subset_probabilities(const UqOptions& o, const UqRun& run, std::optional<std::size_t> c) {
  const UqSubsetRun* early = nullptr;
  const UqSubsetRun* late = nullptr;
  for (const UqSubsetRun& r : run.subset_runs)
    if (r.case_index == c || (o.cases.size() == 1 && !c)) (r.event == "early" ? early : late) = &r;
  json j = json::object();
  if (early == nullptr) return j;
  j["early"] = subset_entry(early->result);
  j["late"] = late != nullptr ? subset_entry(late->result) : no_maximum();
  const auto pts = point_events(o, sample_of(o, run, c));
  for (const int k : {kDud, kInvalid}) {
    std::size_t n = 0;
    for (const auto& [group, f] : pts) n += f[k];
    j[kEventNames[k]] = interval_entry(uq::clopper_pearson(n, pts.size()), "clopper_pearson over level 0 of the early subset simulation (crude Monte Carlo)");
    j[kEventNames[k]]["count"] = n;
    j[kEventNames[k]]["points"] = pts.size();
  }
  j["failure"] = summed(j, {"early", "dud", "late", "invalid"}, "sum of early, dud, late and invalid; interval [largest lower95, sum of upper95s] (conservative)");
  j["late_or_dud"] = summed(j, {"late", "dud"}, "sum of late and dud; interval [largest lower95, sum of upper95s] (conservative)");
  add_aliases(j);
  return j;
}

json index_entries(const UqOptions& o, const std::vector<uq::SobolIndex>& idx) {
  json j = json::object();
  for (std::size_t i = 0; i < idx.size(); ++i)
    j[o.inputs[i].key] = {{"first", idx[i].first}, {"total", idx[i].total},
                          {"first_ci95", {idx[i].first_ci95[0], idx[i].first_ci95[1]}},
                          {"total_ci95", {idx[i].total_ci95[0], idx[i].total_ci95[1]}}};
  return j;
}

/// Failures below which the indices of the failure indicator are not resolved: with a handful of
/// failing points the bootstrap resamples the same few ones and its interval collapses to a width
/// that says nothing (7 failures gave a total index of 0 [0, 0] where 35 gave 0.24 [0.04, 0.49]).
constexpr std::size_t kMinFailuresForIndices = 30;

/// Sobol indices of one target (a case, or the worst of all cases) on the safety distance and on
/// the failure indicator. The first need every run of the design to arm: a failed run has no
/// arming distance, and giving it one would invent data; they are refused (null, with the count)
/// otherwise. The second need kMinFailuresForIndices failing points in the A and B blocks.
void add_indices(const UqOptions& o, const UqRun& run, std::optional<std::size_t> c, json& block) {
  const std::size_t d = o.inputs.size(), n = o.samples, cases = o.cases.size();
  const uq::SaltelliDesign design = uq::saltelli_design(n, d, o.seed);
  std::vector<double> s(design.points.size()), fail(design.points.size());
  std::size_t failed = 0, failing_ab = 0;
  for (std::size_t p = 0; p < design.points.size(); ++p) {
    double worst = std::numeric_limits<double>::infinity();
    bool f = false, all_armed = true;
    for (std::size_t k = 0; k < cases; ++k) {
      if (c && k != *c) continue;
      const UqEvaluation& e = run.evaluations[p * cases + k];
      all_armed = all_armed && e.armed();
      f = f || run_events(o, e)[kFailure];
      if (e.armed()) worst = std::min(worst, c ? e.result.safety_distance_m : s_calibers(o, e));
    }
    failed += !all_armed;
    failing_ab += f && p < 2 * n;
    s[p] = worst;
    fail[p] = f ? 1.0 : 0.0;
  }
  uq::SobolIndicesOptions so;
  so.bootstrap = o.bootstrap;
  so.seed = o.seed;
  block["indices_output"] = c ? "safety_distance_m" : "minimum over the cases of safety_distance_calibers";
  block["indices_failed_runs"] = failed;
  if (failed > 0) {
    block["indices"] = nullptr;
    block["indices_note"] = std::to_string(failed) + " of " + std::to_string(design.points.size()) +
                            " design points did not arm in every case: indices of s are not computed (a failed run has no arming distance)";
  } else {
    try {
      block["indices"] = index_entries(o, uq::sobol_indices(design, s, so));
    } catch (const std::invalid_argument& e) {
      block["indices"] = nullptr;
      block["indices_note"] = e.what();
    }
  }
  block["failure_indices_failing_points"] = failing_ab;
  if (failing_ab < kMinFailuresForIndices) {
    block["failure_indices"] = nullptr;
    block["failure_indices_note"] = "not resolved: " + std::to_string(failing_ab) + " of the " + std::to_string(2 * n) +
                                    " points of the A and B blocks fail, fewer than " + std::to_string(kMinFailuresForIndices) +
                                    " (the bootstrap interval of so few failures is meaningless)";
    return;
  }
  try {
    block["failure_indices"] = index_entries(o, uq::sobol_indices(design, fail, so));
  } catch (const std::invalid_argument& e) {
    block["failure_indices"] = nullptr;
    block["failure_indices_note"] = std::string("indicator of failure: ") + e.what();
  }
}

/// Danger rank of a corner: early first, then an invalid run, a dud, and the regular armings by s.
std::pair<int, double> danger(const UqOptions& o, const UqEvaluation& e) {
  const uq::FailureMode m = failure_mode_of(o, e);
  const int rank = m == uq::FailureMode::Early ? 0 : m == uq::FailureMode::Invalid ? 1 : m == uq::FailureMode::Dud ? 2 : 3;
  return {rank, e.reached_arming() ? s_calibers(o, e) : 0.0};
}

json corner_worst(const UqOptions& o, const UqRun& run, const Evals& ev) {
  const UqEvaluation* worst = nullptr;
  std::array<std::size_t, kEventCount> count{};
  for (const UqEvaluation* e : ev) {
    const EventFlags f = run_events(o, *e);
    for (int k = 0; k < kEventCount; ++k) count[k] += f[k];
    if (worst == nullptr || danger(o, *e) < danger(o, *worst)) worst = e;
  }
  json j = {{"failing_points", count[kFailure]}, {"meets_requirement", count[kFailure] == 0}};
  for (const int k : {kEarly, kDud, kLate, kInvalid}) j[std::string(kEventNames[k]) + "_points"] = count[k];
  if (worst != nullptr) {
    json x = json::object();
    for (std::size_t i = 0; i < o.inputs.size(); ++i) x[o.inputs[i].key] = run.x(*worst)[i];
    j["worst"] = {{"point", std::size_t{worst->point}}, {"case", o.cases[worst->case_index].name}, {"inputs", x}, {"status", worst->status()},
                  {"failure_mode", uq::to_string(failure_mode_of(o, *worst))},
                  {"safety_distance_m", worst->reached_arming() ? json(worst->result.safety_distance_m) : json(nullptr)},
                  {"safety_distance_calibers", worst->reached_arming() ? json(s_calibers(o, *worst)) : json(nullptr)},
                  {"message", run.message(*worst)}};
  }
  return j;
}

json block_for(const UqOptions& o, const UqRun& run, std::optional<std::size_t> c) {
  Evals every;
  for (const UqEvaluation& e : run.evaluations)
    if (!c || e.case_index == *c) every.push_back(&e);
  const Evals sample = sample_of(o, run, c);
  json b = {{"evaluations", every.size()}, {"statuses", statuses(every)}, {"statistics", statistics(o, sample)}};
  b["statistics"]["sample"] = o.method == UqMethod::Subset ? "level 0 of the early subset simulation (crude Monte Carlo)"
                              : o.method == UqMethod::Sensitivity ? "the A and B blocks of the Saltelli design"
                              : o.method == UqMethod::Corners     ? "the corner points (descriptive only: no probability model)"
                                                                  : "every evaluation";
  if (o.method == UqMethod::Subset) {
    b["probabilities"] = subset_probabilities(o, run, c);
  } else if (o.method == UqMethod::Corners) {
    b["corners"] = corner_worst(o, run, every);
  } else {
    b["probabilities"] = sampled_probabilities(o, sample);
  }
  if (o.method == UqMethod::Sensitivity) add_indices(o, run, c, b);
  return b;
}


json method_json(const UqOptions& o) {
  // Corners are deterministic (uq files refuse a method.seed there): no seed is echoed for them.
  const json seed = o.method == UqMethod::Corners ? json() : json(o.seed);
  json m = {{"name", to_string(o.method)}, {"seed", seed}};
  switch (o.method) {
    case UqMethod::MonteCarlo:
    case UqMethod::Lhs:
    case UqMethod::Sobol:
      m["samples"] = o.samples;
      m["replicates"] = o.replicates;
      m["replicate_seeds"] = json::array();
      for (std::size_t r = 0; r < o.replicates; ++r) m["replicate_seeds"].push_back(uq::replicate_seed(o.seed, r));
      break;
    case UqMethod::Subset:
      m["samples_per_level"] = o.subset.samples_per_level;
      m["p0"] = o.subset.p0;
      m["max_levels"] = o.subset.max_levels;
      m["proposal_std"] = o.subset.proposal_std;
      m["limit_state"] = "early: g = s/d - min_calibers (1 + margin_fraction) for a regular arming, -inf for a runaway or tooth skip, the largest "
                         "finite double for a dud or invalid run; late: g = max_calibers - s/d for a regular arming, the largest finite double otherwise; "
                         "several cases: g is the minimum over the cases; the event is g <= 0. dud and invalid: level 0 of the early run";
      break;
    case UqMethod::Sensitivity:
      m["samples"] = o.samples;
      m["bootstrap"] = o.bootstrap;
      m["design"] = "Saltelli: A, B and AB_i blocks of N points each from a digitally shifted Sobol sequence; Jansen estimators";
      break;
    case UqMethod::Corners:
      m["mode"] = o.corners_one_at_a_time ? "one_at_a_time" : "vertices";
      m["sigmas"] = o.corners_sigmas;
      m["box"] = "the support of a bounded marginal, mean +- sigmas std of an unbounded one; correlation is not used";
      break;
  }
  return m;
}

}  // namespace

json distribution_json(const uq::DistributionSpec& s) {
  json j = {{"distribution", uq::to_string(s.kind)}};
  switch (s.kind) {
    case uq::DistributionKind::Uniform: j["lower"] = s.lower; j["upper"] = s.upper; break;
    case uq::DistributionKind::Normal:
    case uq::DistributionKind::Lognormal: j["mean"] = s.mean; j["std"] = s.std; break;
    case uq::DistributionKind::TruncatedNormal: j["mean"] = s.mean; j["std"] = s.std; j["lower"] = s.lower; j["upper"] = s.upper; break;
    case uq::DistributionKind::Triangular: j["lower"] = s.lower; j["mode"] = s.mode; j["upper"] = s.upper; break;
    case uq::DistributionKind::Discrete: j["values"] = s.values; j["weights"] = s.weights; break;
  }
  return j;
}

std::vector<std::string> uq_output_names(const UqOptions& o) {
  std::vector<std::string> names = {"samples.csv", "summary.json", "summary.md", "evaluations.log"};
  std::vector<std::string> plots = {"uq_histogram", "uq_cdf", "uq_scatter"};
  if (o.method == UqMethod::Sensitivity) plots.push_back("uq_sensitivity");
  for (const std::string& p : plots)
    for (const char* ext : {".png", ".svg", ".dat"}) names.push_back(p + ext);
  return names;
}

json uq_summary(const UqOptions& o, const UqRun& run) {
  json inputs = json::array();
  for (std::size_t i = 0; i < o.inputs.size(); ++i) {
    json in = distribution_json(o.inputs[i].distribution);
    in["key"] = o.inputs[i].key;
    in["base_value"] = o.base_values[i];
    inputs.push_back(in);
  }
  json corr = nullptr;
  if (o.correlation.size() > 0) {
    corr = json::array();
    for (Eigen::Index i = 0; i < o.correlation.rows(); ++i) {
      json row = json::array();
      for (Eigen::Index j = 0; j < o.correlation.cols(); ++j) row.push_back(o.correlation(i, j));
      corr.push_back(row);
    }
  }
  json req = {{"min_calibers", o.requirement.min_calibers}, {"margin_fraction", o.requirement.margin_fraction},
              {"threshold_calibers", o.requirement.threshold_calibers()},
              {"max_calibers", o.requirement.max_calibers ? json(*o.requirement.max_calibers) : json(nullptr)},
              {"failure_modes", kFailureModeRule}};
  json cases = json::array();
  for (std::size_t c = 0; c < o.cases.size(); ++c) {
    json b = block_for(o, run, c);
    b["name"] = o.cases[c].name;
    b["launch"] = o.cases[c].launch;
    b["impact_law"] = o.cases[c].model.value("impact_law", o.base.at("model").value("impact_law", json("newton")));
    b["threshold_m"] = o.requirement.threshold_calibers() * o.cases[c].caliber_mm / 1000.0;
    cases.push_back(b);
  }
  json s = {{"name", o.name},
            {"title", o.title},
            {"file", escaped_text(o.file)},
            {"model_version", opt::kModelVersion},
            {"method", method_json(o)},
            {"seed", o.method == UqMethod::Corners ? json() : json(o.seed)},
            {"requirement", req},
            {"evaluations", run.evaluations.size()},
            {"points", run.points},
            {"cases", cases},
            {"all_cases", block_for(o, run, std::nullopt)},
            {"input", {{"uq", o.doc}, {"base", o.base}, {"inputs", inputs}, {"correlation", corr}}},
            {"log_audit", run.audit_report.is_null() ? unaudited_log_report() : run.audit_report}};
  s["all_cases"]["rule"] = "one point (draw of the inputs) fails when it fails in at least one case; statistics pool every case";
  if (o.method == UqMethod::Subset) {
    json runs = json::array();
    for (const UqSubsetRun& r : run.subset_runs) {
      json levels = json::array();
      for (const uq::SubsetLevel& l : r.result.levels)
        levels.push_back({{"threshold", l.threshold}, {"conditional_probability", l.conditional_probability}, {"cov", l.cov},
                          {"gamma", l.gamma}, {"acceptance_rate", l.acceptance_rate}});
      json e = subset_entry(r.result);
      e["event"] = r.event;
      e["case"] = r.case_index ? json(o.cases[*r.case_index].name) : json("all cases (worst)");
      e["level_details"] = levels;
      runs.push_back(e);
    }
    s["subset_runs"] = runs;
  }
  return s;
}

void write_uq_samples_csv(const UqOptions& o, const UqRun& run, const std::string& path) {
  StreamedFile file(path);
  std::ostringstream& os = file.out();
  os << "index,point," << (o.method == UqMethod::Subset ? "level,run" : o.method == UqMethod::Sensitivity ? "block,run" : "replicate,run")
     << ",case";
  for (const uq::UncertainInput& in : o.inputs) os << "," << in.key;
  os << ",status,failure_mode,arming_time_s,revolutions_to_arm,safety_distance_m,safety_distance_calibers,tooth_skips,cycles,"
        "engagement_margin_mm,double_contact_clearance_mm,key,message\n";
  // Every number reads back to the double the run used (shortest round-trip form), so that any row
  // can be rerun exactly and every count recomputed from this file.
  for (std::size_t i = 0; i < run.evaluations.size(); ++i) {
    const UqEvaluation& e = run.evaluations[i];
    os << i << "," << e.point << "," << e.group << "," << e.run << "," << csv_field(o.cases[e.case_index].name);
    for (double x : run.x(e)) os << "," << shortest(x);
    os << "," << e.status() << "," << uq::to_string(failure_mode_of(o, e));
    const auto opt_num = [](const std::optional<double>& v) { return v ? shortest(*v) : std::string(); };
    if (e.invalid_input) {
      os << ",,,,,,,,,";
    } else {
      if (!e.reached_arming()) {
        // The arming angle was not reached: no arming time or safety distance is written (a stall's
        // end time would read as an arming); the message says how the run ended.
        os << ",,,,";
      } else {
        // A regular arming, or a runaway's own (early) arming.
        os << "," << shortest(e.result.arming_time_s) << "," << shortest(e.result.revolutions_to_arm) << ","
           << shortest(e.result.safety_distance_m) << "," << shortest(s_calibers(o, e));
      }
      os << "," << e.result.tooth_skips << "," << e.result.cycles << "," << opt_num(e.result.engagement_margin_mm) << ","
         << opt_num(e.result.double_contact_clearance_mm) << "," << opt::key_hex(e.key);
    }
    os << "," << csv_field(run.message(e)) << "\n";
    file.line_done();
  }
  file.commit();
}

namespace {

/// A probability with three significant digits (they span 1e-7 to 1).
std::string g3(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

std::string prob_text(const json& p) {
  if (!p.is_object() || !p.contains("estimate")) return "-";
  return p.at("estimate").get<double>() == 0 && p.at("upper95").get<double>() == 0
             ? "0"
             : g3(p.at("estimate").get<double>()) + " [" + g3(p.at("lower95").get<double>()) + ", " + g3(p.at("upper95").get<double>()) + "]";
}

std::string stat_text(const json& st, const char* q) {
  if (st.at("safety_distance_m").at("mean").is_null()) return "-";
  const json& m = st.at("safety_distance_m");
  return q == nullptr ? fixed(m.at("mean").get<double>(), 2) + " ± " + fixed(m.at("std").get<double>(), 2)
                      : fixed(m.at("quantiles").at(q).get<double>(), 2);
}

std::string summary_md(const UqOptions& o, const json& s) {
  std::ostringstream md;
  md << "# " << o.title << "\n\nRegenerated by `sadfor uq " << o.file << "` (" << s.at("evaluations").get<std::size_t>()
     << " evaluations, method " << to_string(o.method)
     << (o.method == UqMethod::Corners ? std::string() : ", seed " + std::to_string(o.seed)) << "; every evaluation is in samples.csv).\n\n";
  if (!o.note.empty()) md << o.note << "\n\n";
  md << "Requirement: s >= " << num(o.requirement.threshold_calibers()) << " calibres (min_calibers " << num(o.requirement.min_calibers)
     << ", margin_fraction " << num(o.requirement.margin_fraction) << ")";
  if (o.requirement.max_calibers) md << " and s <= " << num(*o.requirement.max_calibers) << " calibres";
  md << ". " << kFailureModeRule << ".\n\n## Uncertain inputs\n\n| key | base | distribution |\n|---|---|---|\n";
  for (const json& in : s.at("input").at("inputs")) {
    json p = in;
    p.erase("key");
    p.erase("base_value");
    p.erase("distribution");
    md << "| " << in.at("key").get<std::string>() << " | " << num(in.at("base_value").get<double>()) << " | "
       << in.at("distribution").get<std::string>() << " " << p.dump() << " |\n";
  }
  md << "\n## Results\n\nProbabilities with their 95 % intervals (" << (o.method == UqMethod::Subset ? "subset simulation, lognormal interval from the c.o.v." : "Clopper-Pearson") << ");"
     << " s statistics over the armed runs of the sample (" << s.at("all_cases").at("statistics").at("sample").get<std::string>() << ").\n\n";
  md << "| case | evaluations | statuses | s mean ± std (m) | s q0.01 (m) | s q0.5 (m) | P(early) | P(dud) | P(late) | P(invalid) | P(failure) |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|\n";
  auto row = [&](const std::string& name, const json& b) {
    std::string st;
    for (const auto& [k, v] : b.at("statuses").items()) st += (st.empty() ? "" : ", ") + std::to_string(v.get<std::size_t>()) + " " + k;
    md << "| " << name << " | " << b.at("evaluations").get<std::size_t>() << " | " << st << " | " << stat_text(b.at("statistics"), nullptr)
       << " | " << stat_text(b.at("statistics"), "0.01") << " | " << stat_text(b.at("statistics"), "0.5") << " |";
    for (const char* p : {"early", "dud", "late", "invalid", "failure"})
      md << " " << (b.contains("probabilities") ? prob_text(b.at("probabilities").value(p, json())) : std::string("-")) << " |";
    md << "\n";
  };
  for (const json& b : s.at("cases")) row(b.at("name").get<std::string>(), b);
  if (o.cases.size() > 1) row("all cases", s.at("all_cases"));
  if (o.method == UqMethod::Subset) {
    md << "\n## Subset simulation runs\n\n| event | case | estimate | c.o.v. | evaluations | levels | conditional probabilities |\n|---|---|---|---|---|---|---|\n";
    for (const json& r : s.at("subset_runs")) {
      std::string cp;
      for (const json& l : r.at("level_details")) cp += (cp.empty() ? "" : ", ") + fixed(l.at("conditional_probability").get<double>(), 3);
      md << "| " << r.at("event").get<std::string>() << " | " << r.at("case").get<std::string>() << " | " << r.at("estimate").get<double>()
         << " | " << fixed(r.at("cov").get<double>(), 3) << " | " << r.at("evaluations").get<std::size_t>() << " | " << r.at("levels").get<std::size_t>()
         << " | " << cp << (r.at("reached_failure_domain").get<bool>() ? "" : " (max_levels reached: upper bound)") << " |\n";
    }
  }
  if (o.method == UqMethod::Corners) {
    md << "\n## Worst corner per case\n\n";
    for (const json& b : s.at("cases")) {
      const json& c = b.at("corners");
      md << "- " << b.at("name").get<std::string>() << ": " << c.at("failing_points").get<std::size_t>() << " of "
         << b.at("evaluations").get<std::size_t>() << " corners fail";
      if (c.contains("worst")) {
        const json& w = c.at("worst");
        md << "; worst: status " << w.at("status").get<std::string>();
        if (!w.at("safety_distance_m").is_null())
          md << ", s = " << fixed(w.at("safety_distance_m").get<double>(), 2) << " m (" << fixed(w.at("safety_distance_calibers").get<double>(), 1) << " cal)";
        md << " at " << w.at("inputs").dump();
      }
      md << "\n";
    }
  }
  if (o.method == UqMethod::Sensitivity) {
    auto table = [&](const std::string& name, const json& b) {
      md << "\n### " << name << "\n\n";
      for (const char* which : {"indices", "failure_indices"}) {
        md << (std::string(which) == "indices" ? "Output " + b.at("indices_output").get<std::string>() : std::string("Output: failure indicator")) << ": ";
        if (b.at(which).is_null()) {
          md << "not computed: " << b.value(std::string(which) + "_note", std::string()) << "\n\n";
          continue;
        }
        md << "\n\n| input | first order [95 %] | total [95 %] |\n|---|---|---|\n";
        for (const auto& [k, v] : b.at(which).items())
          md << "| " << k << " | " << fixed(v.at("first").get<double>(), 3) << " [" << fixed(v.at("first_ci95")[0].get<double>(), 3) << ", "
             << fixed(v.at("first_ci95")[1].get<double>(), 3) << "] | " << fixed(v.at("total").get<double>(), 3) << " ["
             << fixed(v.at("total_ci95")[0].get<double>(), 3) << ", " << fixed(v.at("total_ci95")[1].get<double>(), 3) << "] |\n";
        md << "\n";
      }
    };
    md << "\n## Sobol indices (Saltelli design, Jansen estimators, bootstrap intervals)\n";
    for (const json& b : s.at("cases")) table(b.at("name").get<std::string>(), b);
    if (o.cases.size() > 1) table("all cases", s.at("all_cases"));
  }
  return md.str();
}

/// What every plot of a run shares: the requirement (thr, drawn as the arrows in lines), the range
/// [lo, hi] of the distances in calibres of every run that reached the arming angle (runaways
/// included), the title and the requirement's axis label.
struct PlotFrame {
  double thr = 0, lo = 0, hi = 0;
  std::string lines, title, req_label;
};

/// How a run is drawn: a regular arming and a runaway at their s, the others (which have no
/// arming distance) as counted classes of their own.
enum PlotClass { kRegular, kRunaway, kSkipStopped, kDudClass, kInvalidClass, kClassCount };
constexpr const char* kClassLabels[kClassCount] = {"regular arming", "runaway (early, at its own s)",
                                                   "tooth skip, run stopped (early, no s)", "dud (never arms)",
                                                   "invalid (model failed or input refused)"};

PlotClass plot_class(const UqOptions& o, const UqEvaluation& e) {
  if (e.armed()) return kRegular;
  if (e.reached_arming()) return kRunaway;
  switch (failure_mode_of(o, e)) {
    case uq::FailureMode::Early: return kSkipStopped;
    case uq::FailureMode::Dud: return kDudClass;
    default: return kInvalidClass;
  }
}

/// "N dud, M invalid ..." of the runs of a sample that have no s, for a key: they are not drawn.
std::string unplotted_counts(const UqOptions& o, const Evals& ev) {
  std::array<std::size_t, kClassCount> n{};
  for (const UqEvaluation* e : ev) ++n[plot_class(o, *e)];
  std::string t;
  for (const int k : {kSkipStopped, kDudClass, kInvalidClass})
    if (n[k] > 0) t += (t.empty() ? "" : ", ") + std::to_string(n[k]) + " " + kClassLabels[k];
  return t.empty() ? t : " (not drawn: " + t + ")";
}

/// The dashed requirement lines: red at the threshold, blue at max_calibers when there is one.
std::string requirement_arrows(const UqOptions& o, double thr) {
  std::string lines = "set arrow from " + num(thr) + ", graph 0 to " + num(thr) + ", graph 1 nohead dt 2 lw 2 lc rgb 'red'\n";
  if (o.requirement.max_calibers)
    lines += "set arrow from " + num(*o.requirement.max_calibers) + ", graph 0 to " + num(*o.requirement.max_calibers) +
             ", graph 1 nohead dt 2 lw 2 lc rgb 'blue'\n";
  return lines;
}

/// Histogram: 40 bins of each case's sample, regular armings and runaways as separate bars.
void plot_histogram(const UqOptions& o, const std::vector<Evals>& samples, const PlotFrame& p, const std::string& out,
                    std::vector<std::string>& written) {
  constexpr int kBins = 40;
  const double width = (p.hi - p.lo) / kBins;
  std::ostringstream hist;
  for (std::size_t c = 0; c < samples.size(); ++c) {
    std::vector<std::size_t> regular(kBins, 0), runaway(kBins, 0);
    for (const UqEvaluation* e : samples[c]) {
      if (!e->reached_arming()) continue;
      const int b = std::clamp(static_cast<int>((s_calibers(o, *e) - p.lo) / width), 0, kBins - 1);
      ++(e->armed() ? regular : runaway)[b];
    }
    hist << "# " << o.cases[c].name << ": bin centre, regular armings, runaways\n";
    for (int b = 0; b < kBins; ++b) hist << num(p.lo + (b + 0.5) * width) << " " << regular[b] << " " << runaway[b] << "\n";
    hist << "\n\n";
  }
  write_file_atomically(path_in(out, "uq_histogram.dat"), hist.str());
  std::ostringstream gp;
  gp << "set title " << p.title << "set xlabel 'safety distance s (calibres); " << p.req_label << "' noenhanced\n"
     << "set ylabel 'runs per bin' noenhanced\nset grid\nset key top right noenhanced\nset style fill transparent solid 0.4\n" << p.lines
     << "set boxwidth " << num(width) << "\nplot ";
  const std::string dat = gp_quote(path_in(out, "uq_histogram.dat"));
  for (std::size_t c = 0; c < samples.size(); ++c)
    gp << (c ? ", " : "") << dat << " index " << c << " using 1:2 with boxes title " << gp_quote(o.cases[c].name + ": " + kClassLabels[kRegular] + unplotted_counts(o, samples[c]))
       << ", " << dat << " index " << c << " using 1:($3 > 0 ? $3 : 1/0) with boxes lc rgb 'red' title "
       << gp_quote(o.cases[c].name + ": " + kClassLabels[kRunaway]);
  render_plot(path_in(out, "uq_histogram"), gp.str(), written);
}

/// Empirical CDF of the arming distance, F(x) = P(S <= x), runaways at their own s; a run that never
/// arms has no s (s = infinity), so with duds the curve ends below 1 and the key gives their count.
void plot_cdf(const UqOptions& o, const std::vector<Evals>& samples, const PlotFrame& p, const std::string& out, std::vector<std::string>& written) {
  StreamedFile cdf_file(path_in(out, "uq_cdf.dat"));
  std::ostringstream& cdf = cdf_file.out();
  for (std::size_t c = 0; c < samples.size(); ++c) {
    std::vector<double> v;
    for (const UqEvaluation* e : samples[c])
      if (e->reached_arming()) v.push_back(s_calibers(o, *e));
    std::sort(v.begin(), v.end());
    const double n = static_cast<double>(samples[c].size());
    cdf << "# " << o.cases[c].name << ": s (calibres), P(S <= s)" << unplotted_counts(o, samples[c]) << "\n";
    for (std::size_t i = 0; i < v.size(); ++i) {
      cdf << num(v[i]) << " " << num((i + 1) / n) << "\n";
      cdf_file.line_done();
    }
    cdf << "\n\n";
  }
  cdf_file.commit();
  std::ostringstream gc;
  gc << "set title " << p.title << "set xlabel 's (calibres); " << p.req_label << "' noenhanced\n"
     << "set ylabel 'P(S <= s)' noenhanced\nset logscale y\nset grid\nset key top left noenhanced\n" << p.lines << "plot ";
  for (std::size_t c = 0; c < samples.size(); ++c)
    gc << (c ? ", " : "") << gp_quote(path_in(out, "uq_cdf.dat")) << " index " << c << " using 1:2 with steps lw 2 title "
       << gp_quote(o.cases[c].name + unplotted_counts(o, samples[c]));
  render_plot(path_in(out, "uq_cdf"), gc.str(), written);
}

/// s against each input, every evaluation, one marker a class; the runs without an s are drawn in
/// a band above the top of the s axis, each class with its own marker.
void plot_scatter(const UqOptions& o, const UqRun& run, const PlotFrame& p, const std::string& out, std::vector<std::string>& written) {
  const double band = p.hi + 0.08 * (p.hi - p.lo);
  StreamedFile sc_file(path_in(out, "uq_scatter.dat"));
  std::ostringstream& sc = sc_file.out();
  for (std::size_t i = 0; i < o.inputs.size(); ++i) {
    sc << "# " << o.inputs[i].key << ": x, s_cal (the band " << num(band) << " for a run without s), class (0 regular, 1 runaway, 2 skip stopped, 3 dud, 4 invalid), case\n";
    for (const UqEvaluation& e : run.evaluations) {
      sc << num(run.x(e)[i]) << " " << num(e.reached_arming() ? s_calibers(o, e) : band) << " " << plot_class(o, e) << " " << e.case_index << "\n";
      sc_file.line_done();
    }
    sc << "\n\n";
  }
  sc_file.commit();
  std::array<std::size_t, kClassCount> n{};
  for (const UqEvaluation& e : run.evaluations) ++n[plot_class(o, e)];
  const char* style[kClassCount] = {"pt 7 ps 0.3 lc rgb '#3060a0'", "pt 2 ps 0.6 lc rgb 'red'", "pt 6 ps 0.6 lc rgb 'red'",
                                    "pt 3 ps 0.6 lc rgb 'black'", "pt 4 ps 0.6 lc rgb '#909090'"};
  const std::size_t d = o.inputs.size();
  const std::size_t cols = static_cast<std::size_t>(std::ceil(std::sqrt(static_cast<double>(d))));
  const std::size_t rows = (d + cols - 1) / cols;
  std::ostringstream gs;
  gs << "set multiplot layout " << rows << "," << cols << " title " << p.title
     << "set grid\nset xtics rotate by -35 font ',8'\nset format x '%.4g'\nset key outside bottom center horizontal font ',7' noenhanced\n";
  for (std::size_t i = 0; i < d; ++i) {
    gs << "set xlabel " << gp_quote(o.inputs[i].key) << " noenhanced\nset ylabel 's (cal)' noenhanced\n" << "unset arrow\n"
       << "set arrow from graph 0, first " << num(p.thr) << " to graph 1, first " << num(p.thr) << " nohead dt 2 lc rgb 'red'\n";
    if (o.requirement.max_calibers)
      gs << "set arrow from graph 0, first " << num(*o.requirement.max_calibers) << " to graph 1, first " << num(*o.requirement.max_calibers)
         << " nohead dt 2 lc rgb 'blue'\n";
    if (i == 1) gs << "unset key\n";  // the legend once, under the first panel
    gs << "plot ";
    bool first = true;
    for (int k = 0; k < kClassCount; ++k) {
      if (n[k] == 0) continue;
      const std::string where = k >= kSkipStopped ? " (band above the axis)" : "";
      gs << (first ? "" : ", ") << gp_quote(path_in(out, "uq_scatter.dat")) << " index " << i << " using 1:($3 == " << k
         << " ? $2 : 1/0) with points " << style[k] << " title " << gp_quote(std::to_string(n[k]) + " " + kClassLabels[k] + where);
      first = false;
    }
    gs << "\n";
  }
  gs << "unset multiplot";
  render_plot(path_in(out, "uq_scatter"), gs.str(), written);
}

/// The Sobol indices of each case, on s where it has them and else on the failure indicator; a
/// case with neither is left out, and no file is written when no case has any.
void plot_sensitivity(const json& s, const std::string& title, const std::string& out, std::vector<std::string>& written) {
  std::ostringstream si;
  std::vector<std::pair<std::string, const json*>> blocks;
  for (const json& b : s.at("cases")) blocks.emplace_back(b.at("name").get<std::string>(), &b);
  std::size_t shown = 0;
  for (const auto& [name, b] : blocks) {
    const bool on_s = !b->at("indices").is_null();
    const json& idx = on_s ? b->at("indices") : b->at("failure_indices");
    if (idx.is_null()) continue;
    si << "# " << name << (on_s ? " (output s)" : " (output: failure indicator)") << ", ranked by total index\n";
    std::vector<std::pair<std::string, json>> ranked;
    for (const auto& [k, v] : idx.items()) ranked.emplace_back(k, v);
    std::stable_sort(ranked.begin(), ranked.end(), [](const auto& a, const auto& b) {
      return a.second.at("total").template get<double>() > b.second.at("total").template get<double>();
    });
    for (const auto& [k, v] : ranked)
      si << gp_quote(k) << " " << num(v.at("first").get<double>()) << " " << num(v.at("first_ci95")[0].get<double>()) << " "
         << num(v.at("first_ci95")[1].get<double>()) << " " << num(v.at("total").get<double>()) << " "
         << num(v.at("total_ci95")[0].get<double>()) << " " << num(v.at("total_ci95")[1].get<double>()) << "\n";
    si << "\n\n";
    ++shown;
  }
  if (shown == 0) return;
  write_file_atomically(path_in(out, "uq_sensitivity.dat"), si.str());
  std::ostringstream gb;
  gb << "set multiplot layout " << shown << ",1 title " << title
     << "set style data histograms\nset style histogram errorbars gap 2 lw 1\nset style fill solid 0.6 border -1\n"
        "set xzeroaxis\nset grid y\nset key top right noenhanced\nset xtics rotate by -30 noenhanced\nset ylabel 'Sobol index'\n";
  std::size_t k = 0;
  for (const auto& [name, b] : blocks) {
    const bool on_s = !b->at("indices").is_null();
    if (!on_s && b->at("failure_indices").is_null()) continue;
    gb << "set title " << gp_quote(name + (on_s ? ": output s" : ": output failure indicator")) << " noenhanced\n"
       << "plot " << gp_quote(path_in(out, "uq_sensitivity.dat")) << " index " << k << " using 2:3:4:xtic(1) title 'first order', '' index "
       << k << " using 5:6:7 title 'total'\n";
    ++k;
  }
  gb << "unset multiplot";
  render_plot(path_in(out, "uq_sensitivity"), gb.str(), written);
}

/// The plots. s is shown in calibres, so that one requirement line serves every case.
void write_plots(const UqOptions& o, const UqRun& run, const json& s, const std::string& out, std::vector<std::string>& written) {
  PlotFrame p;
  p.thr = o.requirement.threshold_calibers();
  p.lines = requirement_arrows(o, p.thr);
  std::vector<Evals> samples;
  p.lo = std::numeric_limits<double>::infinity();
  p.hi = -p.lo;
  for (std::size_t c = 0; c < o.cases.size(); ++c) {
    samples.push_back(sample_of(o, run, c));
    for (const UqEvaluation* e : samples.back())
      if (e->reached_arming()) {
        p.lo = std::min(p.lo, s_calibers(o, *e));
        p.hi = std::max(p.hi, s_calibers(o, *e));
      }
  }
  if (!(p.hi >= p.lo)) return;  // nothing reached the arming angle: no distribution to draw
  if (p.hi == p.lo) p.hi = p.lo + 1;
  p.title = gp_quote(o.title) + " noenhanced\n";
  p.req_label = "min " + num(p.thr) + " cal (red dashed)";
  if (o.requirement.max_calibers) p.req_label += ", max " + num(*o.requirement.max_calibers) + " cal (blue dashed)";
  plot_histogram(o, samples, p, out, written);
  plot_cdf(o, samples, p, out, written);
  plot_scatter(o, run, p, out, written);
  if (o.method == UqMethod::Sensitivity) plot_sensitivity(s, p.title, out, written);
}

}  // namespace

std::vector<std::string> write_uq_outputs(const UqOptions& o, const UqRun& run, const json& summary, const std::string& out) {
  std::vector<std::string> written = {path_in(out, "samples.csv"), path_in(out, "summary.json"), path_in(out, "summary.md")};
  write_uq_samples_csv(o, run, written[0]);
  write_file_atomically(written[1], summary.dump(2) + "\n");
  write_file_atomically(written[2], summary_md(o, summary));
  if (!have_gnuplot()) return written;  // the command's result gives the notice
  write_plots(o, run, summary, out, written);
  return written;
}

std::string uq_evaluation_count(const UqRun& run) {
  // A point's runs are neighbours in evaluation order (point_events): count each point's run.
  std::map<std::size_t, std::size_t> points_with;  // number of cases -> points run under that many
  const std::vector<UqEvaluation>& ev = run.evaluations;
  for (std::size_t i = 0, j = 0; i < ev.size(); i = j) {
    while (j < ev.size() && ev[j].point == ev[i].point) ++j;
    ++points_with[j - i];
  }
  std::string s = std::to_string(run.evaluations.size()) + " evaluations (";
  if (points_with.empty()) s += "0 points";
  for (auto it = points_with.begin(); it != points_with.end(); ++it)
    s += (it == points_with.begin() ? "" : " + ") + std::to_string(it->second) + " points x " + std::to_string(it->first) +
         (it->first == 1 ? " case" : " cases");
  return s + ")";
}

std::string uq_console_summary(const json& s) {
  std::ostringstream os;
  auto line = [&](const std::string& name, const json& b) {
    os << "  " << name << ":";
    for (const auto& [k, v] : b.at("statuses").items()) os << " " << v.get<std::size_t>() << " " << k;
    if (b.contains("probabilities"))
      for (const char* p : {"early", "dud", "late", "invalid", "failure"})
        if (b.at("probabilities").contains(p)) os << "; P(" << p << ") = " << prob_text(b.at("probabilities").at(p));
    if (b.contains("corners")) os << "; " << b.at("corners").at("failing_points").get<std::size_t>() << " failing corners";
    os << "\n";
  };
  for (const json& b : s.at("cases")) line(b.at("name").get<std::string>(), b);
  if (s.at("cases").size() > 1) line("all cases", s.at("all_cases"));
  return os.str();
}

}  // namespace sadfor::app
