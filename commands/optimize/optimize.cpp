#include "commands/optimize/optimize.h"

#include <algorithm>
#include <chrono>
#include <map>
#include <functional>
#include <mutex>
#include <optional>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <set>
#include <sstream>
#include <unordered_map>

#include "cluster/agreement.h"
#include "cluster/distributed_multistart.h"
#include "cluster/shared_log.h"
#include "commands/common/outcome_memo.h"
#include "commands/common/progress.h"
#include "commands/common/version.h"
#include "commands/optimize/pareto_report.h"
#include "commands/optimize/rbdo.h"
#include "commands/study/study.h"
#include "commands/study/study_outputs.h"
#include "core/escapement.h"
#include "io/config_json.h"
#include "io/doc_rules.h"
#include "io/key_path.h"
#include "io/output.h"
#include "io/plausibility.h"
#include "io/safe_output.h"
#include "io/text_format.h"
#include "optimizer/evaluation_log.h"
#include "optimizer/evaluator.h"

namespace sadfor::app {

namespace {

using nlohmann::json;

/// The geometry and plausibility rules of `simulate` at the box's edges, at parse time, in every
/// scenario. The reference point is base's design clamped into the box; first the reference, then
/// each bound with the other variables at the reference (the message then names that bound), then
/// every corner of the box. The interior is not searched: an interior design that still fails is
/// reported per evaluation (status "invalid") and counted in the run's summary.
void check_box(const opt::RobustSpec& spec, const json& bounds, const std::string& W, const std::string& variant) {
  const opt::RobustPalletProblem p(spec);
  const std::size_t n = spec.variables.size();
  std::vector<double> ref(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::string& v = spec.variables[i];
    const double base = v == "b_mm" ? spec.base.design.b_mm : v == "lambda_deg" ? spec.base.design.lambda_deg : spec.base.design.L_prime_mm;
    ref[i] = std::clamp(base, spec.lower[i], spec.upper[i]);
  }
  auto why_not = [&](const std::vector<double>& x) {
    for (std::size_t k = 0; k < spec.scenarios.size(); ++k) {
      const SimulationInput in = p.input_for(x, k);
      std::string why = validate(in);
      if (why.empty()) why = check_plausibility(in);
      if (!why.empty()) return why + " (case " + json(spec.scenarios[k].name).dump() + ")";
    }
    return std::string();
  };
  auto at = [&](const std::vector<double>& x) {
    std::string s = "variant " + variant;
    for (std::size_t i = 0; i < n; ++i) s += ", " + spec.variables[i] + " = " + num(x[i]);
    return s;
  };
  if (const std::string why = why_not(ref); !why.empty())
    reject(W + "bounds", bounds, "base's design clamped into the box (" + at(ref) + ") is not a valid design: " + why);
  for (std::size_t i = 0; i < n; ++i)
    for (int k = 0; k < 2; ++k) {
      std::vector<double> x = ref;
      x[i] = k == 0 ? spec.lower[i] : spec.upper[i];
      if (const std::string why = why_not(x); !why.empty())
        reject(W + "bounds." + spec.variables[i], bounds.at(spec.variables[i]),
               "the " + std::string(k == 0 ? "lower" : "upper") + " bound gives an invalid design (" + at(x) + "): " + why);
    }
  for (std::size_t mask = 0; mask < (std::size_t{1} << n); ++mask) {
    std::vector<double> x(n);
    for (std::size_t i = 0; i < n; ++i) x[i] = (mask >> i & 1) ? spec.upper[i] : spec.lower[i];
    if (const std::string why = why_not(x); !why.empty())
      reject(W + "bounds", bounds, "the corner (" + at(x) + ") is not a valid design: " + why);
  }
}

json design_object(const opt::RobustPalletProblem& p, const std::vector<double>& x) {
  return input_to_json(p.input_for(x, 0)).at("design");
}

}  // namespace

namespace {

/// The name, title and mode, after refusing a study file handed to `optimize` and unknown top-level keys.
void read_optimize_head(OptimizeFile& f, const json& d, const std::string& path, const std::string& W) {
  if (d.is_object() && !d.contains("mode") && !d.contains("bounds") && (d.contains("variables") || d.contains("rows") ||
                                                                       d.contains("rows_from") || d.contains("sampling")))
    reject(path, "study file", "is a study file (it has variables/rows/sampling and no mode or bounds): run it with `sadfor study " + path + " --out DIR`");
  only_keys(d, W, {"name", "title", "note", "mode", "base", "variants", "caliber_mm", "cases", "restitution", "bounds",
                      "requirement", "optimizer", "pareto", "inputs", "correlation", "tolerance_check", "impact_laws"});
  const DocumentHead head = document_head(d, path);
  f.name = head.name;
  f.title = head.title;
  if (d.contains("mode") && !d.at("mode").is_string()) reject(W + " mode", d.at("mode"), "must be a string");
  f.mode = d.value("mode", std::string("optimize"));
  if (f.mode != "optimize" && f.mode != "pareto") reject(W + " mode", d.at("mode"), "must be \"optimize\" or \"pareto\"");
}

/// The simulate input every case and variant starts from: the defaults with base's groups over them.
json base_input(const json& d, const std::string& W) {
  json base = default_input_json();
  if (d.contains("base")) {
    only_keys(d.at("base"), W + " base", {"design", "model", "train", "materials"});
    for (const auto& [k, v] : d.at("base").items()) {
      if (!v.is_object()) reject(W + " base." + k, v, "must be an object");
      overlay(base[k], v);
    }
  }
  return base;
}

/// The one calibre of the file, as written (value), where it was read (where) and its value in mm.
struct Caliber {
  json value;
  std::string where;
  double mm = 0;
};

// The calibre sits at the top level or, as in study files, in every case's launch (one value).
Caliber read_caliber(const json& d, const json& cases, const std::string& W) {
  Caliber c;
  c.where = W + " caliber_mm";
  if (d.contains("caliber_mm")) {
    c.value = d.at("caliber_mm");
  } else if (cases[0].is_object() && cases[0].contains("launch") && cases[0].at("launch").is_object() &&
             cases[0].at("launch").contains("caliber_mm")) {
    c.value = cases[0].at("launch").at("caliber_mm");
    c.where = W + " cases[0].launch.caliber_mm";
  } else {
    reject(W + " caliber_mm", nullptr, "is required (at the top level or in every case's launch)");
  }
  c.mm = finite_number(c.value, c.where);
  if (!(c.mm > 0)) reject(c.where, c.value, "must be > 0");
  return c;
}

void read_variants(OptimizeFile& f, const json& d, const std::string& W) {
  const json& variants = required(d, "variants", W);
  if (!variants.is_array() || variants.empty()) reject(W + " variants", variants, "must be a non-empty array such as [\"V2\"]");
  for (const json& v : variants) {
    if (!v.is_string()) reject(W + " variants", v, "must be variant names");
    f.variants.push_back(v.get<std::string>());
  }
}

// The restitution list crosses every case that does not set model.restitution itself; without
// the list, base's restitution is the one value.
json restitution_list(const json& d, json& base, const std::string& W) {
  json er = d.contains("restitution") ? d.at("restitution") : json::array({base["model"].value("restitution", 0.0)});
  if (!er.is_array() || er.empty()) reject(W + " restitution", er, "must be a non-empty array of e_r values, e.g. [0, 0.3]");
  return er;
}

/// The key a work-bound refusal names: the first of keys the file gives, else the first of keys.
std::pair<std::string, json> named_key(const json& d, const std::vector<std::string>& keys) {
  for (const std::string& k : keys)
    if (const json* v = find_key_path(d, k)) return {k, *v};
  return {keys.front(), nullptr};
}

/// The evaluations per variant the file asks for, read leniently (a bad or absent value counts as
/// its default; the settings are checked when they are read): starts x max_evaluations, or the
/// Pareto sample.
double requested_evaluations(const json& d) {
  const auto count = [&](const char* path, double fallback) {
    const json* v = find_key_path(d, path);
    return v != nullptr && v->is_number_unsigned() && v->get<std::uint64_t>() > 0 ? static_cast<double>(v->get<std::uint64_t>()) : fallback;
  };
  if (d.value("mode", json("optimize")) == "pareto") return count("pareto.samples", 1);
  const opt::MultistartSettings defaults;
  return count("optimizer.starts", defaults.starts) * count("optimizer.max_evaluations", defaults.nlopt.max_evaluations);
}

/// Every evaluation simulates each scenario (case x law x restitution value) of each variant: the
/// lists are counted against the work bound with the evaluations the file asks for, before their
/// values are compared (distinct_values) or any case is resolved, and the longest of them is named.
void count_then_compare_lists(const json& d, const json& cases, const json& er, const std::string& W, const std::atomic<bool>* cancel) {
  const json& variants = d.at("variants");
  const double laws = d.contains("impact_laws") && d.at("impact_laws").is_array() ? std::max<double>(1, d.at("impact_laws").size()) : 1;
  const double scenarios = static_cast<double>(variants.size()) * static_cast<double>(cases.size()) * laws * static_cast<double>(er.size());
  const double evaluations = requested_evaluations(d);
  // The message names the larger side: the longest list, or the evaluation budget.
  const char* longest = er.size() >= cases.size() && er.size() >= variants.size() ? "restitution" : cases.size() >= variants.size() ? "cases" : "variants";
  const auto [key, value] = scenarios >= evaluations ? std::pair<std::string, json>{longest, d.contains(longest) ? d.at(longest) : er}
                            : d.value("mode", json("optimize")) == "pareto"
                                ? named_key(d, {"pareto.samples"})
                                : named_key(d, {"optimizer.max_evaluations", "optimizer.starts"});
  check_work_bound(W + " " + key, value, "optimization", scenarios * evaluations,
                   "variants x cases x impact_laws x restitution values x the evaluations asked for");
  distinct_values(variants, W + " variants", cancel);
  distinct_values(er, W + " restitution", cancel);
}

/// The scenarios of cases[c]: one with the case's own restitution, or one per entry of er.
void read_case(opt::RobustSpec& proto, std::set<std::string>& case_names, const json& d, const json& kase, std::size_t c,
               const json& base, const json& er, const Caliber& caliber, const std::string& W) {
  const std::string w = W + " cases[" + std::to_string(c) + "]";
  only_keys(kase, w, {"name", "launch", "model"});
  const json& cn = required(kase, "name", w);
  if (!cn.is_string()) reject(w + ".name", cn, "must be a string");
  if (!case_names.insert(cn.get<std::string>()).second) reject(w + ".name", cn, "case name used twice");
  json launch = required(kase, "launch", w);
  if (!launch.is_object()) reject(w + ".launch", launch, "must be an object");
  if (launch.contains("caliber_mm") && launch.at("caliber_mm") != caliber.value)
    reject(w + ".launch.caliber_mm", launch.at("caliber_mm"), "must equal " + caliber.where.substr(W.size() + 1) + " (one calibre per optimization)");
  if (!launch.contains("caliber_mm") && !d.contains("caliber_mm"))
    reject(w + ".launch.caliber_mm", nullptr, "is required in every case when the file has no top-level caliber_mm");
  launch["caliber_mm"] = caliber.mm;
  json probe = base;
  overlay(probe["launch"], launch);
  // A case may override any model key (mu, mu1, restitution, impact_law, ...) over base.model.
  const bool own_model = kase.contains("model");
  if (own_model) {
    if (!kase.at("model").is_object()) reject(w + ".model", kase.at("model"), "must be an object of model keys");
    overlay(probe["model"], kase.at("model"));
  }
  SimulationInput in;
  try {
    in = checked_input(probe);
  } catch (const InputError& e) {
    throw InputError(w + ": " + e.what());
  }
  std::optional<ModelOptions> model;
  if (own_model) model = in.model;
  if (own_model && kase.at("model").contains("restitution")) {
    proto.scenarios.push_back({cn.get<std::string>(), in.launch, in.model.restitution, model});
    return;
  }
  for (std::size_t k = 0; k < er.size(); ++k) {
    const double e = finite_number(er[k], W + " restitution[" + std::to_string(k) + "]");
    if (!(e >= 0 && e <= 1)) reject(W + " restitution[" + std::to_string(k) + "]", er[k], "must be in [0, 1]");
    proto.scenarios.push_back({cn.get<std::string>(), in.launch, e, model});
  }
}

/// Model-form uncertainty: the cases of the file under every law of impact_laws, as "NAME [LAW]"
/// with model.impact_law set (law-major), so that every requirement, deterministic or reliability,
/// must hold under every law. A case that sets model.impact_law itself contradicts the list.
json cases_under_laws(const json& cases, const json& laws, const std::string& W) {
  const std::vector<std::string> list = impact_law_list(laws, W + " impact_laws");
  json out = json::array();
  for (const std::string& law : list)
    for (std::size_t c = 0; c < cases.size(); ++c) {
      json k = cases[c];
      const std::string w = W + " cases[" + std::to_string(c) + "]";
      if (k.is_object() && k.contains("model") && k.at("model").is_object() && k.at("model").contains("impact_law"))
        reject(w + ".model.impact_law", k.at("model").at("impact_law"), "the file lists impact_laws: give the laws in one place");
      if (k.is_object() && k.contains("name") && k.at("name").is_string()) k["name"] = case_under_law(k.at("name").get<std::string>(), law);
      if (k.is_object()) k["model"]["impact_law"] = law;
      out.push_back(k);
    }
  return out;
}

// Every varied variable is declared with its bounds; the others keep base's value.
void read_bounds(opt::RobustSpec& proto, const json& b, const std::string& W) {
  if (!b.is_object() || b.empty())
    reject(W + " bounds", b, "must declare at least one of b_mm, lambda_deg, L_prime_mm as [min, max] (undeclared ones keep base.design's value)");
  only_keys(b, W + " bounds", {"b_mm", "lambda_deg", "L_prime_mm"});
  proto.variables.clear();
  proto.lower.clear();
  proto.upper.clear();
  for (const std::string& key : opt::design_variable_keys()) {
    if (!b.contains(key)) continue;
    const json& r = b.at(key);
    const std::string w = W + " bounds." + key;
    if (!r.is_array() || r.size() != 2) reject(w, r, "must be [min, max]");
    const double lo_v = finite_number(r[0], w + "[0]"), hi_v = finite_number(r[1], w + "[1]");
    if (!(hi_v > lo_v)) reject(w, r, "max must be greater than min");
    // The box must lie inside the inputs' own ranges: NLopt is handed only a box every point of
    // which is a plausible design (a huge box makes COBYLA loop without end).
    double lo = 60, hi = 130;  // design.lambda_deg, an open interval in sadfor::validate
    bool open = true;
    for (const PlausibleRange& pr : plausible_ranges())
      if (std::string(pr.key) == "design." + key) lo = pr.min, hi = pr.max, open = false;
    for (int k = 0; k < 2; ++k) {
      const double v = k == 0 ? lo_v : hi_v;
      if (open ? !(v > lo && v < hi) : !(v >= lo && v <= hi))
        reject(w + "[" + std::to_string(k) + "]", r[k],
               std::string("must be in ") + (open ? "(" : "[") + num(lo) + ", " + num(hi) + (open ? ")" : "]") + ", the range of design." + key);
    }
    proto.variables.push_back(key);
    proto.lower.push_back(lo_v);
    proto.upper.push_back(hi_v);
  }
}

void read_requirement(opt::RobustSpec& proto, const json& req, const std::string& W) {
  only_keys(req, W + " requirement", {"min_calibers", "margin_m", "max_calibers", "target_distance_m", "max_force_N", "force", "probability"});
  if (req.contains("force")) {
    const json& fm = req.at("force");
    if (!fm.is_string() || !opt::parse_force_measure(fm.get<std::string>(), proto.force_measure))
      reject(W + " requirement.force", fm, "must be \"Pn\", \"F12\", \"F23\" or \"largest\"");
  }
  // Each value in a finite range (doc_rules.h), so that no window, target or limit derived from it
  // overflows; the signs and orders are the spec's own checks (opt::RobustSpec::validate).
  const std::string wr = W + " requirement.";
  if (req.contains("min_calibers")) proto.min_calibers = number_in(req.at("min_calibers"), wr + "min_calibers", {0, kMaxCalibers, true});
  if (req.contains("margin_m")) proto.margin_m = number_in(req.at("margin_m"), wr + "margin_m", {0, kMaxDistanceM});
  if (req.contains("max_calibers"))
    proto.max_calibers = number_in(req.at("max_calibers"), wr + "max_calibers", {0, kMaxCalibers, true, false, "leave it out for no upper limit"});
  // A reliability requirement (commands/optimize/rbdo.h) minimises the median distance and needs no target.
  if (req.contains("probability") && !req.contains("target_distance_m"))
    proto.target_distance_m = proto.required_distance_m();
  else
    proto.target_distance_m = number_in(required(req, "target_distance_m", W + " requirement"), wr + "target_distance_m", {0, kMaxDistanceM, true});
  proto.max_force_N = number_in(required(req, "max_force_N", W + " requirement"), wr + "max_force_N", {0, kMaxForceN, true});
}

/// One spec per variant: proto with base's design in that variant, its box checked at the edges.
void build_specs(OptimizeFile& f, const opt::RobustSpec& proto, const json& base, const json& b, const std::string& W) {
  for (const std::string& v : f.variants) {
    opt::RobustSpec spec = proto;
    json doc = base;
    doc["design"]["variant"] = v;
    try {
      spec.base = checked_input(doc);
    } catch (const InputError& e) {
      throw InputError(W + " variants: " + e.what());
    }
    try {
      spec.validate();
    } catch (const std::invalid_argument& e) {
      throw InputError(W + " " + e.what());
    }
    check_box(spec, b, W + " ", v);
    f.specs.push_back(std::move(spec));
  }
}

void read_optimizer(opt::MultistartSettings& settings, const json& o, const std::string& W) {
  const std::string w = W + " optimizer";
  only_keys(o, w, {"algorithm", "local_algorithm", "starts", "max_evaluations", "max_seconds", "xtol_rel", "ftol_rel",
                   "constraint_tol", "initial_step_fraction", "seed"});
  opt::NloptSettings& s = settings.nlopt;
  if (o.contains("algorithm")) {
    if (!o.at("algorithm").is_string()) reject(w + ".algorithm", o.at("algorithm"), "must be a string");
    s.algorithm = o.at("algorithm").get<std::string>();
  }
  if (o.contains("local_algorithm")) {
    if (!o.at("local_algorithm").is_string()) reject(w + ".local_algorithm", o.at("local_algorithm"), "must be a string");
    s.local_algorithm = o.at("local_algorithm").get<std::string>();
  }
  if (o.contains("starts")) settings.starts = static_cast<int>(integer_in(o.at("starts"), w + ".starts", 1, 1000));
  if (o.contains("max_evaluations")) s.max_evaluations = static_cast<int>(integer_in(o.at("max_evaluations"), w + ".max_evaluations", 1, 1000000));
  if (o.contains("max_seconds")) s.max_seconds = finite_number(o.at("max_seconds"), w + ".max_seconds");
  if (o.contains("xtol_rel")) s.xtol_rel = finite_number(o.at("xtol_rel"), w + ".xtol_rel");
  if (o.contains("ftol_rel")) s.ftol_rel = finite_number(o.at("ftol_rel"), w + ".ftol_rel");
  if (o.contains("constraint_tol")) s.constraint_tol = finite_number(o.at("constraint_tol"), w + ".constraint_tol");
  if (o.contains("initial_step_fraction")) s.initial_step_fraction = finite_number(o.at("initial_step_fraction"), w + ".initial_step_fraction");
  if (o.contains("seed")) settings.seed = seed_value(o.at("seed"), w + ".seed");
}

EpsilonSettings read_epsilon(const json& g, const std::string& we) {
  only_keys(g, we, {"levels", "starts", "max_evaluations", "seed"});
  EpsilonSettings es;
  if (g.contains("levels")) es.levels = static_cast<int>(integer_in(g.at("levels"), we + ".levels", 1, 100));
  if (g.contains("starts")) es.starts = static_cast<int>(integer_in(g.at("starts"), we + ".starts", 1, 100));
  if (g.contains("max_evaluations")) es.max_evaluations = static_cast<int>(integer_in(g.at("max_evaluations"), we + ".max_evaluations", 1, 100000));
  if (g.contains("seed")) es.seed = seed_value(g.at("seed"), we + ".seed");
  return es;
}

void read_reference_point(OptimizeFile& f, const opt::RobustSpec& proto, const json& rp, const std::string& w) {
  only_keys(rp, w + ".reference_point", {"safety_margin", "max_distance_m", "peak_force_N"});
  const char* keys[3] = {"safety_margin", "max_distance_m", "peak_force_N"};
  // Finite ranges first (doc_rules.h), so that the hypervolume at r is a finite number.
  const double upper[3] = {kMaxSafetyMargin, kMaxDistanceM, kMaxForceN};
  for (int k = 0; k < 3; ++k)
    if (rp.contains(keys[k])) {
      const std::string wk = w + ".reference_point." + keys[k];
      const double v = finite_number(rp.at(keys[k]), wk);
      if (v > upper[k]) {
        const double lower = k == 1 ? proto.required_distance_m() : 0;
        reject(wk, rp.at(keys[k]), "must be in " + NumberRange{lower, upper[k], k != 0}.text());
      }
      f.pareto_reference[k] = v;
    }
  // r must lie where a front can be: a design on it meets the requirement, so its margin is
  // >= 0, its s_max >= s_min >= s_req and its peak force > 0; an r outside bounds no volume
  // (or, for the margin, only volume that no design can reach), and the epsilon sweep's levels
  // run from s_req up to r's s_max.
  const std::string wr = w + ".reference_point.";
  if (f.pareto_reference[0] && !(*f.pareto_reference[0] >= 0))
    reject(wr + "safety_margin", rp.at("safety_margin"), "must be >= 0 (the margin s_min / (min_calibers d) is never negative)");
  if (f.pareto_reference[1] && !(*f.pareto_reference[1] > proto.required_distance_m()))
    reject(wr + "max_distance_m", rp.at("max_distance_m"),
           "must be greater than the requirement's s_req = " + num(proto.required_distance_m()) +
               " m (min_calibers x caliber + margin_m): every design on the front has s_max >= s_req");
  if (f.pareto_reference[2] && !(*f.pareto_reference[2] > 0))
    reject(wr + "peak_force_N", rp.at("peak_force_N"), "must be > 0 (a peak contact force)");
}

opt::Nsga2Settings read_nsga2(const json& g, const std::string& wg, const std::string& W) {
  only_keys(g, wg, {"population", "generations", "seed", "crossover", "eta_c", "mutation", "eta_m"});
  opt::Nsga2Settings ns;
  // One rule, one wording: the integer checks here read as opt::check_nsga2_settings' own.
  if (g.contains("population")) {
    const json& p = g.at("population");
    if (!p.is_number_unsigned() || p.get<std::uint64_t>() < 8 || p.get<std::uint64_t>() > 10000 || p.get<std::uint64_t>() % 4 != 0)
      reject(wg + ".population", p, "must be a multiple of 4 from 8 to 10000");
    ns.population = p.get<unsigned>();
  }
  if (g.contains("generations")) ns.generations = static_cast<unsigned>(integer_in(g.at("generations"), wg + ".generations", 1, 10000));
  if (g.contains("seed")) ns.seed = static_cast<unsigned>(integer_in(g.at("seed"), wg + ".seed", 0, 1000000));
  if (g.contains("crossover")) ns.crossover = finite_number(g.at("crossover"), wg + ".crossover");
  if (g.contains("eta_c")) ns.eta_c = finite_number(g.at("eta_c"), wg + ".eta_c");
  if (g.contains("mutation")) ns.mutation = finite_number(g.at("mutation"), wg + ".mutation");
  if (g.contains("eta_m")) ns.eta_m = finite_number(g.at("eta_m"), wg + ".eta_m");
  try {
    opt::check_nsga2_settings(ns);
  } catch (const std::invalid_argument& e) {
    throw InputError(W + " pareto." + e.what());
  }
  return ns;
}

void read_pareto(OptimizeFile& f, const opt::RobustSpec& proto, const json& d, const json& req, const std::string& W) {
  const json& p = required(d, "pareto", W);
  const std::string w = W + " pareto";
  only_keys(p, w, {"method", "samples", "seed", "nsga2", "epsilon", "reference_point"});
  // Only the epsilon-constraint sweep runs NLopt, with the optimizer's algorithm and tolerances;
  // its budget and seed are pareto.epsilon's. Anything else in optimizer would do nothing. (A
  // reliability requirement is refused in this mode by load_rbdo_options, which says why.)
  if (d.contains("optimizer") && !req.contains("probability")) {
    const json& o = d.at("optimizer");
    if (!p.contains("epsilon"))
      reject(W + " optimizer", o, "mode \"pareto\" runs NLopt only in the pareto.epsilon sweep: give optimizer with pareto.epsilon or leave it out");
    for (const char* k : {"starts", "max_evaluations", "seed"})
      if (o.contains(k)) reject(W + " optimizer." + k, o.at(k), std::string("mode \"pareto\" takes it from pareto.epsilon.") + k);
  }
  if (p.contains("epsilon")) f.epsilon = read_epsilon(p.at("epsilon"), w + ".epsilon");
  if (p.contains("reference_point")) read_reference_point(f, proto, p.at("reference_point"), w);
  if (p.contains("nsga2")) f.nsga2 = read_nsga2(p.at("nsga2"), w + ".nsga2", W);
  if (p.contains("method")) {
    if (p.at("method") != "sobol" && p.at("method") != "lhs") reject(w + ".method", p.at("method"), "must be \"sobol\" or \"lhs\"");
    f.pareto_method = p.at("method").get<std::string>();
  }
  f.pareto_samples = static_cast<std::size_t>(integer_in(required(p, "samples", w), w + ".samples", 1, 100000));
  if (p.contains("seed")) f.pareto_seed = seed_value(p.at("seed"), w + ".seed");
}

/// The deterministic and Pareto modes' total work at its most, against the one work bound
/// (doc_rules.h; a reliability requirement counts its own in load_rbdo_options): every evaluation
/// simulates each scenario of its variant.
void check_optimize_work(const OptimizeFile& f, const json& d, const std::string& W) {
  if (d.contains("requirement") && d.at("requirement").contains("probability")) return;
  const double per_evaluation = static_cast<double>(f.specs.front().scenarios.size());
  const double variants = static_cast<double>(f.specs.size());
  if (f.mode == "optimize") {
    const double search = variants * f.settings.starts * f.settings.nlopt.max_evaluations * per_evaluation;
    const double check = static_cast<double>(f.tolerance.samples) * per_evaluation;
    const auto [key, value] = check > search ? named_key(d, {"tolerance_check.samples"})
                                             : named_key(d, {"optimizer.max_evaluations", "optimizer.starts", "variants"});
    check_work_bound(W + " " + key, value, "optimization", search + check,
                     "variants x starts x max_evaluations x scenarios, plus tolerance_check.samples x scenarios");
    return;
  }
  const double sample = variants * static_cast<double>(f.pareto_samples) * per_evaluation;
  const double nsga2 = f.nsga2 ? variants * f.nsga2->population * (1.0 + f.nsga2->generations) * per_evaluation : 0;
  const double epsilon = f.epsilon ? variants * f.epsilon->levels * f.epsilon->starts * f.epsilon->max_evaluations * per_evaluation : 0;
  const auto [key, value] = nsga2 >= sample && nsga2 >= epsilon ? named_key(d, {"pareto.nsga2.generations", "pareto.nsga2.population"})
                            : epsilon >= sample                 ? named_key(d, {"pareto.epsilon.max_evaluations", "pareto.epsilon.levels"})
                                                                : named_key(d, {"pareto.samples"});
  check_work_bound(W + " " + key, value, "Pareto study", sample + nsga2 + epsilon,
                   "variants x scenarios x (samples + population x (1 + generations) + levels x starts x max_evaluations)");
}

}  // namespace

OptimizeFile load_optimize_file(const std::string& path, const std::atomic<bool>* cancel) {
  OptimizeFile f;
  f.file = path;
  f.doc = read_input_file(path, cancel);
  const json& d = f.doc;
  const std::string W = path + ":";
  read_optimize_head(f, d, path, W);
  json base = base_input(d, W);
  const json& cases = required(d, "cases", W);
  if (!cases.is_array() || cases.empty()) reject(W + " cases", cases, "must be a non-empty array of {name, launch}");
  const Caliber caliber = read_caliber(d, cases, W);
  read_variants(f, d, W);
  const json er = restitution_list(d, base, W);
  count_then_compare_lists(d, cases, er, W, cancel);

  opt::RobustSpec proto;
  proto.caliber_mm = caliber.mm;
  std::set<std::string> case_names;
  const json scenarios = d.contains("impact_laws") ? cases_under_laws(cases, d.at("impact_laws"), W) : cases;
  // Messages name the file's own index of a case (a law's copy shares it).
  for (std::size_t c = 0; c < scenarios.size(); ++c) read_case(proto, case_names, d, scenarios[c], c % cases.size(), base, er, caliber, W);
  const json& b = required(d, "bounds", W);
  read_bounds(proto, b, W);
  const json& req = required(d, "requirement", W);
  read_requirement(proto, req, W);
  build_specs(f, proto, base, b, W);

  if (d.contains("optimizer")) read_optimizer(f.settings, d.at("optimizer"), W);
  try {
    opt::check_settings(f.settings.nlopt, opt::RobustPalletProblem(f.specs.front()).constraint_count());
  } catch (const std::invalid_argument& e) {
    throw InputError(W + " " + e.what());
  }

  if (f.mode == "pareto") {
    read_pareto(f, proto, d, req, W);
  } else if (d.contains("pareto")) {
    reject(W + " pareto", d.at("pareto"), "only with mode \"pareto\"");
  }
  if (d.contains("tolerance_check") && (f.mode != "optimize" || req.contains("probability")))
    reject(W + " tolerance_check", d.at("tolerance_check"),
           "only in mode \"optimize\" without requirement.probability (a reliability-based design verifies itself)");
  f.tolerance = load_tolerance_check(d, W);
  if (f.mode == "optimize" && !req.contains("probability")) {
    // The check's inputs are checked now, at the centre of the box, not after the search.
    const opt::RobustPalletProblem p(f.specs.front());
    std::vector<double> centre;
    for (std::size_t i = 0; i < p.dimension(); ++i) centre.push_back(0.5 * (p.bounds().first[i] + p.bounds().second[i]));
    (void)tolerance_check_options(f.tolerance, p, centre, W);
  }
  check_optimize_work(f, d, W);
  return f;
}

namespace {

}  // namespace

std::string scenario_status(const opt::ScenarioOutcome& so) { return so.valid ? to_string(so.status) : "invalid"; }

json outcome_cases(const opt::RobustPalletProblem& p, const opt::RobustOutcome& o, const std::vector<double>& x) {
  json cases = json::array();
  const opt::RobustSpec& spec = p.spec();
  for (std::size_t k = 0; k < o.scenarios.size(); ++k) {
    const opt::Scenario& sc = spec.scenarios[k];
    const opt::ScenarioOutcome& so = o.scenarios[k];
    const double s = so.safety_distance_m;
    // A case passes when it arms regularly inside the window and under the force limit.
    const bool pass = so.armed() && s >= spec.required_distance_m() && (!spec.has_max_distance() || s <= spec.allowed_distance_m()) &&
                      so.peak_force_N <= spec.max_force_N;
    cases.push_back({{"name", sc.name},
                     {"launch", {{"spin_rpm", sc.launch.spin_rpm}, {"muzzle_velocity_mps", sc.launch.muzzle_velocity_mps},
                                 {"caliber_mm", sc.launch.caliber_mm}}},
                     {"restitution", sc.restitution},
                     {"status", scenario_status(so)},
                     {"message", so.message},
                     {"arming_time_s", so.arming_time_s},
                     {"revolutions_to_arm", so.revolutions_to_arm},
                     {"safety_distance_m", s},
                     {"safety_distance_calibers", s / (sc.launch.caliber_mm * 1e-3)},
                     {"peak_force_N", so.peak_force_N},
                     {"max_force_N", {{"F12", so.max_F12_N}, {"F23", so.max_F23_N}, {"Pn", so.max_Pn_N}}},
                     {"tooth_skips", so.tooth_skips},
                     {"max_penetration_mm", so.max_penetration_mm},
                     {"pass", pass},
                     {"input", input_to_json(p.input_for(x, k))}});
  }
  return cases;
}

void add_requirement_report(json& j, const opt::RobustPalletProblem& p, const opt::RobustOutcome& o) {
  const opt::RobustSpec& spec = p.spec();
  const std::vector<opt::ConstraintValue> cv = p.constraint_values(o);
  json cs = json::array();
  for (const opt::ConstraintValue& c : cv)
    cs.push_back({{"name", c.name}, {"relation", c.relation}, {"value", c.value}, {"limit", c.limit}, {"normalized", c.normalized},
                  {"satisfied", c.satisfied()}});
  j["constraints"] = cs;
  j["active_constraint"] = opt::RobustPalletProblem::active_constraint(cv);
  j["min_distance_m"] = o.s_min_m;
  j["max_distance_m"] = o.s_max_m;
  j["min_distance_calibers"] = o.s_min_m / (spec.caliber_mm * 1e-3);
  j["max_distance_calibers"] = o.s_max_m / (spec.caliber_mm * 1e-3);
  j["required_distance_m"] = spec.required_distance_m();
  j["allowed_distance_m"] = spec.has_max_distance() ? json(spec.allowed_distance_m()) : json(nullptr);
  j["target_distance_m"] = spec.target_distance_m;
  j["peak_force_N"] = o.peak_force_N;
  j["max_force_N"] = spec.max_force_N;
  j["force_measure"] = opt::to_string(spec.force_measure);
}

opt::RobustPalletProblem::SimulateFn logged_simulate(opt::EvaluationLog& log, const std::atomic<bool>* cancel) {
  RunOptions ro;
  ro.cancel = cancel;
  return [&log, ro](const SimulationInput& in) {
    const std::string doc = input_to_json(in).dump();
    if (std::optional<SimulationResult> r = log.find(doc)) return std::move(*r);
    SimulationResult r = simulate(in, ro);
    log.append(doc, r);
    return r;
  };
}

namespace {

json variables_object(const opt::RobustPalletProblem& p, const std::vector<double>& x) {
  json v = json::object();
  for (std::size_t i = 0; i < x.size(); ++i) v[p.spec().variables[i]] = x[i];
  return v;
}

std::string variables_text(const opt::RobustPalletProblem& p, const std::vector<double>& x) {
  std::string s;
  for (std::size_t i = 0; i < x.size(); ++i) s += (i ? ", " : "") + p.spec().variables[i] + " = " + fixed(x[i], 4);
  return s;
}

/// history.csv of an optimize-mode run (one row per evaluation of every start, with each
/// scenario's outcome) and the counts and per-start records best.json reports.
struct OptimizationHistory {
  std::string csv;
  json nlopt_runs = json::array();
  std::size_t evaluations = 0, feasible = 0, with_failed_scenario = 0;
  std::map<std::string, std::size_t> scenario_runs;
};

OptimizationHistory optimization_history(const OptimizeFile& f, const std::vector<opt::RobustPalletProblem>& problems,
                                         const std::vector<opt::StartResult>& runs, const OutcomeMemo<opt::RobustOutcome>& outcomes) {
  std::ostringstream hist;
  OptimizationHistory history;
  const opt::RobustSpec& spec0 = problems.front().spec();
  hist << "variant,start,evaluation";
  for (const std::string& v : spec0.variables) hist << "," << v;
  hist << ",objective";
  for (const std::string& c : problems.front().constraint_names()) hist << ",c_" << c;
  hist << ",feasible,active_constraint,not_armed,min_distance_m,max_distance_m,peak_force_N";
  for (const opt::Scenario& sc : spec0.scenarios) {
    const std::string tag = " [" + sc.name + " e_r=" + num(sc.restitution) + "]";
    for (const char* col : {"status", "message", "s_m", "s_calibers", "Pn_N", "F12_N", "F23_N", "tooth_skips"}) hist << "," << csv_field(std::string(col) + tag);
  }
  hist << "\n";
  for (const opt::StartResult& r : runs) {
    history.evaluations += r.run.history.size();
    const opt::RobustPalletProblem& p = problems[r.problem];
    for (std::size_t k = 0; k < r.run.history.size(); ++k) {
      const auto& h = r.run.history[k];
      const opt::RobustOutcome& o = outcomes.at(r.problem, h.x);
      const auto cv = p.constraint_values(o);
      history.feasible += o.feasible();
      history.with_failed_scenario += o.not_armed > 0;
      hist << f.variants[r.problem] << "," << r.start << "," << k;
      for (double xi : h.x) hist << "," << num(xi);
      hist << "," << num(h.eval.objective);
      for (double c : h.eval.constraints) hist << "," << num(c);
      hist << "," << (h.eval.violation() == 0 ? 1 : 0) << "," << opt::RobustPalletProblem::active_constraint(cv) << "," << o.not_armed
           << "," << num(o.s_min_m) << "," << num(o.s_max_m) << "," << num(o.peak_force_N);
      for (std::size_t s = 0; s < o.scenarios.size(); ++s) {
        const opt::ScenarioOutcome& so = o.scenarios[s];
        const std::string st = scenario_status(so);
        ++history.scenario_runs[st];
        hist << "," << st << "," << csv_field(so.message) << "," << num(so.safety_distance_m) << ","
             << num(so.safety_distance_m / (p.spec().caliber_mm * 1e-3)) << "," << num(so.max_Pn_N) << "," << num(so.max_F12_N) << ","
             << num(so.max_F23_N) << "," << so.tooth_skips;
      }
      hist << "\n";
    }
    history.nlopt_runs.push_back({{"variant", f.variants[r.problem]},
                          {"start", r.start},
                          {"x0", r.x0},
                          {"ran", r.ran},
                          {"return_code", r.run.code},
                          {"return_name", r.run.code_name},
                          {"success", r.run.success},
                          {"message", r.run.message},
                          {"evaluations", r.run.history.size()},
                          {"best_x", r.run.best_x},
                          {"best_objective", r.run.best.objective},
                          {"best_violation", r.run.best.violation()}});
  }
  history.csv = hist.str();
  return history;
}

/// Rank 0: the results of the simulations other ranks ran, from their log records, so that their
/// evaluations' outcomes can be rebuilt for history.csv without simulating again.
struct RemoteResults {
  std::mutex mutex;
  std::unordered_map<std::string, SimulationResult> by_input;
};

/// A start's objective: a logged simulation is replayed, a new one runs here with ro and its record
/// goes to rank 0 at once (cluster::TaskContext::emit), which appends it to the log. A run that ro's
/// cancel flag abandons throws SimulationCancelled out of the start, before anything is emitted.
cluster::EvaluateFactory search_objective(const std::vector<opt::RobustPalletProblem>& problems, cluster::SharedLog& log,
                                          OutcomeMemo<opt::RobustOutcome>& outcomes, Progress& progress, const RunOptions& ro) {
  return [&problems, &log, &outcomes, &progress, &ro](std::size_t pi, cluster::TaskContext& ctx) {
    const opt::RobustPalletProblem& p = problems[pi];
    const opt::RobustPalletProblem::SimulateFn sim = [&log, &ctx, &ro](const SimulationInput& in) {
      const std::string doc = input_to_json(in).dump();
      if (std::optional<SimulationResult> r = log.find(doc)) {
        ctx.poll();
        return std::move(*r);
      }
      SimulationResult r = simulate(in, ro);
      ctx.emit(opt::EvaluationLog::record_line(doc, r));
      return r;
    };
    return memoised_objective(pi, [&p, sim](const std::vector<double>& x) { return p.evaluate(x, sim); },
                              &opt::RobustPalletProblem::to_evaluation, outcomes, progress);
  };
}

/// Rank 0's handling of a record a start emitted: it goes to the log and, in a distributed run, its
/// result is kept for replay_remote_outcomes.
std::function<void(const std::string&)> record_emitted(cluster::SharedLog& log, const cluster::Session& session, RemoteResults& remote) {
  return [&log, &session, &remote](const std::string& line) {
    log.append_line(line);
    if (!session.distributed()) return;
    const nlohmann::json record = nlohmann::json::parse(line);
    SimulationResult r = opt::EvaluationLog::result_of_line(line);
    std::lock_guard<std::mutex> lk(remote.mutex);
    remote.by_input.emplace(record.at("input").dump(), std::move(r));
  };
}

/// The outcomes of the evaluations other ranks made, from the records they sent (the same numbers
/// bit for bit, as on --resume).
void replay_remote_outcomes(const std::vector<opt::RobustPalletProblem>& problems, const std::vector<opt::StartResult>& runs,
                            const cluster::SharedLog& log, const RemoteResults& remote, OutcomeMemo<opt::RobustOutcome>& outcomes) {
  const opt::RobustPalletProblem::SimulateFn replay = [&](const SimulationInput& in) {
    const std::string doc = input_to_json(in).dump();
    if (std::optional<SimulationResult> r = log.find(doc)) return std::move(*r);
    if (const auto it = remote.by_input.find(doc); it != remote.by_input.end()) return it->second;
    return simulate(in);
  };
  for (const opt::StartResult& r : runs)
    for (const opt::EvaluationRecord& h : r.run.history)
      if (!outcomes.contains(r.problem, h.x)) outcomes.record(r.problem, h.x, problems[r.problem].evaluate(h.x, replay));
}

double failed_share_of(const OptimizationHistory& history) {
  return history.evaluations > 0 ? static_cast<double>(history.with_failed_scenario) / static_cast<double>(history.evaluations) : 0.0;
}

/// The ready simulate document's case: the one that sets min_distance_m (the least armed distance,
/// or the first case that did not arm).
std::size_t worst_case(const opt::RobustOutcome& best) {
  std::size_t worst = 0;
  for (std::size_t k = 0; k < best.scenarios.size(); ++k) {
    const auto& a = best.scenarios[k];
    const auto& w = best.scenarios[worst];
    if (w.armed() && (!a.armed() || a.safety_distance_m < w.safety_distance_m)) worst = k;
  }
  return worst;
}

/// best.json: the chosen design x of bp, its fresh outcome best, the counts of the search and the
/// case of best.input.json.
json best_json(const OptimizeFile& f, const opt::RobustPalletProblem& bp, const std::vector<double>& x, const opt::RobustOutcome& best,
               const OptimizationHistory& history, std::size_t worst) {
  const ResolvedPallet pallet = resolved_pallet(bp.input_for(x, 0));
  json result = {{"design", design_object(bp, x)},
                 {"variables", variables_object(bp, x)},
                 {"pallet", {{"c_mm", pallet.c_mm}, {"alpha_en_deg", pallet.alpha_en_deg}, {"alpha_ex_deg", pallet.alpha_ex_deg}}},
                 {"cases", outcome_cases(bp, best, x)},
                 {"feasible", best.feasible()},
                 {"objective", best.objective}};
  add_requirement_report(result, bp, best);
  result.update(json{{"seed", f.settings.seed},
                     {"algorithm", f.settings.nlopt.algorithm},
                     {"local_algorithm", f.settings.nlopt.local_algorithm},
                     {"nlopt_runs", history.nlopt_runs},
                     {"evaluations", history.evaluations},
                     {"evaluation_summary",
                      {{"evaluations", history.evaluations},
                       {"feasible", history.feasible},
                       {"with_a_failed_scenario", history.with_failed_scenario},
                       {"failed_share", failed_share_of(history)},
                       {"scenario_runs_by_status", history.scenario_runs}}},
                     {"sadfor", version_json()},
                     {"input", {{"file", escaped_text(f.file)}, {"optimize", f.doc}, {"base_input", input_to_json(bp.input_for(x, 0))}}}});
  result["best_input_case"] = worst;
  return result;
}

/// What a finished search did, as the summary lines and the warning when most evaluations had a
/// scenario that did not arm.
CommandResult optimization_report(const OptimizeFile& f, const std::vector<opt::StartResult>& runs, std::size_t b, const opt::RobustPalletProblem& bp,
                                  const opt::RobustOutcome& best, const json& result, const OptimizationHistory& history, double seconds,
                                  int threads, std::size_t logged, const std::string& out) {
  const std::vector<double>& x = runs[b].run.best_x;
  const opt::RobustSpec& spec = bp.spec();
  const double failed_share = failed_share_of(history);
  CommandResult command_result;
  command_result.summary += formatted("optimize %s: best %s %s: %s (active constraint %s), s from %.2f to %.2f m (window %.2f to %s m, target %.2f m), "
              "peak %s %.3g N (limit %.3g N)\n",
              f.name.c_str(), f.variants[runs[b].problem].c_str(), variables_text(bp, x).c_str(), best.feasible() ? "feasible" : "INFEASIBLE",
              result.at("active_constraint").get<std::string>().c_str(), best.s_min_m, best.s_max_m, spec.required_distance_m(),
              spec.has_max_distance() ? fixed(spec.allowed_distance_m(), 2).c_str() : "inf", spec.target_distance_m,
              opt::to_string(spec.force_measure), best.peak_force_N, spec.max_force_N);
  for (const opt::StartResult& r : runs)
    command_result.summary += formatted("  %s start %zu: %s after %zu evaluations%s%s\n", f.variants[r.problem].c_str(), r.start, r.run.code_name.c_str(),
                r.run.history.size(), r.run.message.empty() ? "" : ": ", r.run.message.c_str());
  command_result.summary += formatted("  %zu evaluations (%zu feasible; %zu = %.1f %% with a scenario that did not arm) in %.1f s on %d thread(s)%s; wrote %s, %s, %s\n",
              history.evaluations, history.feasible, history.with_failed_scenario, 100.0 * failed_share, seconds,
              threads,
              logged > 0 ? (", " + std::to_string(logged) + " simulations reused from the log").c_str() : "",
              path_in(out, "best.json").c_str(), path_in(out, "best.input.json").c_str(), path_in(out, "history.csv").c_str());
  if (failed_share > 0.5)
    command_result.notice += formatted("sadfor: warning: %.0f %% of the evaluations had a scenario that did not arm (history.csv says why)\n",
                 100.0 * failed_share);
  return command_result;
}

CommandResult run_optimization(const OptimizeFile& f, const std::string& out, const LoggedRunOptions& oo, const cluster::Session& session,
                     int threads) {
  std::vector<opt::RobustPalletProblem> problems;
  for (const opt::RobustSpec& s : f.specs) problems.emplace_back(s);
  // Rank 0 opens and alone writes the log; every rank replays what it held at the start.
  const LogLocation log_at(path_in(out, "evaluations.log"), session.root());
  cluster::SharedLog log(session, log_at.dir_fd(), log_at.name(), log_at.path(), oo.resume, log_base_document());
  const std::size_t logged = log.size();
  const std::size_t per_start = static_cast<std::size_t>(f.settings.nlopt.max_evaluations);
  Progress progress("optimize " + f.name + " (evaluations, at most)", problems.size() * f.settings.starts * per_start,
                    oo.progress && session.root());
  OutcomeMemo<opt::RobustOutcome> outcomes(problems.size());
  RemoteResults remote;
  std::vector<opt::BoxProblem> boxes;
  for (const opt::RobustPalletProblem& p : problems) boxes.push_back({nullptr, p.constraint_count(), p.bounds().first, p.bounds().second});
  opt::MultistartSettings ms = f.settings;
  ms.threads = oo.threads;
  ms.cancel = oo.cancel;
  // In one process the interrupt also abandons the runs in flight (SimulationCancelled, which
  // run_optimize_command turns into the interrupted end). Across ranks a run abandoned on one rank
  // would break the exchange of the starts: there they finish, as in uq.
  RunOptions ro;
  if (!session.distributed()) ro.cancel = oo.cancel;
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<opt::StartResult> runs = cluster::distributed_multistart(session, boxes, ms, search_objective(problems, log, outcomes, progress, ro),
                                                                       record_emitted(log, session, remote));
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  progress.finish();
  if (oo.cancel && oo.cancel->load()) {
    return {CommandStatus::Interrupted, "",
            "sadfor: interrupted; the finished simulations are in " + path_in(out, "evaluations.log") +
                ": rerun with --resume to continue (no other file was written)\n"};
  }
  if (!session.root()) return {};
  // Replaying the other ranks' evaluations looks their reused records up here too: the audit then
  // draws from every record the search reused, before anything is reported.
  replay_remote_outcomes(problems, runs, log, remote, outcomes);
  const LogAudit audit = audit_log(*log.local(), oo);
  if (audit.interrupted)
    return {CommandStatus::Interrupted, "",
            "sadfor: interrupted during the log audit; the finished simulations are in " + path_in(out, "evaluations.log") +
                ": rerun with --resume to continue (no other file was written)\n"};
  const std::size_t b = opt::best_start(runs);
  if (b == runs.size()) throw std::runtime_error("no optimization run produced a point");
  const opt::RobustPalletProblem& bp = problems[runs[b].problem];
  const std::vector<double>& x = runs[b].run.best_x;
  // Re-simulate the chosen design from scratch, so best.json reports fresh runs of the saved design.
  const opt::RobustOutcome best = bp.evaluate(x, [&ro](const SimulationInput& in) { return simulate(in, ro); });

  const OptimizationHistory history = optimization_history(f, problems, runs, outcomes);
  const std::size_t worst = worst_case(best);
  json result = best_json(f, bp, x, best, history, worst);
  const ToleranceCheckResult check =
      run_tolerance_check(tolerance_check_options(f.tolerance, bp, x, f.file + ":"), f.tolerance, path_in(out, "tolerance_check"), oo);
  if (check.interrupted)
    return {CommandStatus::Interrupted, "",
            "sadfor: interrupted during the tolerance check; its finished simulations are in " + path_in(out, "tolerance_check/evaluations.log") +
                ": rerun with --resume to continue (best.json was not written)\n"};
  result["tolerance_check"] = check.report;
  result["log_audit"] = audit.report;
  write_file_atomically(path_in(out, "history.csv"), history.csv);
  write_file_atomically(path_in(out, "best.input.json"), input_to_json(bp.input_for(x, worst)).dump(2) + "\n");
  write_file_atomically(path_in(out, "best.json"), result.dump(2) + "\n");
  CommandResult report = optimization_report(f, runs, b, bp, best, result, history, seconds, threads, logged, out);
  report.summary += audit.line;
  report.summary += check.summary;
  report.notice += check.warning;
  return report;
}

}  // namespace

namespace {

/// Every file a run of f may write into its output directory.
OutputClaim optimize_outputs(const OptimizeFile& f) {
  if (f.mode != "pareto") return {"optimization", f.name, {"best.json", "best.input.json", "history.csv", "evaluations.log"}, ""};
  return {"Pareto study", f.name,
          {"pareto.json", "pareto.csv", "pareto.md", "pareto_samples.dat", "pareto_front.dat", "pareto_outside.dat", "pareto.png",
           "pareto.svg", "pareto.png.gp", "pareto.svg.gp", "pareto.png.gp.err", "pareto.svg.gp.err", "pareto_nsga2.json",
           "pareto_nsga2.csv", "pareto_nsga2.md", "pareto_nsga2_samples.dat", "pareto_nsga2_front.dat", "pareto_nsga2_outside.dat",
           "pareto_nsga2.png", "pareto_nsga2.svg", "pareto_epsilon.json", "pareto_epsilon.csv", "pareto_epsilon.md",
           "pareto_epsilon_samples.dat", "pareto_epsilon_front.dat", "pareto_epsilon_outside.dat", "pareto_epsilon.png",
           "pareto_epsilon.svg", "evaluations.log"},
          ""};
}


}  // namespace

CommandResult run_optimize_command(const std::string& file, const std::string& out_dir, const LoggedRunOptions& opt) {
  const cluster::Session one_process;
  const cluster::Session& session = opt.session != nullptr ? *opt.session : one_process;
  LoggedRunOptions options = opt;
  options.session = &session;
  OptimizeFile f;
  std::optional<RbdoOptions> rbdo;
  LoggedCommand command;
  command.name = "optimize";
  command.parse = [&] {
    f = load_optimize_file(file, opt.cancel);
    rbdo = load_rbdo_options(f);
    // Checked with the input, on every rank alike, so that a refusal never comes after the search.
    if (f.mode == "optimize" && !rbdo && !out_dir.empty()) check_tolerance_directory(path_in(out_dir, "tolerance_check"), opt.resume, opt.restart);
    // Under MPI only the multistart of mode "optimize" is shared; the other modes would run once per
    // rank over one --out.
    if (session.distributed() && (f.mode == "pareto" || rbdo))
      throw InputError(file + ": " + (rbdo ? "requirement.probability" : "mode") + ": value " +
                       (rbdo ? f.doc.at("requirement").at("probability").dump() : json(f.mode).dump()) + ": " +
                       (rbdo ? "a reliability-based optimization" : "a Pareto study") + " runs in one process, not under MPI (" +
                       session.describe() + "): start it without mpirun");
  };
  // The optimize document fixes the work (its base input is embedded in it).
  command.plan_fingerprint = [&] { return cluster::fingerprint(f.doc.dump()); };
  command.outputs = [&] { return optimize_outputs(f); };
  // Each mode writes its outputs as it goes (the Pareto modes front by front), so the report step
  // has nothing left to do.
  // A run the interrupt abandoned (SimulationCancelled) has no result, so the mode it belongs to
  // cannot go on: the command ends interrupted, its logged runs kept for --resume.
  command.evaluate = [&](int threads) {
    try {
      if (f.mode == "pareto") return run_pareto(f, out_dir, options);
      if (rbdo) return run_rbdo(f, *rbdo, out_dir, options);
      return run_optimization(f, out_dir, options, session, threads);
    } catch (const SimulationCancelled&) {
      return CommandResult{CommandStatus::Interrupted, "",
                           "sadfor: interrupted; the runs in flight were abandoned, the finished simulations are in " +
                               path_in(out_dir, "evaluations.log") + ": rerun with --resume to continue\n"};
    }
  };
  command.report = [](int, CommandResult&) {};
  return run_logged(command, file, out_dir, options);
}

}  // namespace sadfor::app
