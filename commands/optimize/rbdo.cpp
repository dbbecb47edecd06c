#include "commands/optimize/rbdo.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <map>
#include <mutex>
#include <sstream>
#include <stdexcept>

#include "commands/common/outcome_memo.h"
#include "commands/common/progress.h"
#include "commands/common/version.h"
#include "commands/study/study_outputs.h"
#include "io/key_path.h"
#include "core/escapement.h"
#include "io/config_json.h"
#include "io/doc_rules.h"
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
    std::vector<std::optional<json>> nominal(nc);
    for (std::size_t k = 0; k < nc; ++k) {
      // A candidate whose own geometry fails the checks fails in every sample point.
      if (validate(p_.input_for(x, k)).empty()) nominal[k] = nominal_document(p_, x, k);
    }
    std::vector<uq::SampleRun> out(values.size() * nc);
    const double caliber_mm = p_.spec().caliber_mm;
    opt::for_each_index(out.size(), eo_, [&](std::size_t idx) {
      const std::size_t j = idx / nc, k = idx % nc;
      if (!nominal[k]) return;
      json doc = *nominal[k];
      const std::vector<double>& v = values[j];
      for (std::size_t i = 0; i < v.size(); ++i) {
        const std::string& key = r_.inputs.inputs[i].key;
        json value;
        if (r_.centred[i])
          value = find_key_path(doc, key)->get<double>() + (v[i] - r_.inputs.base_values[i]);
        else
          value = r_.inputs.integer_input[i] ? json(static_cast<long long>(std::llround(v[i]))) : json(v[i]);
        set_key_path(doc, key, value, key);
      }
      SimulationInput in;
      try {
        in = checked_input(doc);
      } catch (const InputError&) {
        return;  // an input the checks refuse is a failure, never a crash
      }
      const std::string input_doc = input_to_json(in).dump();
      SimulationResult res;
      if (const SimulationResult* found = log_.size() > 0 ? log_.find(input_doc) : nullptr) {
        res = *found;
      } else {
        res = simulate(in);
        log_.append(input_doc, res);
      }
      uq::SampleRun& s = out[idx];
      s.armed = res.status == RunStatus::Armed;
      s.s_calibers = res.safety_distance_m * 1000.0 / caliber_mm;
      s.peak_force_N = force_of(res, p_.spec().force_measure);
    });
    return out;
  }

 private:
  const opt::RobustPalletProblem& p_;
  const RbdoOptions& r_;
  opt::EvaluationLog& log_;
  opt::EvaluatorOptions eo_;
};

json interval_json(const uq::Interval& i, const char* method) {
  return {{"estimate", i.estimate}, {"lower95", i.lower}, {"upper95", i.upper}, {"method", method}};
}

/// The report of one sample at one design: per case and over every case (a point fails when it
/// fails in any case).
json sample_report(const std::vector<uq::SampleRun>& runs, std::size_t nc, const uq::ReliabilitySpec& spec, const std::string& method,
                   std::uint64_t seed) {
  const std::size_t ns = runs.size() / nc;
  json cases = json::array();
  std::size_t any_below = 0, any_above = 0;
  for (std::size_t j = 0; j < ns; ++j) {
    bool b = false, a = false;
    for (std::size_t k = 0; k < nc; ++k) {
      const uq::SampleRun& s = runs[j * nc + k];
      b = b || !s.armed || s.s_calibers < spec.threshold_calibers;
      a = a || (s.armed && spec.max_calibers && s.s_calibers > *spec.max_calibers);
    }
    any_below += b;
    any_above += a;
  }
  uq::ReliabilitySpec normal = spec, lower = spec, lognormal = spec;
  lognormal.estimator = uq::TailEstimator::Lognormal;
  normal.estimator = uq::TailEstimator::Normal;
  lower.estimator = uq::TailEstimator::LowerNormal;
  for (std::size_t k = 0; k < nc; ++k) {
    std::vector<uq::SampleRun> rk;
    std::vector<double> s_all;
    for (std::size_t j = 0; j < ns; ++j) {
      rk.push_back(runs[j * nc + k]);
      s_all.push_back(rk.back().armed ? rk.back().s_calibers : 0.0);
    }
    std::sort(s_all.begin(), s_all.end());
    const uq::CaseTail t = uq::case_tail(rk, spec);
    const uq::CaseTail tn = uq::case_tail(rk, normal);
    const uq::CaseTail tl = uq::case_tail(rk, lower);
    const uq::CaseTail tg = uq::case_tail(rk, lognormal);
    json q = json::object();
    for (const char* p : {"0.001", "0.01", "0.05", "0.5"}) q[p] = uq::quantile_sorted(s_all, std::stod(p));
    json c = {{"samples", ns},
              {"failed", t.failed},
              {"below", t.below},
              {"p_below_min", interval_json(uq::clopper_pearson(t.below, ns), "clopper_pearson")},
              {"p_below_min_normal_tail", tn.p_below_model},
              {"p_below_min_lower_normal_tail", tl.p_below_model},
              {"p_below_min_lognormal_tail", tg.p_below_model},
              {"median_calibers", t.median_calibers},
              {"mean_calibers", t.mean_calibers},
              {"std_calibers", t.std_calibers},
              {"q_low_calibers", t.q_low_calibers},
              {"q_low_normal_calibers", tn.q_low_calibers},
              {"q_low_lower_normal_calibers", tl.q_low_calibers},
              {"q_low_lognormal_calibers", tg.q_low_calibers},
              {"quantiles_calibers", q},
              {"peak_force_N", t.peak_force_N}};
    if (spec.max_calibers) {
      c["above"] = t.above;
      c["p_above_max"] = interval_json(uq::clopper_pearson(t.above, ns), "clopper_pearson");
    }
    cases.push_back(c);
  }
  json j = {{"method", method}, {"seed", seed}, {"samples", ns}, {"cases", cases},
            {"p_below_min", interval_json(uq::clopper_pearson(any_below, ns), "clopper_pearson")}};
  if (spec.max_calibers) j["p_above_max"] = interval_json(uq::clopper_pearson(any_above, ns), "clopper_pearson");
  return j;
}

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
  if (!pr.is_object()) reject(w, pr, "must be an object {below_min_max, samples, method, seed, estimator, verify}");
  only_keys(pr, w, {"below_min_max", "samples", "method", "seed", "estimator", "force", "verify"});
  RbdoOptions r;
  r.p_target = finite_number(required(pr, "below_min_max", w), w + ".below_min_max");
  if (!(r.p_target > 0 && r.p_target < 0.5)) reject(w + ".below_min_max", pr.at("below_min_max"), "must be in (0, 0.5)");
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
  const std::size_t per_eval = r.samples * spec.scenarios.size();
  const std::size_t planned = per_eval * static_cast<std::size_t>(f.settings.nlopt.max_evaluations) * f.settings.starts * f.specs.size();
  if (planned > 5000000)
    reject(w + ".samples", pr.at("samples"),
           std::to_string(planned) + " planned simulations (samples x scenarios x max_evaluations x starts x variants): at most 5000000");
  return r;
}

namespace {

/// The reliability problem of one spec: its box, the sample, the threshold and the limits.
uq::ReliabilitySpec reliability_spec(const opt::RobustSpec& s, const RbdoOptions& r) {
  uq::ReliabilitySpec rs;
  rs.lower = s.lower;
  rs.upper = s.upper;
  rs.samples = r.samples;
  rs.cases = s.scenarios.size();
  rs.threshold_calibers = s.required_distance_m() / (s.caliber_mm * 1e-3);
  if (s.has_max_distance()) rs.max_calibers = s.max_calibers;
  rs.p_target = r.p_target;
  rs.estimator = r.estimator;
  if (r.limit_force) rs.max_force_N = s.max_force_N;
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

// The fresh sample: another seed (and usually more points), never seen by the optimizer.
json verify_design(const RbdoOptions& r, const uq::InputModel& model, const PointRunner& pr, const uq::ReliabilityProblem& rp,
                   const std::vector<double>& x, std::size_t nc) {
  const std::size_t d = model.dim();
  if (r.verify_method == "subset") {
    // g = least over the cases of s - threshold in calibres; a run that does not arm is -inf.
    const double thr = rp.spec().threshold_calibers;
    const uq::BatchLimitState g = [&](const std::vector<std::vector<double>>& z) {
      std::vector<std::vector<double>> xs;
      for (const auto& zi : z) xs.push_back(model.from_standard_normal(zi));
      const std::vector<uq::SampleRun> rs = pr.run(x, xs);
      std::vector<double> out_g(z.size(), std::numeric_limits<double>::infinity());
      for (std::size_t j = 0; j < z.size(); ++j)
        for (std::size_t k = 0; k < nc; ++k) {
          const uq::SampleRun& s = rs[j * nc + k];
          out_g[j] = std::min(out_g[j], s.armed ? s.s_calibers - thr : -std::numeric_limits<double>::infinity());
        }
      return out_g;
    };
    const uq::SubsetResult sr = uq::subset_simulation(d, g, r.verify_subset);
    return {{"method", "subset"},
            {"seed", r.verify_seed},
            {"samples_per_level", r.verify_subset.samples_per_level},
            {"p0", r.verify_subset.p0},
            {"p_below_min",
             {{"estimate", sr.probability},
              {"lower95", sr.lower95},
              {"upper95", sr.upper95},
              {"cov", sr.cov},
              {"evaluations", sr.evaluations},
              {"levels", sr.levels.size()},
              {"reached_failure_domain", sr.reached_failure_domain},
              {"method", "subset"}}}};
  }
  std::vector<std::vector<double>> fresh;
  for (const auto& u : uq::unit_sample(*sampling_method(r.verify_method), r.verify_samples, d, r.verify_seed, 0))
    fresh.push_back(model.from_unit(u));
  return sample_report(pr.run(x, fresh), nc, rp.spec(), r.verify_method, r.verify_seed);
}

/// history.csv, the NLopt runs of best.json and the counts of designs asked for and feasible.
struct RbdoHistory {
  std::string csv;
  json nlopt_runs = json::array();
  std::size_t evaluations = 0, feasible_evals = 0;
};

// history.csv: one row per design the optimizer asked for.
RbdoHistory rbdo_history(const OptimizeFile& f, const opt::RobustSpec& spec0, const uq::ReliabilityProblem& problem0,
                         const std::vector<opt::StartResult>& runs, const OutcomeMemo<uq::ReliabilityOutcome>& outcomes) {
  RbdoHistory h;
  std::ostringstream hist;
  hist << "variant,start,evaluation";
  for (const std::string& v : spec0.variables) hist << "," << v;
  hist << ",objective";
  for (const std::string& c : problem0.constraint_names()) hist << ",c_" << c;
  hist << ",feasible";
  for (const opt::Scenario& sc : spec0.scenarios) {
    const std::string tag = " [" + sc.name + " e_r=" + num(sc.restitution) + "]";
    for (const char* col : {"median_calibers", "q_low_calibers", "below", "failed", "p_below_model"}) hist << "," << csv_field(std::string(col) + tag);
  }
  hist << "\n";
  for (const opt::StartResult& sr : runs) {
    h.evaluations += sr.run.history.size();
    for (std::size_t k = 0; k < sr.run.history.size(); ++k) {
      const auto& e = sr.run.history[k];
      const uq::ReliabilityOutcome& o = outcomes.at(sr.problem, e.x);
      h.feasible_evals += o.feasible();
      hist << f.variants[sr.problem] << "," << sr.start << "," << k;
      for (double xi : e.x) hist << "," << num(xi);
      hist << "," << num(e.eval.objective);
      for (double c : e.eval.constraints) hist << "," << num(c);
      hist << "," << (o.feasible() ? 1 : 0);
      for (const uq::CaseTail& t : o.cases)
        hist << "," << num(t.median_calibers) << "," << num(t.q_low_calibers) << "," << t.below << "," << t.failed << "," << num(t.p_below_model);
      hist << "\n";
    }
    h.nlopt_runs.push_back({{"variant", f.variants[sr.problem]},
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
  h.csv = hist.str();
  return h;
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

json rbdo_best_json(const OptimizeFile& f, const RbdoOptions& r, const RbdoBest& b, const json& in_sample, const json& verification,
                    const RbdoHistory& h) {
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
      {"feasible", best.feasible()},
      {"reliability",
       {{"p_target", r.p_target},
        {"threshold_calibers", rp.spec().threshold_calibers},
        {"max_calibers", rp.spec().max_calibers ? json(*rp.spec().max_calibers) : json(nullptr)},
        {"estimator", uq::to_string(r.estimator)},
        {"failure_rule", "a run that does not arm (any status but armed, or an input the checks refuse) counts below the minimum"},
        {"in_sample", in_sample},
        {"verification", verification}}},
      {"seeds", {{"sample", r.seed}, {"verification", r.verify_seed}, {"optimizer", f.settings.seed}}},
      {"algorithm", f.settings.nlopt.algorithm},
      {"nlopt_runs", h.nlopt_runs},
      {"evaluations", h.evaluations},
      {"feasible_evaluations", h.feasible_evals},
      {"simulations_per_evaluation", r.samples * b.nc},
      {"sadfor", version_json()},
      {"input", {{"file", f.file}, {"optimize", f.doc}, {"base_input", input_to_json(bp.input_for(x, 0))}}}};
}

/// The three summary lines: the best design, its probabilities, and the run's size and outputs.
std::string rbdo_summary(const OptimizeFile& f, const RbdoOptions& r, const RbdoBest& b, const json& in_sample, const json& verification,
                         const RbdoHistory& h, double optimize_seconds, double verify_seconds, int threads, std::size_t logged,
                         const std::string& out) {
  const uq::ReliabilityProblem& rp = *b.rp;
  const uq::ReliabilityOutcome& best = *b.outcome;
  const json& ip = in_sample.at("p_below_min");
  const json& vp = verification.at("p_below_min");
  std::string vars;
  for (std::size_t i = 0; i < b.x.size(); ++i) vars += (i ? ", " : "") + b.bp->spec().variables[i] + " = " + fixed(b.x[i], 4);
  std::string summary;
  summary += formatted("optimize %s (reliability, %s estimator): best %s %s: %s; median s %.1f calibres (objective %.4f)\n", f.name.c_str(),
              uq::to_string(r.estimator), f.variants[b.problem].c_str(), vars.c_str(), best.feasible() ? "feasible" : "INFEASIBLE",
              best.cases.front().median_calibers, best.objective);
  const bool bound_only = vp.contains("reached_failure_domain") && !vp.at("reached_failure_domain").get<bool>();
  summary += formatted("  P(s < %.0f calibres): in-sample (%s, N = %zu, seed %llu) %zu below = %.3g [%.3g, %.3g], %s estimate %.3g; "
              "fresh (%s, seed %llu) %.3g [%.3g, %.3g]%s (target %.3g)\n",
              rp.spec().threshold_calibers, uq::to_string(r.method), r.samples, static_cast<unsigned long long>(r.seed),
              in_sample.at("cases")[0].at("below").get<std::size_t>(), ip.at("estimate").get<double>(), ip.at("lower95").get<double>(),
              ip.at("upper95").get<double>(), uq::to_string(r.estimator), best.cases.front().p_below_model, r.verify_method.c_str(),
              static_cast<unsigned long long>(r.verify_seed), vp.at("estimate").get<double>(), vp.at("lower95").get<double>(),
              vp.at("upper95").get<double>(), bound_only ? " (an upper bound: the failure domain was not reached)" : "", r.p_target);
  summary += formatted("  %zu designs x %zu simulations (%zu feasible) in %.1f s, verification %.1f s, on %d thread(s)%s; wrote %s, %s, %s\n",
              h.evaluations, r.samples * b.nc, h.feasible_evals, optimize_seconds, verify_seconds, threads,
              logged > 0 ? (", " + std::to_string(logged) + " simulations reused from the log").c_str() : "",
              path_in(out, "best.json").c_str(), path_in(out, "best.input.json").c_str(), path_in(out, "history.csv").c_str());
  return summary;
}

}  // namespace

CommandResult run_rbdo(const OptimizeFile& f, const RbdoOptions& r, const std::string& out, const LoggedRunOptions& oo) {
  const auto t0 = std::chrono::steady_clock::now();
  opt::EvaluationLog log(path_in(out, "evaluations.log"), oo.resume);
  const std::size_t logged = log.size();
  const uq::InputModel model(r.inputs.inputs, r.inputs.correlation);
  const std::size_t d = model.dim();
  // The common random numbers: one sample of the inputs, drawn once, for every candidate.
  std::vector<std::vector<double>> crn;
  for (const auto& u : uq::unit_sample(r.method, r.samples, d, r.seed, 0)) crn.push_back(model.from_unit(u));
  opt::EvaluatorOptions eo;
  eo.threads = oo.threads;
  eo.cancel = oo.cancel;

  std::vector<opt::RobustPalletProblem> robust;
  for (const opt::RobustSpec& s : f.specs) robust.emplace_back(s);
  std::vector<PointRunner> runners;
  std::vector<uq::ReliabilityProblem> problems;
  for (const opt::RobustPalletProblem& p : robust) runners.emplace_back(p, r, log, eo);
  for (std::size_t pi = 0; pi < robust.size(); ++pi) {
    const PointRunner& pr = runners[pi];
    problems.emplace_back(reliability_spec(robust[pi].spec(), r), [&pr, &crn](const std::vector<double>& x) { return pr.run(x, crn); });
  }

  OutcomeMemo<uq::ReliabilityOutcome> outcomes(problems.size());
  const std::vector<opt::StartResult> runs = search_designs(f, problems, outcomes, oo);
  const auto interrupted = [&] { return oo.cancel && oo.cancel->load(); };
  const CommandResult stopped{CommandStatus::Interrupted, "",
                              "sadfor: interrupted; the finished simulations are in " + path_in(out, "evaluations.log") +
                                  ": rerun with --resume to continue (no other file was written)\n"};
  if (interrupted()) return stopped;
  const double optimize_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::size_t bi = opt::best_start(runs);
  if (bi == runs.size()) throw std::runtime_error("no optimization run produced a point");
  RbdoBest b;
  b.problem = runs[bi].problem;
  b.bp = &robust[b.problem];
  b.rp = &problems[b.problem];
  b.x = runs[bi].run.best_x;
  b.outcome = &outcomes.at(b.problem, b.x);
  b.nc = b.bp->spec().scenarios.size();

  const auto t1 = std::chrono::steady_clock::now();
  const json verification = verify_design(r, model, runners[b.problem], *b.rp, b.x, b.nc);
  if (interrupted()) return stopped;
  const double verify_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();

  const RbdoHistory h = rbdo_history(f, robust.front().spec(), problems.front(), runs, outcomes);
  const json in_sample = sample_report(b.outcome->runs, b.nc, b.rp->spec(), uq::to_string(r.method), r.seed);
  const json result = rbdo_best_json(f, r, b, in_sample, verification, h);
  write_file_atomically(path_in(out, "history.csv"), h.csv);
  write_file_atomically(path_in(out, "best.input.json"), input_to_json(b.bp->input_for(b.x, 0)).dump(2) + "\n");
  write_file_atomically(path_in(out, "best.json"), result.dump(2) + "\n");

  CommandResult command_result;
  command_result.summary = rbdo_summary(f, r, b, in_sample, verification, h, optimize_seconds, verify_seconds, opt::resolved_threads(eo),
                                        logged, out);
  return command_result;
}

}  // namespace sadfor::app
