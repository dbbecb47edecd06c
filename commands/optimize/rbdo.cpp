#include "commands/optimize/rbdo.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>
#include <stdexcept>

#include "commands/common/outcome_memo.h"
#include "commands/common/progress.h"
#include "commands/common/version.h"
#include "commands/study/study_outputs.h"
#include "commands/uq/uq_outputs.h"
#include "io/key_path.h"
#include "core/escapement.h"
#include "io/config_json.h"
#include "io/doc_rules.h"
#include "io/plot.h"
#include "io/safe_output.h"
#include "io/text_format.h"
#include "optimizer/evaluation_log.h"
#include "optimizer/evaluator.h"
#include "uq/input_model.h"
#include "uq/statistics.h"

namespace sadfor::app {

using nlohmann::json;

namespace {

constexpr const char* kPalletKeys[] = {"design.c_deviation_mm", "design.alpha_en_deviation_deg", "design.alpha_ex_deviation_deg"};

std::optional<uq::SamplingMethod> sampling_method(const std::string& s) {
  if (s == "sobol") return uq::SamplingMethod::Sobol;
  if (s == "lhs") return uq::SamplingMethod::LatinHypercube;
  if (s == "monte_carlo") return uq::SamplingMethod::MonteCarlo;
  return std::nullopt;
}

/// The reference design of a variant: base's design clamped into the box (as check_box uses).
std::vector<double> reference_x(const opt::RobustSpec& spec) {
  std::vector<double> ref;
  for (std::size_t i = 0; i < spec.variables.size(); ++i) {
    const std::string& v = spec.variables[i];
    const double b = v == "b_mm" ? spec.base.design.b_mm : v == "lambda_deg" ? spec.base.design.lambda_deg : spec.base.design.L_prime_mm;
    ref.push_back(std::clamp(b, spec.lower[i], spec.upper[i]));
  }
  return ref;
}

/// The nominal simulate document of a candidate in case k. Its pallet stays constructed, so that
/// the sampled lambda and L' rebuild it; c and the angles carry tolerances as the deviations of
/// the constructed pallet (docs/model.md (M9)), written here as 0.
json nominal_document(const opt::RobustPalletProblem& p, const std::vector<double>& x, std::size_t k) {
  json doc = input_to_json(p.input_for(x, k));
  add_pallet_deviation_keys(doc);
  return doc;
}

double force_of(const SimulationResult& r, opt::ForceMeasure m) {
  switch (m) {
    case opt::ForceMeasure::Pn: return r.max_Pn_N;
    case opt::ForceMeasure::F12: return r.max_F12_N;
    case opt::ForceMeasure::F23: return r.max_F23_N;
    case opt::ForceMeasure::Largest: return std::max({r.max_F12_N, r.max_F23_N, r.max_Pn_N});
  }
  return 0;
}

/// Runs sample points (input values in input order) at a design in every case through the evaluator
/// and the log; sample-major results.
class PointRunner {
 public:
  PointRunner(const opt::RobustPalletProblem& p, const RbdoOptions& r, opt::EvaluationLog& log, const opt::EvaluatorOptions& eo)
      : p_(p), r_(r), log_(log), eo_(eo) {}

  std::vector<uq::SampleRun> run(const std::vector<double>& x, const std::vector<std::vector<double>>& values) const {
    const std::size_t nc = p_.spec().scenarios.size();
    const std::vector<std::optional<json>> nominal = nominal_documents(x);
    std::vector<uq::SampleRun> out(values.size() * nc);
    const double caliber_mm = p_.spec().caliber_mm;
    opt::for_each_index(out.size(), eo_, [&](std::size_t idx) {
      const std::size_t j = idx / nc, k = idx % nc;
      if (!nominal[k]) return;
      const PointRun pr = run_point(*nominal[k], values[j]);
      if (!pr.result) return;  // an input the checks refuse is a failure, never a crash
      const SimulationResult& res = *pr.result;
      uq::SampleRun& s = out[idx];
      s.status = res.status;
      s.s_calibers = res.safety_distance_m * 1000.0 / caliber_mm;
      s.peak_force_N = force_of(res, p_.spec().force_measure);
      s.engagement_margin_mm = res.engagement_margin_mm;
      s.double_contact_clearance_mm = res.double_contact_clearance_mm;
    });
    return out;
  }

  /// The same runs as uq evaluations of run (the values each input took, status, result), for the
  /// verification's uq outputs; the simulations come from the log.
  void evaluations(const std::vector<double>& x, const std::vector<std::vector<double>>& values, UqRun& run) const {
    const std::size_t nc = p_.spec().scenarios.size();
    const std::vector<std::optional<json>> nominal = nominal_documents(x);
    const std::size_t d = r_.inputs.inputs.size();
    run.evaluations.assign(values.size() * nc, UqEvaluation{});
    run.dim = d;
    run.xs.assign(run.evaluations.size() * d, 0.0);
    MessageTable messages(run);
    opt::for_each_index(run.evaluations.size(), eo_, [&](std::size_t idx) {
      UqEvaluation& e = run.evaluations[idx];
      e.point = static_cast<std::uint32_t>(idx / nc);
      e.case_index = static_cast<std::uint32_t>(idx % nc);
      const auto put_x = [&](const std::vector<double>& v) { std::copy(v.begin(), v.end(), run.xs.begin() + static_cast<std::ptrdiff_t>(idx * d)); };
      put_x(values[e.point]);
      e.invalid_input = true;
      if (!nominal[e.case_index]) {
        e.message = messages.id("the candidate's own geometry fails the input checks");
        return;
      }
      PointRun pr = run_point(*nominal[e.case_index], values[e.point]);
      put_x(pr.values);
      e.message = messages.id(pr.refusal);
      if (!pr.result) return;
      e.invalid_input = false;
      e.result = UqOutcome::of(*pr.result);
      e.key = evaluation_key_number(pr.key);
      e.message = messages.id(pr.result->message);
    });
  }

 private:
  /// One sample point at a nominal document: the values the inputs took (a centred input is a
  /// deviation around the candidate's own value), and the result, or why the checks refused it.
  struct PointRun {
    std::vector<double> values;
    std::optional<SimulationResult> result;
    std::string key, refusal;
  };

  /// The nominal document of each case at x; none where the candidate's own geometry fails the
  /// checks (it then fails in every sample point).
  std::vector<std::optional<json>> nominal_documents(const std::vector<double>& x) const {
    std::vector<std::optional<json>> nominal(p_.spec().scenarios.size());
    for (std::size_t k = 0; k < nominal.size(); ++k)
      if (validate(p_.input_for(x, k)).empty()) nominal[k] = nominal_document(p_, x, k);
    return nominal;
  }

  PointRun run_point(json doc, const std::vector<double>& v) const {
    PointRun pr;
    for (std::size_t i = 0; i < v.size(); ++i) {
      const std::string& key = r_.inputs.inputs[i].key;
      json value;
      if (r_.centred[i])
        value = find_key_path(doc, key)->get<double>() + (v[i] - r_.inputs.base_values[i]);
      else
        value = r_.inputs.integer_input[i] ? json(static_cast<long long>(std::llround(v[i]))) : json(v[i]);
      pr.values.push_back(value.get<double>());
      set_key_path(doc, key, value, key);
    }
    SimulationInput in;
    try {
      in = checked_input(doc);
    } catch (const InputError& e) {
      pr.refusal = e.what();
      return pr;
    }
    const std::string input_doc = input_to_json(in).dump();
    pr.key = opt::evaluation_key(input_doc);
    if (std::optional<SimulationResult> found = log_.size() > 0 ? log_.find(input_doc) : std::nullopt) {
      pr.result = std::move(*found);
    } else {
      // The interrupt abandons a run in flight (SimulationCancelled): it is neither logged nor counted.
      RunOptions ro;
      ro.cancel = eo_.cancel;
      pr.result = simulate(in, ro);
      log_.append(input_doc, *pr.result);
    }
    return pr;
  }

  const opt::RobustPalletProblem& p_;
  const RbdoOptions& r_;
  opt::EvaluationLog& log_;
  opt::EvaluatorOptions eo_;
};

json interval_json(const uq::Interval& i, const char* method) {
  return {{"estimate", i.estimate}, {"lower95", i.lower}, {"upper95", i.upper}, {"method", method}};
}

/// Runs (or points) per failure mode; early_or_invalid is what the verdict bounds.
struct ModeCounts {
  std::size_t early = 0, dud = 0, late = 0, invalid = 0, early_or_invalid = 0;
};

/// p_early, p_dud, p_late, p_invalid of counts out of n, each k/n with its Clopper-Pearson interval.
json mode_probabilities(const ModeCounts& c, std::size_t n) {
  const auto cp = [n](std::size_t k) { return interval_json(uq::clopper_pearson(k, n), "clopper_pearson"); };
  return {{"p_early", cp(c.early)}, {"p_dud", cp(c.dud)}, {"p_late", cp(c.late)}, {"p_invalid", cp(c.invalid)}};
}

/// The modes of the sample points over the cases: a point fails a mode when it does in any case.
ModeCounts point_modes(const std::vector<uq::SampleRun>& runs, std::size_t nc, const uq::ReliabilitySpec& spec) {
  ModeCounts c;
  for (std::size_t j = 0; j < runs.size() / nc; ++j) {
    bool e = false, d = false, l = false, v = false;
    for (std::size_t k = 0; k < nc; ++k) {
      const uq::FailureMode m = uq::run_mode(runs[j * nc + k], spec);
      e = e || m == uq::FailureMode::Early;
      d = d || m == uq::FailureMode::Dud;
      l = l || m == uq::FailureMode::Late;
      v = v || m == uq::FailureMode::Invalid;
    }
    c.early += e;
    c.dud += d;
    c.late += l;
    c.invalid += v;
    c.early_or_invalid += e || v;
  }
  return c;
}

/// The report of one case: counts and probabilities per mode, every estimator's P(early) and the
/// statistics of s.
json case_report(const std::vector<uq::SampleRun>& rk, const uq::ReliabilitySpec& spec) {
  const std::size_t ns = rk.size();
  std::vector<double> s_all;  // as the tail sees them: escapement failures and invalid runs at 0, duds left out
  for (const uq::SampleRun& s : rk) {
    const uq::FailureMode m = uq::run_mode(s, spec);
    if (s.armed()) s_all.push_back(s.s_calibers);
    else if (m != uq::FailureMode::Dud) s_all.push_back(0.0);
  }
  std::sort(s_all.begin(), s_all.end());
  uq::ReliabilitySpec normal = spec, lower = spec, lognormal = spec;
  lognormal.estimator = uq::TailEstimator::Lognormal;
  normal.estimator = uq::TailEstimator::Normal;
  lower.estimator = uq::TailEstimator::LowerNormal;
  const uq::CaseTail t = uq::case_tail(rk, spec);
  const uq::CaseTail tn = uq::case_tail(rk, normal);
  const uq::CaseTail tl = uq::case_tail(rk, lower);
  const uq::CaseTail tg = uq::case_tail(rk, lognormal);
  json q = json::object();
  if (!s_all.empty())
    for (const char* p : {"0.001", "0.01", "0.05", "0.5"}) q[p] = uq::quantile_sorted(s_all, std::stod(p));
  json c = {{"samples", ns},
            {"failed", t.failed},
            {"early", t.early},
            {"early_escapement_failures", t.early_failed},
            {"dud", t.dud},
            {"late", t.late},
            {"invalid", t.invalid},
            {"engagement_margin_runs", t.margin_runs},
            {"engagement_margin_q_mm", t.q_margin_mm},
            {"double_contact_clearance_runs", t.clearance_runs},
            {"double_contact_clearance_q_mm", t.q_clearance_mm},
            {"p_early_normal_tail", tn.p_early_model},
            {"p_early_lower_normal_tail", tl.p_early_model},
            {"p_early_lognormal_tail", tg.p_early_model},
            {"median_calibers", t.median_calibers},
            {"mean_calibers", t.mean_calibers},
            {"std_calibers", t.std_calibers},
            {"q_low_calibers", t.q_low_calibers},
            {"q_low_normal_calibers", tn.q_low_calibers},
            {"q_low_lower_normal_calibers", tl.q_low_calibers},
            {"q_low_lognormal_calibers", tg.q_low_calibers},
            {"quantiles_calibers", q},
            {"peak_force_N", t.peak_force_N}};
  c.update(mode_probabilities({t.early, t.dud, t.late, t.invalid, t.early + t.invalid}, ns));
  return c;
}

/// The report of one sample at one design: per case and over every case.
json sample_report(const std::vector<uq::SampleRun>& runs, std::size_t nc, const uq::ReliabilitySpec& spec, const std::string& method,
                   std::uint64_t seed) {
  const std::size_t ns = runs.size() / nc;
  json cases = json::array();
  for (std::size_t k = 0; k < nc; ++k) {
    std::vector<uq::SampleRun> rk;
    for (std::size_t j = 0; j < ns; ++j) rk.push_back(runs[j * nc + k]);
    cases.push_back(case_report(rk, spec));
  }
  const ModeCounts c = point_modes(runs, nc, spec);
  json j = {{"method", method}, {"seed", seed}, {"samples", ns}, {"cases", cases},
            {"early", c.early}, {"dud", c.dud}, {"late", c.late}, {"invalid", c.invalid}, {"early_or_invalid", c.early_or_invalid}};
  j.update(mode_probabilities(c, ns));
  j["p_early_or_invalid"] = interval_json(uq::clopper_pearson(c.early_or_invalid, ns), "clopper_pearson");
  return j;
}

/// The smallest n whose two-sided 95 % Clopper-Pearson upper bound at zero failures, 1 - 0.025^(1/n),
/// is at most p: n >= ln(0.025) / ln(1 - p).
std::size_t zero_failure_samples(double p) { return static_cast<std::size_t>(std::ceil(std::log(0.025) / std::log1p(-p))); }

}  // namespace

std::optional<RbdoOptions> load_rbdo_options(const OptimizeFile& f) {
  const json& d = f.doc;
  const std::string W = f.file + ":";
  const json& req = d.at("requirement");
  if (!req.contains("probability")) {
    for (const char* k : {"inputs", "correlation"})
      if (d.contains(k)) reject(W + " " + k, d.at(k), "uncertain inputs need a reliability requirement (requirement.probability)");
    return std::nullopt;
  }
  const std::string w = W + " requirement.probability";
  if (f.mode != "optimize") reject(w, req.at("probability"), "a reliability requirement needs mode \"optimize\"");
  const json& pr = req.at("probability");
  if (!pr.is_object()) reject(w, pr, "must be an object {early_max, dud_max, samples, method, seed, estimator, verify}");
  only_keys(pr, w, {"early_max", "below_min_max", "dud_max", "min_engagement_margin_mm", "min_double_contact_clearance_mm", "samples", "method",
                    "seed", "estimator", "force", "rounds", "verify"});
  RbdoOptions r;
  // below_min_max is an alias of early_max; one of them, not both.
  if (pr.contains("early_max") && pr.contains("below_min_max"))
    reject(w + ".early_max", pr.at("early_max"), "give early_max or its alias below_min_max, not both (below_min_max is " + pr.at("below_min_max").dump() + ")");
  const std::string early_key = pr.contains("below_min_max") ? "below_min_max" : "early_max";
  r.early_max = finite_number(required(pr, early_key, w), w + "." + early_key);
  if (!(r.early_max > 0 && r.early_max < 0.5)) reject(w + "." + early_key, pr.at(early_key), "must be in (0, 0.5)");
  if (pr.contains("dud_max")) {
    r.dud_max = finite_number(pr.at("dud_max"), w + ".dud_max");
    if (!(r.dud_max > 0 && r.dud_max < 0.5)) reject(w + ".dud_max", pr.at("dud_max"), "must be in (0, 0.5)");
  }
  if (pr.contains("min_engagement_margin_mm")) {
    const json& m = pr.at("min_engagement_margin_mm");
    if (m.is_null()) {
      r.min_engagement_margin_mm.reset();
    } else {
      r.min_engagement_margin_mm = finite_number(m, w + ".min_engagement_margin_mm");
      if (!(*r.min_engagement_margin_mm >= 0 && *r.min_engagement_margin_mm < 1))
        reject(w + ".min_engagement_margin_mm", m, "must be in [0, 1) mm, or null for no margin constraint");
    }
  }
  if (pr.contains("min_double_contact_clearance_mm") && !pr.at("min_double_contact_clearance_mm").is_null()) {
    const json& m = pr.at("min_double_contact_clearance_mm");
    r.min_double_contact_clearance_mm = finite_number(m, w + ".min_double_contact_clearance_mm");
    if (!(*r.min_double_contact_clearance_mm >= 0 && *r.min_double_contact_clearance_mm < 1))
      reject(w + ".min_double_contact_clearance_mm", m, "must be in [0, 1) mm, or null for no clearance constraint");
  }
  r.samples = integer_in(required(pr, "samples", w), w + ".samples", 2, 100000);
  if (pr.contains("method")) {
    const json& m = pr.at("method");
    if (m == "subset")
      reject(w + ".method", m,
             "subset simulation is no common-random-number estimator (its Markov chains change with the design): sample with "
             "\"sobol\", \"lhs\" or \"monte_carlo\" and give \"subset\" as verify.method");
    const auto sm = m.is_string() ? sampling_method(m.get<std::string>()) : std::nullopt;
    if (!sm) reject(w + ".method", m, "must be \"sobol\", \"lhs\" or \"monte_carlo\"");
    r.method = *sm;
  }
  if (pr.contains("seed")) r.seed = seed_value(pr.at("seed"), w + ".seed");
  if (pr.contains("estimator")) {
    const json& e = pr.at("estimator");
    const auto te = e.is_string() ? uq::parse_tail_estimator(e.get<std::string>()) : std::nullopt;
    if (!te) reject(w + ".estimator", e, "must be \"normal\", \"lognormal\", \"lower_normal\", \"empirical\" or \"count\"");
    r.estimator = *te;
  }
  if (pr.contains("force")) {
    if (!pr.at("force").is_boolean()) reject(w + ".force", pr.at("force"), "must be true or false");
    r.limit_force = pr.at("force").get<bool>();
  }
  r.verify_samples = std::max<std::size_t>(4 * r.samples, 1024);
  r.verify_seed = r.seed + 1;
  if (pr.contains("verify")) {
    const json& v = pr.at("verify");
    const std::string wv = w + ".verify";
    if (!v.is_object()) reject(wv, v, "must be an object {method, samples | samples_per_level, seed}");
    if (v.contains("method")) {
      const json& m = v.at("method");
      if (!m.is_string() || (m != "subset" && !sampling_method(m.get<std::string>())))
        reject(wv + ".method", m, "must be \"sobol\", \"lhs\", \"monte_carlo\" or \"subset\"");
      r.verify_method = m.get<std::string>();
    }
    if (r.verify_method == "subset")
      only_keys(v, wv, {"method", "seed", "samples_per_level", "p0", "max_levels", "proposal_std"});
    else
      only_keys(v, wv, {"method", "seed", "samples"});
    if (v.contains("samples")) r.verify_samples = integer_in(v.at("samples"), wv + ".samples", 2, 1000000);
    if (v.contains("seed")) r.verify_seed = seed_value(v.at("seed"), wv + ".seed");
    if (v.contains("samples_per_level")) r.verify_subset.samples_per_level = integer_in(v.at("samples_per_level"), wv + ".samples_per_level", 10, 1000000);
    if (v.contains("p0")) r.verify_subset.p0 = finite_number(v.at("p0"), wv + ".p0");
    if (v.contains("max_levels")) r.verify_subset.max_levels = integer_in(v.at("max_levels"), wv + ".max_levels", 1, 100);
    if (v.contains("proposal_std")) r.verify_subset.proposal_std = finite_number(v.at("proposal_std"), wv + ".proposal_std");
    if (v.contains("seed") && r.verify_seed == r.seed)
      reject(wv + ".seed", v.at("seed"), "must differ from requirement.probability.seed (the verification sample is independent)");
  }
  if (pr.contains("rounds")) r.rounds = integer_in(pr.at("rounds"), w + ".rounds", 1, 5);
  r.verify_subset.seed = r.verify_seed;
  if (const auto msg = r.verify_subset.validate()) throw InputError(w + ".verify." + *msg);

  // The uncertain inputs, parsed against the reference design's simulate document with its
  // constructed pallet written out (so that c_mm and the pallet angles may carry tolerances).
  const opt::RobustSpec& spec = f.specs.front();
  const opt::RobustPalletProblem p(spec);
  json base = nominal_document(p, reference_x(spec), 0);
  base.erase("launch");
  if (!d.contains("inputs")) reject(W + " inputs", nullptr, "is required with requirement.probability (the uncertain inputs, as in a uq file)");
  load_uq_inputs(d.at("inputs"), d.contains("correlation") ? &d.at("correlation") : nullptr, f.file, base, r.inputs, f.variants);
  for (const uq::UncertainInput& in : r.inputs.inputs) {
    bool c = std::find(std::begin(kPalletKeys), std::end(kPalletKeys), in.key) != std::end(kPalletKeys);
    for (const std::string& v : spec.variables) c = c || in.key == "design." + v;
    r.centred.push_back(c);
  }
  if (r.verify_method == "sobol" || r.method == uq::SamplingMethod::Sobol) {
    try {
      (void)uq::unit_sample(uq::SamplingMethod::Sobol, 1, r.inputs.inputs.size(), 0, 0);
    } catch (const std::invalid_argument& e) {
      reject(W + " inputs", std::to_string(r.inputs.inputs.size()) + " inputs", std::string("too many for the Sobol sequence: ") + e.what());
    }
  }
  // Every round searches on the in-loop sample and verifies its design on the fresh one.
  const double scenarios = static_cast<double>(spec.scenarios.size());
  const double search = static_cast<double>(r.samples) * scenarios * f.settings.nlopt.max_evaluations * f.settings.starts * f.specs.size();
  const double verify = scenarios * (r.verify_method == "subset" ? static_cast<double>(r.verify_subset.samples_per_level) * (1.0 + r.verify_subset.max_levels)
                                                                 : static_cast<double>(r.verify_samples));
  check_work_bound(w + ".samples", pr.at("samples"), "reliability-based optimization", static_cast<double>(r.rounds) * (search + verify),
                   "rounds x (samples x scenarios x max_evaluations x starts x variants + the verification's points x scenarios)");
  return r;
}

namespace {

/// The reliability problem of one spec: its box, the sample, the threshold and the limits.
uq::ReliabilitySpec reliability_spec(const opt::RobustSpec& s, const RbdoOptions& r, double in_loop_scale) {
  uq::ReliabilitySpec rs;
  rs.lower = s.lower;
  rs.upper = s.upper;
  rs.samples = r.samples;
  rs.cases = s.scenarios.size();
  rs.threshold_calibers = s.required_distance_m() / (s.caliber_mm * 1e-3);
  if (s.has_max_distance()) rs.max_calibers = s.max_calibers;
  rs.early_max = r.early_max * in_loop_scale;
  rs.dud_max = r.dud_max * in_loop_scale;
  rs.estimator = r.estimator;
  if (r.limit_force) rs.max_force_N = s.max_force_N;
  rs.min_engagement_margin_mm = r.min_engagement_margin_mm;
  rs.min_double_contact_clearance_mm = r.min_double_contact_clearance_mm;
  return rs;
}

/// The multistart search over every variant's reliability problem, its outcomes memoised.
std::vector<opt::StartResult> search_designs(const OptimizeFile& f, const std::vector<uq::ReliabilityProblem>& problems,
                                             OutcomeMemo<uq::ReliabilityOutcome>& outcomes, const LoggedRunOptions& oo) {
  const std::size_t per_start = static_cast<std::size_t>(f.settings.nlopt.max_evaluations);
  Progress progress("optimize " + f.name + " (reliability: designs, at most)", problems.size() * f.settings.starts * per_start, oo.progress);
  std::vector<opt::BoxProblem> boxes;
  for (std::size_t pi = 0; pi < problems.size(); ++pi) {
    const uq::ReliabilityProblem& p = problems[pi];
    boxes.push_back({memoised_objective(pi, [&p](const std::vector<double>& x) { return p.evaluate(x); },
                                        &uq::ReliabilityProblem::to_evaluation, outcomes, progress),
                     p.constraint_count(), p.bounds().first, p.bounds().second});
  }
  opt::MultistartSettings ms = f.settings;
  ms.threads = oo.threads;
  ms.cancel = oo.cancel;
  const std::vector<opt::StartResult> runs = opt::multistart(boxes, ms);
  progress.finish();
  return runs;
}

/// The limit state of a dud for subset simulation: far outside the failure domain (a dud never
/// arms, so it is no early arming), finite as subset_simulation requires.
constexpr double kDudLimitState = 1e9;

/// Subset verification: g = least over the cases of s - threshold in calibres, -inf for an early
/// escapement failure or an invalid run. P(dud), P(late) and P(invalid) come from its level 0, a
/// crude Monte Carlo sample of samples_per_level points.
json verify_by_subset(const RbdoOptions& r, const uq::InputModel& model, const PointRunner& pr, const uq::ReliabilitySpec& spec,
                      const std::vector<double>& x, std::size_t nc) {
  std::vector<uq::SampleRun> level0;
  const uq::BatchLimitState g = [&](const std::vector<std::vector<double>>& z) {
    std::vector<std::vector<double>> xs;
    for (const auto& zi : z) xs.push_back(model.from_standard_normal(zi));
    const std::vector<uq::SampleRun> rs = pr.run(x, xs);
    if (level0.empty()) level0 = rs;  // the first batch is level 0
    std::vector<double> out_g(z.size(), std::numeric_limits<double>::infinity());
    for (std::size_t j = 0; j < z.size(); ++j)
      for (std::size_t k = 0; k < nc; ++k) {
        const uq::SampleRun& s = rs[j * nc + k];
        const uq::FailureMode m = uq::run_mode(s, spec);
        const double gk = m == uq::FailureMode::Dud ? kDudLimitState
                          : (m == uq::FailureMode::Invalid || (m == uq::FailureMode::Early && !s.armed())) ? -std::numeric_limits<double>::infinity()
                                                                                                           : s.s_calibers - spec.threshold_calibers;
        out_g[j] = std::min(out_g[j], gk);
      }
    return out_g;
  };
  const uq::SubsetResult sr = uq::subset_simulation(model.dim(), g, r.verify_subset);
  const json l0 = sample_report(level0, nc, spec, "subset level 0", r.verify_seed);
  const json p_early = {{"estimate", sr.probability},       {"lower95", sr.lower95},
                        {"upper95", sr.upper95},            {"cov", sr.cov},
                        {"evaluations", sr.evaluations},    {"levels", sr.levels.size()},
                        {"reached_failure_domain", sr.reached_failure_domain}, {"method", "subset"},
                        {"counts", "early or invalid (g <= 0)"}};
  return {{"method", "subset"},          {"seed", r.verify_seed},          {"samples_per_level", r.verify_subset.samples_per_level},
          {"p0", r.verify_subset.p0},     {"p_early", p_early},             {"p_early_or_invalid", p_early},
          {"p_dud", l0.at("p_dud")},      {"p_late", l0.at("p_late")},      {"p_invalid", l0.at("p_invalid")},
          {"level0", l0}};
}

/// The fresh sample of a sampling verification: another seed (and usually more points), never seen
/// by the optimizer.
std::vector<std::vector<double>> fresh_sample(const RbdoOptions& r, const uq::InputModel& model) {
  std::vector<std::vector<double>> fresh;
  for (const auto& u : uq::unit_sample(*sampling_method(r.verify_method), r.verify_samples, model.dim(), r.verify_seed, 0))
    fresh.push_back(model.from_unit(u));
  return fresh;
}

json verify_design(const RbdoOptions& r, const uq::InputModel& model, const PointRunner& pr, const uq::ReliabilityProblem& rp,
                   const std::vector<double>& x, std::size_t nc) {
  if (r.verify_method == "subset") return verify_by_subset(r, model, pr, rp.spec(), x, nc);
  return sample_report(pr.run(x, fresh_sample(r, model)), nc, rp.spec(), r.verify_method, r.verify_seed);
}

/// Whether the in-loop sample can see its early_max target at all: the Clopper-Pearson upper bound
/// at zero early runs.
std::string in_loop_resolution(std::size_t samples, double early_max) {
  const double u0 = uq::clopper_pearson(0, samples).upper;
  if (u0 > early_max)
    return formatted("%zu samples cannot resolve early_max %.3g (upper95 at zero early runs %.3g; %zu needed); the in-loop estimate relies on "
                     "the tail estimator", samples, early_max, u0, zero_failure_samples(early_max));
  return formatted("%zu samples resolve early_max %.3g (upper95 at zero early runs %.3g)", samples, early_max, u0);
}

/// The verdict on the chosen design: verified when the verification's P(early) upper95 (an invalid
/// point counted as early) is at most early_max and its P(dud) estimate at most dud_max; feasible
/// when verified and every in-sample constraint holds.
struct Verdict {
  bool verified = false, feasible = false;
  std::vector<std::string> reasons;  ///< why it is not feasible, in words; empty when feasible
  json to_json(const RbdoOptions& r, const json& verification) const;
};

Verdict judge_design(const RbdoOptions& r, const json& verification, bool in_sample_feasible) {
  Verdict v;
  const double early_u = verification.at("p_early_or_invalid").at("upper95").get<double>();
  const double dud_e = verification.at("p_dud").at("estimate").get<double>();
  if (r.verify_method != "subset") {
    const std::size_t n = verification.at("samples").get<std::size_t>();
    if (uq::clopper_pearson(0, n).upper > r.early_max)
      v.reasons.push_back(formatted("the verification sample of %zu points cannot bound P(early) at early_max %.3g even with zero early runs: it "
                                    "needs at least %zu points (n >= ln(0.025)/ln(1 - early_max))", n, r.early_max, zero_failure_samples(r.early_max)));
  } else {
    // A subset estimate's c.o.v. from small levels is itself a noisy guess (an adversarial trial
    // verified a design with 10-point levels that a 400-point sample refuted), and level 0 alone
    // measures the duds: both need enough points before they can confirm anything.
    constexpr std::size_t kMinSubsetLevel = 500;
    const std::size_t n0 = r.verify_subset.samples_per_level;
    const std::size_t need = std::max(kMinSubsetLevel, zero_failure_samples(r.dud_max));
    if (n0 < need)
      v.reasons.push_back(formatted("a subset verification with %zu points per level cannot verify: its c.o.v. needs at least %zu points per "
                                    "level and its level 0 must bound P(dud) at dud_max %.3g; use samples_per_level >= %zu",
                                    n0, kMinSubsetLevel, r.dud_max, need));
  }
  if (early_u > r.early_max)
    v.reasons.push_back(formatted("verification P(early) upper95 %.3g > early_max %.3g", early_u, r.early_max));
  if (dud_e > r.dud_max) v.reasons.push_back(formatted("verification P(dud) estimate %.3g > dud_max %.3g", dud_e, r.dud_max));
  v.verified = v.reasons.empty();
  if (!in_sample_feasible) v.reasons.push_back("an in-sample constraint is violated (see constraints)");
  v.feasible = v.verified && in_sample_feasible;
  return v;
}

json Verdict::to_json(const RbdoOptions& r, const json& verification) const {
  return {{"verified", verified},
          {"feasible", feasible},
          {"rule", "verified when the verification's P(early) upper95 (an invalid point counted as early) <= early_max and its P(dud) "
                   "estimate <= dud_max; feasible when verified and every in-sample constraint holds; otherwise infeasible, exit status 3"},
          {"early_upper95", verification.at("p_early_or_invalid").at("upper95")},
          {"early_max", r.early_max},
          {"dud_estimate", verification.at("p_dud").at("estimate")},
          {"dud_max", r.dud_max},
          {"min_engagement_margin_mm", r.min_engagement_margin_mm ? json(*r.min_engagement_margin_mm) : json(nullptr)},
          {"min_double_contact_clearance_mm", r.min_double_contact_clearance_mm ? json(*r.min_double_contact_clearance_mm) : json(nullptr)},
          {"reasons", reasons}};
}

/// history.csv, the NLopt runs of best.json and the counts of designs asked for and feasible.
struct RbdoHistory {
  std::string csv;
  json nlopt_runs = json::array();
  std::size_t evaluations = 0, feasible_evals = 0;
};

/// The header of history.csv.
std::string history_header(const opt::RobustSpec& spec0, const uq::ReliabilityProblem& problem0) {
  std::ostringstream hist;
  hist << "round,variant,start,evaluation";
  for (const std::string& v : spec0.variables) hist << "," << v;
  hist << ",objective";
  for (const std::string& c : problem0.constraint_names()) hist << ",c_" << c;
  hist << ",feasible";
  for (const opt::Scenario& sc : spec0.scenarios) {
    const std::string tag = " [" + sc.name + " e_r=" + num(sc.restitution) + "]";
    for (const char* col : {"median_calibers", "q_low_calibers", "early", "dud", "late", "invalid", "p_early_model"}) hist << "," << csv_field(std::string(col) + tag);
  }
  hist << "\n";
  return hist.str();
}

// history.csv: one row per design the optimizer asked for in round `round`.
void append_history(RbdoHistory& h, const OptimizeFile& f, std::size_t round, const std::vector<opt::StartResult>& runs,
                    const OutcomeMemo<uq::ReliabilityOutcome>& outcomes) {
  std::ostringstream hist;
  for (const opt::StartResult& sr : runs) {
    h.evaluations += sr.run.history.size();
    for (std::size_t k = 0; k < sr.run.history.size(); ++k) {
      const auto& e = sr.run.history[k];
      const uq::ReliabilityOutcome& o = outcomes.at(sr.problem, e.x);
      h.feasible_evals += o.feasible();
      hist << round << "," << f.variants[sr.problem] << "," << sr.start << "," << k;
      for (double xi : e.x) hist << "," << num(xi);
      hist << "," << num(e.eval.objective);
      for (double c : e.eval.constraints) hist << "," << num(c);
      hist << "," << (o.feasible() ? 1 : 0);
      for (const uq::CaseTail& t : o.cases)
        hist << "," << num(t.median_calibers) << "," << num(t.q_low_calibers) << "," << t.early << "," << t.dud << "," << t.late << ","
             << t.invalid << "," << num(t.p_early_model);
      hist << "\n";
    }
    h.nlopt_runs.push_back({{"round", round},
                            {"variant", f.variants[sr.problem]},
                            {"start", sr.start},
                            {"x0", sr.x0},
                            {"ran", sr.ran},
                            {"return_name", sr.run.code_name},
                            {"success", sr.run.success},
                            {"message", sr.run.message},
                            {"evaluations", sr.run.history.size()},
                            {"best_x", sr.run.best_x},
                            {"best_objective", sr.run.best.objective},
                            {"best_violation", sr.run.best.violation()}});
  }
  h.csv += hist.str();
}

/// The chosen design of a reliability run: which problem it belongs to and its outcome.
struct RbdoBest {
  std::size_t problem = 0;
  const opt::RobustPalletProblem* bp = nullptr;
  const uq::ReliabilityProblem* rp = nullptr;
  std::vector<double> x;
  const uq::ReliabilityOutcome* outcome = nullptr;
  std::size_t nc = 0;
};

/// One round of the sequential loop: the search at the round's in-loop targets, its chosen design,
/// the verification and the verdict against the requirement.
struct RbdoRound {
  std::size_t index = 0;
  RbdoOptions r;  ///< the file's options
  std::vector<uq::ReliabilityProblem> problems;
  std::unique_ptr<OutcomeMemo<uq::ReliabilityOutcome>> outcomes;
  std::vector<opt::StartResult> runs;
  RbdoBest best;
  json in_sample, verification;
  bool in_sample_feasible = false;  ///< the design's in-sample runs meet every constraint at the requirement's targets
  Verdict verdict;
  double optimize_seconds = 0, verify_seconds = 0;
};

/// The line of best.json's "rounds" for one round.
json round_json(const RbdoRound& k) {
  json variables = json::object();
  for (std::size_t i = 0; i < k.best.x.size(); ++i) variables[k.best.bp->spec().variables[i]] = k.best.x[i];
  return {{"round", k.index},
          {"in_loop_early_max", k.best.rp->spec().early_max},
          {"in_loop_dud_max", k.best.rp->spec().dud_max},
          {"variables", variables},
          {"objective", k.best.outcome->objective},
          {"in_sample_feasible", k.in_sample_feasible},
          {"verification_seed", k.r.verify_seed},
          {"p_early", k.verification.at("p_early")},
          {"p_dud", k.verification.at("p_dud")},
          {"verified", k.verdict.verified},
          {"feasible", k.verdict.feasible},
          {"reasons", k.verdict.reasons}};
}

json rbdo_best_json(const OptimizeFile& f, const RbdoRound& last, const RbdoHistory& h, const json& rounds) {
  const RbdoOptions& r = last.r;
  const RbdoBest& b = last.best;
  const Verdict& verdict = last.verdict;
  const json& verification = last.verification;
  const opt::RobustPalletProblem& bp = *b.bp;
  const uq::ReliabilityProblem& rp = *b.rp;
  const uq::ReliabilityOutcome& best = *b.outcome;
  const std::vector<double>& x = b.x;
  json variables = json::object();
  for (std::size_t i = 0; i < x.size(); ++i) variables[bp.spec().variables[i]] = x[i];
  const ResolvedPallet pallet = resolved_pallet(bp.input_for(x, 0));
  json constraints = json::array();
  const std::vector<std::string> names = rp.constraint_names();
  for (std::size_t i = 0; i < names.size(); ++i)
    constraints.push_back({{"name", names[i]}, {"normalized", best.constraints[i]}, {"satisfied", best.constraints[i] <= 0}});
  json scen = json::array();
  for (const opt::Scenario& sc : bp.spec().scenarios)
    scen.push_back({{"name", sc.name}, {"restitution", sc.restitution},
                    {"launch", {{"spin_rpm", sc.launch.spin_rpm}, {"muzzle_velocity_mps", sc.launch.muzzle_velocity_mps}, {"caliber_mm", sc.launch.caliber_mm}}}});
  return {
      {"design", input_to_json(bp.input_for(x, 0)).at("design")},
      {"variables", variables},
      {"pallet", {{"c_mm", pallet.c_mm}, {"alpha_en_deg", pallet.alpha_en_deg}, {"alpha_ex_deg", pallet.alpha_ex_deg}}},
      {"variant", f.variants[b.problem]},
      {"scenarios", scen},
      {"objective", best.objective},
      {"objective_meaning", "largest median safety distance over the scenarios / threshold (minimised: arm as early as allowed)"},
      {"constraints", constraints},
      {"feasible", verdict.feasible},
      {"verified", verdict.verified},
      {"in_sample_feasible", last.in_sample_feasible},
      {"constraints_meaning", "the in-loop constraints of the last round (its targets: reliability.in_loop_early_max, in_loop_dud_max)"},
      {"reliability",
       {{"early_max", r.early_max},
        {"dud_max", r.dud_max},
        {"min_engagement_margin_mm", r.min_engagement_margin_mm ? json(*r.min_engagement_margin_mm) : json(nullptr)},
        {"min_double_contact_clearance_mm", r.min_double_contact_clearance_mm ? json(*r.min_double_contact_clearance_mm) : json(nullptr)},
        {"in_loop_early_max", rp.spec().early_max},
        {"in_loop_dud_max", rp.spec().dud_max},
        {"threshold_calibers", rp.spec().threshold_calibers},
        {"max_calibers", rp.spec().max_calibers ? json(*rp.spec().max_calibers) : json(nullptr)},
        {"estimator", uq::to_string(r.estimator)},
        {"failure_modes",
         "early: runaway or tooth_skip whatever its s, or a regular arming below the minimum; dud: stalled, jam, event or time limit "
         "(never arms); late: a regular arming beyond the maximum; invalid: penetration or an input the checks refuse. A sample point "
         "fails a mode when it does in any case"},
        {"in_sample", last.in_sample},
        {"verification", verification},
        {"verdict", verdict.to_json(r, verification)},
        {"rounds_allowed", r.rounds},
        {"rounds", rounds}}},
      {"seeds", {{"sample", r.seed}, {"verification", r.verify_seed}, {"optimizer", f.settings.seed}}},
      {"algorithm", f.settings.nlopt.algorithm},
      {"nlopt_runs", h.nlopt_runs},
      {"evaluations", h.evaluations},
      {"feasible_evaluations", h.feasible_evals},
      {"simulations_per_evaluation", r.samples * b.nc},
      {"sadfor", version_json()},
      {"input", {{"file", escaped_text(f.file)}, {"optimize", f.doc}, {"base_input", input_to_json(bp.input_for(x, 0))}}}};
}

/// One stdout line of the mode probabilities of a sample.
std::string modes_line(const char* what, const json& sample) {
  std::string line = std::string("  ") + what + ":";
  for (const char* m : {"early", "dud", "late", "invalid"}) {
    const json& p = sample.at(std::string("p_") + m);
    line += formatted(" P(%s) %.3g [%.3g, %.3g]%s", m, p.at("estimate").get<double>(), p.at("lower95").get<double>(),
                      p.at("upper95").get<double>(), std::string(m) == "invalid" ? "" : ",");
  }
  return line + "\n";
}

/// The stdout line of one round of a sequential run.
std::string rounds_line(const RbdoRound& k) {
  std::string vars;
  for (std::size_t i = 0; i < k.best.x.size(); ++i) vars += (i ? ", " : "") + k.best.bp->spec().variables[i] + " = " + fixed(k.best.x[i], 4);
  const json& pe = k.verification.at("p_early_or_invalid");
  return formatted("round %zu (in-loop early_max %.3g, dud_max %.3g): %s; verification seed %llu P(early) upper95 %.3g, P(dud) %.3g: %s\n",
                   k.index, k.best.rp->spec().early_max, k.best.rp->spec().dud_max, vars.c_str(),
                   static_cast<unsigned long long>(k.r.verify_seed), pe.at("upper95").get<double>(),
                   k.verification.at("p_dud").at("estimate").get<double>(), k.verdict.feasible ? "feasible, verified" : "not feasible");
}

/// The summary lines: the best design and its verdict, the probabilities per mode of both samples,
/// the reasons when it is not feasible, and the run's size and outputs.
std::string rbdo_summary(const OptimizeFile& f, const RbdoRound& last, const RbdoHistory& h, double optimize_seconds, double verify_seconds,
                         int threads, std::size_t logged, const std::string& out) {
  const RbdoOptions& r = last.r;
  const RbdoBest& b = last.best;
  const Verdict& verdict = last.verdict;
  const json& in_sample = last.in_sample;
  const json& verification = last.verification;
  const uq::ReliabilityOutcome& best = *b.outcome;
  std::string vars;
  for (std::size_t i = 0; i < b.x.size(); ++i) vars += (i ? ", " : "") + b.bp->spec().variables[i] + " = " + fixed(b.x[i], 4);
  std::string summary;
  summary += formatted("optimize %s (reliability, %s estimator): best %s %s: %s; median s %.1f calibres (objective %.4f)\n", f.name.c_str(),
                       uq::to_string(r.estimator), f.variants[b.problem].c_str(), vars.c_str(),
                       verdict.feasible ? "feasible, verified" : (verdict.verified ? "INFEASIBLE in-sample" : "INFEASIBLE: NOT VERIFIED"),
                       best.cases.front().median_calibers, best.objective);
  summary += modes_line(formatted("in-sample (%s, N = %zu, seed %llu; %s estimate of P(early) %.3g)", uq::to_string(r.method), r.samples,
                                  static_cast<unsigned long long>(r.seed), uq::to_string(r.estimator), best.cases.front().p_early_model).c_str(),
                        in_sample);
  summary += "  in-sample resolution: " + in_sample.at("resolution").get<std::string>() + "\n";
  const bool bound_only = verification.at("p_early").contains("reached_failure_domain") &&
                          !verification.at("p_early").at("reached_failure_domain").get<bool>();
  summary += modes_line(formatted("verification (%s, seed %llu%s)", r.verify_method.c_str(), static_cast<unsigned long long>(r.verify_seed),
                                  bound_only ? "; P(early) an upper bound: the failure domain was not reached" : "").c_str(),
                        verification);
  summary += formatted("  requirement: P(early) upper95 <= early_max %.3g and P(dud) estimate <= dud_max %.3g on the verification: %s\n", r.early_max,
                       r.dud_max, verdict.verified ? "verified" : "NOT VERIFIED");
  for (const std::string& why : verdict.reasons) summary += "  infeasible: " + why + "\n";
  if (!verdict.feasible) summary += "  the design is reported infeasible (exit status 3); best.json holds the numbers\n";
  summary += formatted("  %zu designs x %zu simulations (%zu feasible in-sample) in %.1f s, verification %.1f s, on %d thread(s)%s; wrote %s, %s, %s\n",
                       h.evaluations, r.samples * b.nc, h.feasible_evals, optimize_seconds, verify_seconds, threads,
                       logged > 0 ? (", " + std::to_string(logged) + " simulations reused from the log").c_str() : "",
                       path_in(out, "best.json").c_str(), path_in(out, "best.input.json").c_str(), path_in(out, "history.csv").c_str());
  return summary;
}

/// What every round shares: the log, the input model, the common random numbers and the runners.
struct RbdoContext {
  const OptimizeFile& f;
  const RbdoOptions& r;
  const LoggedRunOptions& oo;
  opt::EvaluationLog& log;
  uq::InputModel model;
  std::vector<std::vector<double>> crn;
  opt::EvaluatorOptions eo;
  std::vector<opt::RobustPalletProblem> robust;
  std::vector<PointRunner> runners;
};

bool interrupted(const LoggedRunOptions& oo) { return oo.cancel && oo.cancel->load(); }

/// The reliability problem of variant pi at the requirement's own targets, for judging a sample's
/// runs only (its batch function is never called).
uq::ReliabilityProblem requirement_judgement(const RbdoContext& c, std::size_t pi) {
  return {reliability_spec(c.robust[pi].spec(), c.r, 1.0), [](const std::vector<double>&) -> std::vector<uq::SampleRun> {
            throw std::logic_error("requirement_judgement: judges given runs only");
          }};
}

/// Runs round k: the search at in-loop targets early_max / 2^k and dud_max / 2^k on the common
/// sample, then the verification of its design on the one verification sample (every round uses
/// the same one: a fresh sample per round would let a borderline design pass by a lucky draw).
/// False when interrupted.
bool run_round(const RbdoContext& c, RbdoRound& k) {
  const auto t0 = std::chrono::steady_clock::now();
  k.r = c.r;
  const double scale = std::ldexp(1.0, -static_cast<int>(k.index));
  for (std::size_t pi = 0; pi < c.robust.size(); ++pi) {
    const PointRunner& pr = c.runners[pi];
    const std::vector<std::vector<double>>& crn = c.crn;
    k.problems.emplace_back(reliability_spec(c.robust[pi].spec(), c.r, scale), [&pr, &crn](const std::vector<double>& x) { return pr.run(x, crn); });
  }
  k.outcomes = std::make_unique<OutcomeMemo<uq::ReliabilityOutcome>>(k.problems.size());
  k.runs = search_designs(c.f, k.problems, *k.outcomes, c.oo);
  if (interrupted(c.oo)) return false;
  k.optimize_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::size_t bi = opt::best_start(k.runs);
  if (bi == k.runs.size()) throw std::runtime_error("no optimization run produced a point");
  RbdoBest& b = k.best;
  b.problem = k.runs[bi].problem;
  b.bp = &c.robust[b.problem];
  b.rp = &k.problems[b.problem];
  b.x = k.runs[bi].run.best_x;
  b.outcome = &k.outcomes->at(b.problem, b.x);
  b.nc = b.bp->spec().scenarios.size();
  const auto t1 = std::chrono::steady_clock::now();
  k.verification = verify_design(k.r, c.model, c.runners[b.problem], *b.rp, b.x, b.nc);
  if (interrupted(c.oo)) return false;
  k.verify_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  k.in_sample = sample_report(b.outcome->runs, b.nc, b.rp->spec(), uq::to_string(c.r.method), c.r.seed);
  k.in_sample["resolution"] = in_loop_resolution(c.r.samples, b.rp->spec().early_max);
  // The in-sample constraints at the requirement itself (the round's tighter targets only steer the search).
  k.in_sample_feasible = k.index == 0 ? b.outcome->feasible() : requirement_judgement(c, b.problem).judge(b.outcome->runs).feasible();
  k.verdict = judge_design(c.r, k.verification, k.in_sample_feasible);
  return true;
}

/// The verification sample of the chosen design as `sadfor uq` writes a sample, into
/// DIR/verification/: samples.csv (the values every input took there, failure modes, margins),
/// summary.json, summary.md and the plots; the runs come from the log. A subset verification
/// writes none (its levels are no plain sample). Its log_audit is the run's (audit_report). Returns
/// the stdout line.
std::string write_verification(const RbdoContext& c, const RbdoRound& k, const std::string& out, const json& audit_report) {
  if (c.r.verify_method == "subset") return "";
  const RbdoBest& b = k.best;
  const opt::RobustSpec& spec = b.bp->spec();
  UqOptions o;
  o.file = c.f.file;
  o.name = c.f.name + "_verification";
  o.title = "Verification sample of the chosen design (" + c.f.name + ")";
  o.note = "A centred input (a deviation around the candidate) is written with the value it took in the run.";
  o.base = nominal_document(*b.bp, b.x, 0);
  o.base.erase("launch");
  // One case per scenario (the evaluations' case_index), with the scenario's model, so that each
  // case's summary names the impact law its runs used.
  for (std::size_t s = 0; s < spec.scenarios.size(); ++s) {
    const json doc = input_to_json(b.bp->input_for(b.x, s));
    UqCase u;
    u.name = spec.scenarios[s].name;
    if (spec.scenarios.size() > 1) u.name += formatted(" e_r=%g", spec.scenarios[s].restitution);
    u.launch = doc.at("launch");
    u.caliber_mm = spec.caliber_mm;
    u.model = doc.at("model");
    o.cases.push_back(std::move(u));
  }
  o.requirement.min_calibers = b.rp->spec().threshold_calibers;
  o.requirement.max_calibers = b.rp->spec().max_calibers;
  o.inputs = c.r.inputs.inputs;
  o.base_values = c.r.inputs.base_values;
  o.integer_input = c.r.inputs.integer_input;
  o.correlation = c.r.inputs.correlation;
  o.method = c.r.verify_method == "lhs" ? UqMethod::Lhs : c.r.verify_method == "monte_carlo" ? UqMethod::MonteCarlo : UqMethod::Sobol;
  o.samples = c.r.verify_samples;
  o.seed = c.r.verify_seed;
  o.doc = {{"verification_of", c.f.file}, {"round", k.index}};
  UqRun run;
  const std::vector<std::vector<double>> fresh = fresh_sample(c.r, c.model);
  c.runners[b.problem].evaluations(b.x, fresh, run);
  run.points = fresh.size();
  run.audit_report = audit_report;
  const std::string dir = path_in(out, "verification");
  make_output_subdirectory(dir);
  const std::vector<std::string> written = write_uq_outputs(o, run, uq_summary(o, run), dir);
  return "  verification sample written to " + dir + " (" + std::to_string(written.size()) + " files)\n";
}

/// Another round can help only when this one's design was not verified and its verification
/// sample is large enough to bound early_max at all.
bool next_round_helps(const RbdoRound& k, const RbdoOptions& r) {
  if (k.verdict.verified) return false;
  return r.verify_method == "subset" || uq::clopper_pearson(0, r.verify_samples).upper <= r.early_max;
}

}  // namespace

CommandResult run_rbdo(const OptimizeFile& f, const RbdoOptions& r, const std::string& out, const LoggedRunOptions& oo) {
  const LogLocation log_at(path_in(out, "evaluations.log"), true);
  opt::EvaluationLog log(log_at.dir_fd(), log_at.name(), log_at.path(), oo.resume, log_base_document());
  const std::size_t logged = log.size();
  RbdoContext c{f, r, oo, log, uq::InputModel(r.inputs.inputs, r.inputs.correlation), {}, {}, {}, {}};
  // The common random numbers: one sample of the inputs, drawn once, for every candidate of every round.
  for (const auto& u : uq::unit_sample(r.method, r.samples, c.model.dim(), r.seed, 0)) c.crn.push_back(c.model.from_unit(u));
  c.eo.threads = oo.threads;
  c.eo.cancel = oo.cancel;
  for (const opt::RobustSpec& s : f.specs) c.robust.emplace_back(s);
  for (const opt::RobustPalletProblem& p : c.robust) c.runners.emplace_back(p, r, log, c.eo);

  const CommandResult stopped{CommandStatus::Interrupted, "",
                              "sadfor: interrupted; the finished simulations are in " + path_in(out, "evaluations.log") +
                                  ": rerun with --resume to continue (no other file was written)\n"};
  // A list: a round's chosen design points into its own problems and outcomes.
  std::list<RbdoRound> rounds;
  do {
    RbdoRound& k = rounds.emplace_back();
    k.index = rounds.size() - 1;
    if (!run_round(c, k)) return stopped;
  } while (rounds.size() < r.rounds && next_round_helps(rounds.back(), r));
  // Every round's lookups are made: the audit draws from the records they reused, before any output.
  const LogAudit audit = audit_log(log, oo);
  if (audit.interrupted) return stopped;

  RbdoHistory h;
  h.csv = history_header(c.robust.front().spec(), rounds.front().problems.front());
  json round_list = json::array();
  for (const RbdoRound& k : rounds) {
    append_history(h, f, k.index, k.runs, *k.outcomes);
    round_list.push_back(round_json(k));
  }
  const RbdoRound& last = rounds.back();
  const RbdoBest& b = last.best;
  json result = rbdo_best_json(f, last, h, round_list);
  result["log_audit"] = audit.report;
  write_file_atomically(path_in(out, "history.csv"), h.csv);
  write_file_atomically(path_in(out, "best.input.json"), input_to_json(b.bp->input_for(b.x, 0)).dump(2) + "\n");
  write_file_atomically(path_in(out, "best.json"), result.dump(2) + "\n");
  const std::string verification_files = write_verification(c, last, out, audit.report);

  CommandResult command_result;
  // Every output is written; a design its own verification does not confirm ends with exit 3.
  if (!last.verdict.feasible) command_result.status = CommandStatus::NotVerified;
  double optimize_seconds = 0, verify_seconds = 0;
  for (const RbdoRound& k : rounds) {
    optimize_seconds += k.optimize_seconds;
    verify_seconds += k.verify_seconds;
    if (rounds.size() > 1) command_result.summary += rounds_line(k);
  }
  command_result.summary += rbdo_summary(f, last, h, optimize_seconds, verify_seconds, opt::resolved_threads(c.eo), logged, out);
  command_result.summary += audit.line;
  command_result.summary += verification_files;
  command_result.notice += missing_gnuplot_notice();
  return command_result;
}

}  // namespace sadfor::app
