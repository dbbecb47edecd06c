#include "commands/optimize/tolerance_check.h"

#include <algorithm>
#include <cctype>
#include <set>

#include <sys/stat.h>

#include "commands/common/output_claim.h"
#include "commands/uq/uq_outputs.h"
#include "io/config_json.h"
#include "io/doc_rules.h"
#include "io/plot.h"
#include "io/safe_output.h"
#include "io/text_format.h"

namespace sadfor::app {

using nlohmann::json;

ToleranceCheckOptions load_tolerance_check(const json& doc, const std::string& W) {
  ToleranceCheckOptions t;
  if (!doc.contains("tolerance_check")) return t;
  const std::string w = W + " tolerance_check";
  const json& tc = doc.at("tolerance_check");
  if (!tc.is_object()) reject(w, tc, "must be an object {samples, seed, inputs, correlation}");
  only_keys(tc, w, {"samples", "seed", "inputs", "correlation"});
  if (tc.contains("samples")) t.samples = integer_in(tc.at("samples"), w + ".samples", 16, 1000000);
  if (tc.contains("seed")) t.seed = seed_value(tc.at("seed"), w + ".seed");
  if (tc.contains("inputs")) t.inputs = tc.at("inputs");
  if (tc.contains("correlation")) {
    if (!tc.contains("inputs")) reject(w + ".correlation", tc.at("correlation"), "needs tolerance_check.inputs (it correlates them)");
    t.correlation = tc.at("correlation");
  }
  return t;
}

namespace {

json normal_3sigma(const std::string& key, double tolerance) {
  return {{"key", key}, {"distribution", "normal"}, {"tolerance_3sigma", tolerance}};
}

json uniform(const std::string& key, double lower, double upper) {
  return {{"key", key}, {"distribution", "uniform"}, {"lower", lower}, {"upper", upper}};
}

}  // namespace

json default_tolerance_inputs(const json& base) {
  json in = json::array({normal_3sigma("design.b_mm", 0.01), normal_3sigma("design.lambda_deg", 0.1),
                         normal_3sigma("design.L_prime_mm", 0.01), normal_3sigma("design.a_mm", 0.01)});
  // The constructed pallet's own drawing tolerances, as deviations of c and the angles (model.md (M9)).
  if (!base.at("design").contains("c_mm"))
    for (const json& t : {normal_3sigma("design.c_deviation_mm", 0.01), normal_3sigma("design.alpha_en_deviation_deg", 0.1),
                          normal_3sigma("design.alpha_ex_deviation_deg", 0.1)})
      in.push_back(t);
  for (const json& t : {uniform("model.mu", 0.05, 0.15), uniform("model.mu1", 0.05, 0.15), uniform("model.restitution", 0.0, 0.4)})
    in.push_back(t);
  // The densities of the materials the variant's parts are made of, +-3 % around their values.
  std::string set = base.at("design").at("variant").get<std::string>();
  std::transform(set.begin(), set.end(), set.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  std::set<std::string> used;
  for (const auto& [part, material] : base.at("materials").at(set).items()) used.insert(material.get<std::string>());
  for (const std::string& m : used) {
    const double rho = base.at("materials").at("densities").at(m).get<double>();
    in.push_back(uniform("materials.densities." + m, 0.97 * rho, 1.03 * rho));
  }
  return in;
}

namespace {

bool samples_key(const json& inputs, const std::string& key) {
  for (const json& in : inputs)
    if (in.is_object() && in.value("key", json()) == key) return true;
  return false;
}

}  // namespace

std::vector<UqCase> check_cases(const opt::RobustPalletProblem& p, const std::vector<double>& x, const json& inputs) {
  const opt::RobustSpec& spec = p.spec();
  const bool er_sampled = samples_key(inputs, "model.restitution");
  std::set<std::string> names;
  std::vector<UqCase> cases;
  for (std::size_t k = 0; k < spec.scenarios.size(); ++k) {
    std::string name = spec.scenarios[k].name;
    if (!er_sampled) name += formatted(" e_r=%g", spec.scenarios[k].restitution);
    if (!names.insert(name).second) continue;  // another restitution of a case whose e_r is sampled
    const json doc = input_to_json(p.input_for(x, k));
    UqCase c;
    c.name = name;
    c.launch = doc.at("launch");
    c.caliber_mm = spec.caliber_mm;
    c.model = doc.at("model");
    cases.push_back(std::move(c));
  }
  return cases;
}

std::vector<std::string> overridden_case_options(const opt::RobustPalletProblem& p, const json& inputs) {
  std::vector<std::string> notes;
  const json base_model = input_to_json(p.spec().base).at("model");
  for (const opt::Scenario& s : p.spec().scenarios) {
    if (!s.model) continue;
    SimulationInput in = p.spec().base;
    in.model = *s.model;
    const json model = input_to_json(in).at("model");
    for (const auto& [k, v] : model.items()) {
      if (k == "restitution" || v == base_model.value(k, json()) || !samples_key(inputs, "model." + k)) continue;
      notes.push_back("case \"" + s.name + "\" sets model." + k + " = " + v.dump() + "; the check samples it instead");
    }
  }
  std::sort(notes.begin(), notes.end());
  notes.erase(std::unique(notes.begin(), notes.end()), notes.end());
  return notes;
}

UqOptions tolerance_check_options(const ToleranceCheckOptions& t, const opt::RobustPalletProblem& p, const std::vector<double>& x,
                                  const std::string& W) {
  const opt::RobustSpec& spec = p.spec();
  UqOptions o;
  o.file = W;
  o.name = "tolerance_check";
  o.title = "Tolerance check of the chosen design";
  o.base = input_to_json(p.input_for(x, 0));
  o.base.erase("launch");
  add_pallet_deviation_keys(o.base);
  const json inputs = t.inputs.is_null() ? default_tolerance_inputs(o.base) : t.inputs;
  o.cases = check_cases(p, x, inputs);
  o.requirement.min_calibers = spec.min_calibers;
  if (spec.has_max_distance()) o.requirement.max_calibers = spec.max_calibers;
  load_uq_inputs(inputs, t.correlation.is_null() ? nullptr : &t.correlation, W + " tolerance_check", o.base, o);
  o.method = UqMethod::Sobol;
  o.samples = t.samples;
  o.replicates = 1;
  o.seed = t.seed;
  o.doc = {{"tolerance_check", {{"samples", t.samples}, {"seed", t.seed}, {"inputs", inputs},
                                {"inputs_from", t.inputs.is_null() ? "the default set" : "the file's tolerance_check.inputs"},
                                {"notes", overridden_case_options(p, inputs)}}}};
  return o;
}

namespace {

/// "p [lower, upper]" with three significant digits.
std::string interval_text(const json& p) {
  return formatted("%.3g [%.3g, %.3g]", p.at("estimate").get<double>(), p.at("lower95").get<double>(), p.at("upper95").get<double>());
}

/// The engagement margin's 1 % quantile over every run of the check (null: no run caught a tooth).
json margin_q01(const json& summary) {
  const json& q = summary.at("all_cases").at("statistics").at("margins").at("engagement_margin_mm").at("quantiles");
  return q.is_object() ? q.value("0.01", json()) : json();
}

/// The check's verdict: a warning when P(early) may exceed early_warning (its upper95 does), any
/// point armed early, or the engagement margin's 1 % quantile is <= 0 (the teeth of 1 % of the
/// builds are caught at the arm tip or lost: the runaway cliff, docs/model.md 9.7).
std::string cliff_warning(const json& summary, const ToleranceCheckOptions& t, std::size_t points) {
  const json& early = summary.at("all_cases").at("probabilities").at("early");
  const double upper = early.at("upper95").get<double>();
  const std::size_t count = early.at("count").get<std::size_t>();
  const json q = margin_q01(summary);
  const bool thin = q.is_number() && q.get<double>() <= 0;
  if (upper <= t.early_warning && count == 0 && !thin) return "";
  std::string w = "sadfor: warning: the chosen design may sit near the runaway cliff: under its tolerances P(early) = " +
                  interval_text(early) + " (" + std::to_string(count) + " of " + std::to_string(points) + " points)";
  if (count == 0 && upper > t.early_warning) w += ", and " + std::to_string(points) + " points cannot show P(early) <= " + shortest(t.early_warning);
  if (thin) w += formatted(", and the engagement margin's 1 %% quantile is %.3g mm (<= 0)", q.get<double>());
  return w + " (tolerance_check/summary.json)\n";
}

}  // namespace

void check_tolerance_directory(const std::string& dir, bool resume, bool restart) {
  try {
    struct stat st {};
    if (::lstat(dir.c_str(), &st) != 0) return;  // made when the check runs
    if (S_ISLNK(st.st_mode) || !S_ISDIR(st.st_mode)) throw OutputError(dir + " exists and is not a directory (a link or a file): remove it");
    UqOptions names;
    names.method = UqMethod::Sobol;
    for (const std::string& f : uq_output_names(names)) check_output_target(path_in(dir, f));
  } catch (const OutputError& e) {
    throw InputError("--out: value " + value_text(json(dir), 1000) + ": " + e.what());
  }
  // With --restart the check's log is truncated when the check runs; without either flag an
  // earlier run's evaluations are never silently discarded.
  if (!restart) refuse_to_truncate_log(dir, resume, restart);
}

ToleranceCheckResult run_tolerance_check(const UqOptions& o, const ToleranceCheckOptions& t, const std::string& dir,
                                         const LoggedRunOptions& opt) {
  ToleranceCheckResult r;
  make_output_subdirectory(dir);
  LoggedRunOptions inner = opt;
  inner.session = nullptr;  // the writing process alone
  const UqRun run = run_uq(o, dir, inner);
  if (run.interrupted) {
    r.interrupted = true;
    return r;
  }
  const json summary = uq_summary(o, run);
  write_uq_outputs(o, run, summary, dir);
  const json& all = summary.at("all_cases").at("probabilities");
  r.report = {{"directory", "tolerance_check"},
              {"inputs_from", o.doc.at("tolerance_check").at("inputs_from")},
              {"method", "sobol"},
              {"samples", o.samples},
              {"seed", o.seed},
              {"cases", o.cases.size()},
              {"window_calibers", {{"min", o.requirement.min_calibers},
                                   {"max", o.requirement.max_calibers ? json(*o.requirement.max_calibers) : json(nullptr)}}},
              {"window_note", "the safety requirement without the design margin margin_m"},
              {"probabilities", {{"early", all.at("early")}, {"dud", all.at("dud")}, {"late", all.at("late")}, {"invalid", all.at("invalid")},
                                 {"failure", all.at("failure")}}},
              {"warning_rule", "P(early) upper95 > " + shortest(t.early_warning) +
                                   ", any point arms early, or the engagement margin's 1 % quantile over the runs <= 0 mm"}};
  r.report["engagement_margin_q01_mm"] = margin_q01(summary);
  r.report["notes"] = o.doc.at("tolerance_check").at("notes");
  r.warning = cliff_warning(summary, t, o.samples);
  r.report["near_cliff"] = !r.warning.empty();
  for (const json& n : r.report.at("notes")) r.warning += "sadfor: note: tolerance check: " + n.get<std::string>() + "\n";
  r.warning += missing_gnuplot_notice();
  r.summary = formatted("  tolerance check (%zu Sobol points x %zu cases, %s): P(early) = %s, P(dud) = %s; wrote %s\n", o.samples, o.cases.size(),
                        o.doc.at("tolerance_check").at("inputs_from").get<std::string>().c_str(), interval_text(all.at("early")).c_str(), interval_text(all.at("dud")).c_str(),
                        path_in(dir, "summary.json").c_str());
  return r;
}

}  // namespace sadfor::app
