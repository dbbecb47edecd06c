#include "commands/study/study.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <map>
#include <set>
#include <sstream>

#include <unistd.h>

#include "cluster/agreement.h"
#include "cluster/distributed_map.h"
#include "cluster/rank_threads.h"
#include "commands/common/progress.h"
#include "commands/common/version.h"
#include "commands/study/study_outputs.h"
#include "core/escapement.h"
#include "io/config_json.h"
#include "io/doc_rules.h"
#include "io/key_path.h"
#include "io/output.h"
#include "io/plot.h"
#include "io/safe_output.h"
#include "io/text_format.h"
#include "optimizer/evaluation_log.h"
#include "optimizer/evaluator.h"
#include "optimizer/sampling.h"
#include "uq/failure_mode.h"

namespace sadfor::app {

namespace {

using nlohmann::json;

const std::set<std::string> kTopKeys = {"name", "title", "note", "base", "rows", "rows_from", "variables", "sampling",
                                        "cases", "impact_laws", "layout", "paper", "figure", "requirement"};
const std::set<std::string> kSections = {"design", "model", "launch", "train", "materials"};

/// Merges a partial simulate document (sections only) into doc, naming bad structure at `where`.
void merge_sections(json& doc, const json& part, const std::string& where, const std::set<std::string>& allowed) {
  if (!part.is_object()) reject(where, part, "must be an object");
  for (const auto& [k, v] : part.items()) {
    if (!allowed.count(k)) reject(where + "." + k, v, "unknown section (expected one of design, model, train, materials" +
                                                        std::string(allowed.count("launch") ? ", launch)" : ")"));
    if (!v.is_object()) reject(where + "." + k, v, "must be an object");
    overlay(doc[k], v);
  }
}

std::vector<StudyVariable> parse_variables(const json& vars, const std::string& where) {
  std::vector<StudyVariable> out;
  if (!vars.is_array()) reject(where, vars, "must be an array of variables");
  std::set<std::string> seen;
  for (std::size_t i = 0; i < vars.size(); ++i) {
    const std::string w = where + "[" + std::to_string(i) + "]";
    const json& v = vars[i];
    if (!v.is_object()) reject(w, v, "must be an object {key, values} or {key, min, max[, count]}");
    only_keys(v, w, {"key", "values", "min", "max", "count"});
    StudyVariable sv;
    const json& key = required(v, "key", w);
    if (!key.is_string()) reject(w + ".key", key, "must be a dotted key such as design.lambda_deg");
    sv.key = key.get<std::string>();
    const std::string section = sv.key.substr(0, sv.key.find('.'));
    if (sv.key.find('.') == std::string::npos || !kSections.count(section) || section == "launch")
      reject(w + ".key", key, "must start with design., model., train. or materials. (launch values belong to cases)");
    if (!seen.insert(sv.key).second) reject(w + ".key", key, "variable declared twice");
    if (v.contains("values")) {
      const json& vals = v.at("values");
      if (v.contains("min") || v.contains("max") || v.contains("count"))
        reject(w, v, "give either values or min/max[/count], not both");
      if (!vals.is_array() || vals.empty()) reject(w + ".values", vals, "must be a non-empty array");
      for (const json& x : vals) {
        if (!x.is_number() && !x.is_string() && !x.is_boolean()) reject(w + ".values", x, "must be numbers, strings or booleans");
        sv.values.push_back(x);
      }
      // Repeats are found after the count (load_study_plan), so that a huge list is refused by its size.
    } else {
      sv.min = finite_number(required(v, "min", w), w + ".min");
      sv.max = finite_number(required(v, "max", w), w + ".max");
      if (!(sv.max > sv.min)) reject(w + ".max", v.at("max"), "must be greater than min");
      if (v.contains("count")) {
        const json& c = v.at("count");
        if (!c.is_number_integer() || c.get<long long>() < 2 || c.get<long long>() > 100000)
          reject(w + ".count", c, "must be an integer from 2 to 100000");
        for (double x : opt::linspace(sv.min, sv.max, c.get<std::size_t>())) sv.values.push_back(x);
      } else {
        sv.sampled = true;
      }
    }
    out.push_back(std::move(sv));
  }
  return out;
}

std::vector<StudyCase> parse_cases(const json& cases, const std::string& where) {
  if (!cases.is_array() || cases.empty()) reject(where, cases, "must be a non-empty array of {name, launch}");
  std::vector<StudyCase> out;
  std::set<std::string> names;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const std::string w = where + "[" + std::to_string(i) + "]";
    const json& c = cases[i];
    if (!c.is_object()) reject(w, c, "must be an object {name, launch}");
    only_keys(c, w, {"name", "launch"});
    const json& name = required(c, "name", w);
    if (!name.is_string() || name.get<std::string>().empty()) reject(w + ".name", name, "must be a non-empty string");
    if (!names.insert(name.get<std::string>()).second) reject(w + ".name", name, "case name used twice");
    const json& launch = required(c, "launch", w);
    if (!launch.is_object()) reject(w + ".launch", launch, "must be an object");
    out.push_back({name.get<std::string>(), launch, ""});
  }
  return out;
}

/// Model-form uncertainty: every case under every law of the file's impact_laws, as "NAME [LAW]"
/// (law-major), so that a requirement passes a design only when it holds under every law. A
/// variable that sets model.impact_law itself would contradict the list: refused.
std::vector<StudyCase> cases_under_laws(const std::vector<StudyCase>& cases, const json& doc, const std::vector<StudyVariable>& vars,
                                        const std::string& W) {
  const std::vector<std::string> laws = impact_law_list(doc.at("impact_laws"), W + ": impact_laws");
  for (const StudyVariable& v : vars)
    if (v.key == "model.impact_law")
      reject(W + ": impact_laws", doc.at("impact_laws"), "a variable varies model.impact_law already: give the laws in one place");
  std::vector<StudyCase> out;
  for (const std::string& law : laws)
    for (const StudyCase& c : cases) out.push_back({case_under_law(c.name, law), c.launch, law});
  return out;
}

/// The study document, refused when it is an optimize file or has an unknown key, with rows_from's
/// rows read in; rows_where becomes where the rows come from (the rows_from file, if any). The
/// parse of each file stops once cancel is set (PlanningInterrupted).
json read_study_document(const std::string& path, std::string& rows_where, const std::atomic<bool>* cancel) {
  json doc = read_input_file(path, cancel);
  const std::string& W = path;
  if (!doc.is_object()) reject(W, doc, "a study file must be a JSON object");
  if (doc.contains("mode") || doc.contains("bounds") || doc.contains("optimizer") || doc.contains("pareto"))
    reject(W + ": " + std::string(doc.contains("mode") ? "mode" : doc.contains("bounds") ? "bounds" : doc.contains("optimizer") ? "optimizer" : "pareto"),
           doc.value("mode", json("optimize file")),
           "this is an optimize file (mode/bounds/optimizer/pareto): run it with `sadfor optimize " + path + " --out DIR`");
  for (const auto& [k, v] : doc.items())
    if (!kTopKeys.count(k)) reject(W + ": " + k, v, "unknown key");
  if (doc.contains("rows_from")) {
    const json& from = doc.at("rows_from");
    if (!from.is_string()) reject(W + ": rows_from", from, "must be a file name relative to the study file");
    if (doc.contains("rows")) reject(W + ": rows_from", from, "give rows or rows_from, not both");
    const std::string rows_path = (std::filesystem::path(path).parent_path() / from.get<std::string>()).string();
    const json rows_doc = read_input_file(rows_path, cancel);
    if (!rows_doc.is_object() || !rows_doc.contains("rows"))
      throw InputError(rows_path + ": rows: value missing: required (an array of design rows)");
    doc["rows"] = rows_doc.at("rows");
    rows_where = rows_path + ":";
  }
  return doc;
}

/// The name, title and layout.
void read_study_head(StudyPlan& plan, const json& doc, const std::string& W) {
  const DocumentHead head = document_head(doc, W);
  // The name becomes file names in --out (NAME.md, NAME.csv, ...): one plain component, and not
  // the name of the study's own log or resolved input.
  plan.name = head.name;
  if (plan.name == "evaluations" || plan.name == "study.resolved")
    reject(W + ": name", doc.at("name"), "must not be evaluations or study.resolved: NAME.csv and NAME.json would overwrite the study's own files");
  plan.title = head.title;
  plan.layout = "list";
  if (doc.contains("layout")) {
    const json& l = doc.at("layout");
    if (!l.is_string() || (l != "list" && l != "designs" && l != "variants" && l != "cases"))
      reject(W + ": layout", l, "must be \"list\", \"designs\", \"variants\" or \"cases\"");
    plan.layout = l.get<std::string>();
  }
}

StudyRequirement parse_requirement(const json& rq, const std::string& w) {
  only_keys(rq, w, {"min_calibers", "margin_m", "max_calibers", "max_force_N", "force"});
  StudyRequirement r;
  auto in_range = [&](const char* k, const NumberRange& range) -> std::optional<double> {
    if (!rq.contains(k)) return std::nullopt;
    return number_in(rq.at(k), w + "." + k, range);
  };
  r.min_calibers = in_range("min_calibers", {0, kMaxCalibers, true}).value_or(r.min_calibers);
  r.margin_m = in_range("margin_m", {0, kMaxDistanceM}).value_or(r.margin_m);
  r.max_calibers = in_range("max_calibers", {0, kMaxCalibers, true});
  r.max_force_N = in_range("max_force_N", {0, kMaxForceN, true});
  if (r.max_calibers && !(*r.max_calibers > r.min_calibers))
    reject(w + ".max_calibers", rq.at("max_calibers"), "must be greater than min_calibers");
  if (rq.contains("force")) {
    const json& fm = rq.at("force");
    if (!fm.is_string() || (fm != "Pn" && fm != "F12" && fm != "F23" && fm != "largest"))
      reject(w + ".force", fm, "must be \"Pn\", \"F12\", \"F23\" or \"largest\"");
    r.force = fm.get<std::string>();
  }
  return r;
}

/// The design rows (each without its "no" and "label") and their numbers.
struct StudyRows {
  std::vector<json> parts;
  std::vector<int> no;
};

StudyRows parse_rows(const json& r, const std::string& rows_where) {
  StudyRows rows;
  std::set<int> row_numbers;
  if (!r.is_array() || r.empty()) reject(rows_where + " rows", r, "must be a non-empty array of design rows");
  for (std::size_t i = 0; i < r.size(); ++i) {
    const std::string w = rows_where + " rows[" + std::to_string(i) + "]";
    if (!r[i].is_object()) reject(w, r[i], "must be an object");
    json part = json::object();
    for (const auto& [k, v] : r[i].items()) {
      if (k == "no") {
        integer_in(v, w + ".no", 1, 1000000);
      } else if (k != "label") {
        part[k] = v;
      }
    }
    json probe = json::object();
    merge_sections(probe, part, w, {"design", "model", "train", "materials"});
    rows.parts.push_back(part);
    rows.no.push_back(r[i].contains("no") ? r[i].at("no").get<int>() : static_cast<int>(i + 1));
    if (!row_numbers.insert(rows.no.back()).second)
      reject(w + ".no", rows.no.back(), "row number used twice (a row without \"no\" is numbered by its position)");
  }
  return rows;
}

/// The sampling method, samples and seed, checked against the variables that are sampled.
void read_sampling(StudyPlan& plan, const json& doc, const std::string& W, const std::vector<std::size_t>& sampled_vars) {
  if (doc.contains("sampling")) {
    const json& s = doc.at("sampling");
    const std::string w = W + ": sampling";
    if (!s.is_object()) reject(w, s, "must be an object {method, samples, seed}");
    only_keys(s, w, {"method", "samples", "seed"});
    const json& m = required(s, "method", w);
    if (!m.is_string() || (m != "grid" && m != "lhs" && m != "sobol")) reject(w + ".method", m, "must be \"grid\", \"lhs\" or \"sobol\"");
    plan.sampling = m.get<std::string>();
    if (s.contains("samples")) plan.samples = static_cast<std::size_t>(integer_in(s.at("samples"), w + ".samples", 1, 1000000));
    if (s.contains("seed")) plan.seed = seed_value(s.at("seed"), w + ".seed");
  }
  if (plan.sampling == "grid" && doc.contains("sampling") && (plan.samples > 0 || doc.at("sampling").contains("seed")))
    reject(W + ": sampling", doc.at("sampling"), "samples and seed belong to lhs and sobol; a grid has neither");
  if (plan.sampling == "grid" && !sampled_vars.empty())
    reject(W + ": variables[" + std::to_string(sampled_vars.front()) + "]", doc.at("variables")[sampled_vars.front()],
         "a variable without values or count needs sampling.method \"lhs\" or \"sobol\"");
  if (plan.sampling != "grid") {
    if (sampled_vars.empty()) reject(W + ": sampling.method", plan.sampling, "needs at least one variable given by min and max only");
    if (plan.samples == 0) reject(W + ": sampling.samples", nullptr, "required for lhs and sobol");
  }
}

/// What the design expansion iterates over: the variables by kind, the rows and the unit samples.
struct StudyExpansion {
  std::vector<std::size_t> grid_vars, sampled_vars;
  StudyRows rows;
  std::vector<std::vector<std::size_t>> grid;
  std::vector<std::vector<double>> unit;
  const std::atomic<bool>* cancel = nullptr;  ///< the interrupt flag, polled once a design
};

/// The study's evaluation count, checked before anything is allocated, and the grid's index tuples.
std::size_t planned_evaluations(const StudyPlan& plan, StudyExpansion& x, std::size_t max_evaluations, const std::string& W) {
  // Design expansion: grid (first variable slowest) x rows x samples.
  std::vector<std::size_t> levels;
  const std::size_t n_rows = x.rows.parts.empty() ? 1 : x.rows.parts.size();
  const std::size_t n_samples_planned = plan.sampling == "grid" ? 1 : plan.samples;
  // Counted in double, which cannot overflow and is exact up to 2^53, far beyond the bound.
  double evaluations = static_cast<double>(plan.cases.size()) * static_cast<double>(n_rows) * static_cast<double>(n_samples_planned);
  for (std::size_t k : x.grid_vars) {
    levels.push_back(plan.variables[k].values.size());
    evaluations *= static_cast<double>(levels.back());
  }
  check_work_bound(W + ": variables", formatted("%.0f evaluations", evaluations), "study", evaluations, "grid levels x rows x samples x cases",
                   max_evaluations);
  // No listed or gridded variable: a single grid point (the rows or samples alone span the designs).
  x.grid = levels.empty() ? std::vector<std::vector<std::size_t>>{{}} : opt::grid_indices(levels);
  return static_cast<std::size_t>(evaluations);
}

/// One design (grid point g, row r, sample s) and its evaluations, one per case.
void add_design(StudyPlan& plan, const json& base, const StudyExpansion& x, const std::vector<std::size_t>& g, std::size_t r,
                std::size_t s, const std::string& W, Progress& planning) {
  // A design takes about 0.1 ms per case to resolve: the interrupt is seen within milliseconds.
  if (x.cancel != nullptr && x.cancel->load(std::memory_order_relaxed)) throw PlanningInterrupted();
  const bool have_rows = !x.rows.parts.empty();
  const std::size_t d = plan.designs++;
  json design_doc = base;
  if (have_rows) merge_sections(design_doc, x.rows.parts[r], W + ": rows[" + std::to_string(r) + "]", {"design", "model", "train", "materials"});
  json values = json::object();
  for (std::size_t j = 0; j < x.grid_vars.size(); ++j) {
    const StudyVariable& v = plan.variables[x.grid_vars[j]];
    values[v.key] = v.values[g[j]];
  }
  for (std::size_t j = 0; j < x.sampled_vars.size(); ++j) {
    const StudyVariable& v = plan.variables[x.sampled_vars[j]];
    values[v.key] = opt::scale(x.unit[s][j], v.min, v.max);
  }
  for (const auto& [k, val] : values.items()) set_key_path(design_doc, k, val, W + ": variables (" + k + ")");
  plan.design_row.push_back(have_rows ? x.rows.no[r] : 0);
  plan.design_values.push_back(values);
  for (std::size_t c = 0; c < plan.cases.size(); ++c) {
    json run = design_doc;
    merge_sections(run, json{{"launch", plan.cases[c].launch}}, W + ": cases[" + std::to_string(c) + "]", kSections);
    if (!plan.cases[c].impact_law.empty()) run["model"]["impact_law"] = plan.cases[c].impact_law;
    StudyEvaluation e;
    e.design = d;
    e.case_index = c;
    try {
      e.input = checked_input(run);
    } catch (const InputError& err) {
      std::string what = W + ": design " + std::to_string(d);
      if (have_rows) what += " (rows[" + std::to_string(r) + "])";
      if (!values.empty()) what += " " + values.dump();
      throw InputError(what + ", case \"" + plan.cases[c].name + "\": " + err.what());
    }
    e.key = opt::evaluation_key(input_to_json(e.input).dump());
    plan.evaluations.push_back(std::move(e));
    planning.tick();
  }
}

/// Every design and evaluation of the plan: grid (first variable slowest) x rows x samples.
void expand_designs(StudyPlan& plan, const json& base, StudyExpansion& x, bool progress, std::size_t evaluations) {
  const std::string& W = plan.file;
  const std::size_t n_rows = x.rows.parts.empty() ? 1 : x.rows.parts.size();
  if (plan.sampling == "lhs") x.unit = opt::latin_hypercube(plan.samples, x.sampled_vars.size(), plan.seed);
  if (plan.sampling == "sobol") x.unit = opt::sobol(plan.samples, x.sampled_vars.size(), 0, plan.seed);
  const std::size_t n_samples = x.unit.empty() ? 1 : x.unit.size();
  // Each evaluation's input is resolved and validated here, which takes a while for a large study.
  Progress planning("planning study " + plan.name + " (evaluations checked)", evaluations, progress && evaluations >= 10000);
  for (const auto& g : x.grid)
    for (std::size_t r = 0; r < n_rows; ++r)
      for (std::size_t s = 0; s < n_samples; ++s) add_design(plan, base, x, g, r, s, W, planning);
  planning.finish();
}

}  // namespace

StudyPlan load_study_plan(const std::string& path, bool progress, std::size_t max_evaluations, const std::atomic<bool>* cancel) {
  StudyPlan plan;
  plan.file = path;
  const std::string& W = path;
  std::string rows_where = path + ":";
  json doc = read_study_document(path, rows_where, cancel);
  read_study_head(plan, doc, W);
  if (doc.contains("requirement")) plan.requirement = parse_requirement(doc.at("requirement"), W + ": requirement");

  json base = default_input_json();
  if (doc.contains("base")) merge_sections(base, doc.at("base"), W + ": base", {"design", "model", "train", "materials"});

  StudyExpansion x;
  if (doc.contains("rows")) x.rows = parse_rows(doc.at("rows"), rows_where);
  plan.variables = doc.contains("variables") ? parse_variables(doc.at("variables"), W + ": variables") : std::vector<StudyVariable>{};
  for (std::size_t k = 0; k < plan.variables.size(); ++k) (plan.variables[k].sampled ? x.sampled_vars : x.grid_vars).push_back(k);
  read_sampling(plan, doc, W, x.sampled_vars);
  plan.cases = parse_cases(required(doc, "cases", W + ":"), W + ": cases");
  if (doc.contains("impact_laws")) plan.cases = cases_under_laws(plan.cases, doc, plan.variables, W);
  // Counted before the values are compared or any design is resolved: a huge study is refused by
  // its size at once.
  const std::size_t evaluations = planned_evaluations(plan, x, max_evaluations, W);
  if (cancel != nullptr && cancel->load()) throw PlanningInterrupted();
  for (std::size_t k = 0; k < plan.variables.size(); ++k)
    if (doc.at("variables")[k].contains("values"))
      distinct_values(doc.at("variables")[k].at("values"), W + ": variables[" + std::to_string(k) + "].values", cancel);
  x.cancel = cancel;
  expand_designs(plan, base, x, progress, evaluations);

  if (doc.contains("paper") && plan.layout != "variants") reject(W + ": paper", doc.at("paper"), "paper values need layout \"variants\"");
  if (plan.requirement)
    for (const StudyEvaluation& e : plan.evaluations)
      if (!(e.input.launch.caliber_mm > 0))
        reject(W + ": requirement", plan.doc.is_null() ? doc.at("requirement") : plan.doc.at("requirement"),
               "needs launch.caliber_mm in every case (the calibre the requirement counts in)");
  plan.doc = std::move(doc);
  check_study_outputs(plan);  // layout and figure declarations (study_outputs.cpp)
  return plan;
}

namespace {

// The distributed evaluation of a study: rank 0 reads the log and tells every rank which results
// it holds, the ranks share the rest, and each result travels as its log record's summary, which
// restores it bit for bit (the same guarantee --resume rests on), so the outputs equal those of a
// single process.
void evaluate_distributed(const StudyPlan& plan, const std::string& out_dir, const LoggedRunOptions& opt,
                          const cluster::Session& session, StudyRun& run) {
  const std::size_t n = plan.evaluations.size();
  std::optional<opt::EvaluationLog> log;
  std::vector<std::string> reused(n);
  std::vector<bool> found(n, false);
  std::string status;  // rank 0's failure to open the log, shared so that every rank stops alike
  if (session.root()) {
    try {
      make_output_directories(out_dir);
      const LogLocation log_at(path_in(out_dir, "evaluations.log"), true);
      log.emplace(log_at.dir_fd(), log_at.name(), log_at.path(), opt.resume, log_base_document());
      for (std::size_t i = 0; i < n; ++i) {
        const std::optional<SimulationResult> r = log->size() > 0 ? log->find(input_to_json(plan.evaluations[i].input).dump()) : std::nullopt;
        if (r) {
          reused[i] = opt::summary_to_json(*r).dump();
          found[i] = true;
        }
      }
      // Every lookup is made here, on rank 0: the audit draws from exactly the records reused.
      const LogAudit audit = audit_log(*log, opt);
      run.audit = audit.line;
      run.audit_interrupted = audit.interrupted;
      status = "R" + cluster::pack_results(reused, found);
    } catch (const std::exception& e) {
      status = std::string("E") + e.what();
    }
  }
  session.broadcast(status);
  if (status.empty() || status[0] != 'R') throw opt::LogError(status.empty() ? "no log status" : status.substr(1));
  cluster::unpack_results(status.substr(1), reused, found);
  std::vector<std::size_t> todo;
  for (std::size_t i = 0; i < n; ++i) {
    if (found[i]) {
      run.results[i] = opt::summary_from_json(nlohmann::json::parse(reused[i]));
      run.done[i] = 1;
      ++run.reused;
    } else {
      todo.push_back(i);
    }
  }
  cluster::MapOptions mo;
  mo.evaluator.threads = opt.threads;
  mo.evaluator.cancel = opt.cancel;
  run.threads = opt::resolved_threads(mo.evaluator) * session.size();
  Progress progress("study " + plan.name, todo.size(), opt.progress && session.root());
  // Each rank builds the log records of its own evaluations; rank 0 only writes them (one write(2)
  // each), so its serial work per evaluation stays a few microseconds however many ranks there are.
  mo.results_on_every_rank = false;
  const cluster::MapResult m = cluster::distributed_map(
      session, todo.size(),
      [&](std::size_t j) {
        const SimulationInput& in = plan.evaluations[todo[j]].input;
        return opt::EvaluationLog::record_line(input_to_json(in).dump(), simulate(in));
      },
      mo,
      [&](std::size_t, const std::string& line) {
        log->append_line(line);
        progress.tick();
      });
  progress.finish();
  run.ran = m.ran;
  if (!session.root()) return;
  opt::EvaluatorOptions decode;
  decode.threads = opt.threads;
  opt::for_each_index(todo.size(), decode, [&](std::size_t j) {
    if (!m.present[j]) return;
    run.results[todo[j]] = opt::EvaluationLog::result_of_line(m.results[j]);
    run.done[todo[j]] = 1;
  });
}

}  // namespace

StudyRun evaluate_study(const StudyPlan& plan, const std::string& out_dir, const LoggedRunOptions& opt) {
  StudyRun run;
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t n = plan.evaluations.size();
  run.results.assign(n, SimulationResult{});
  run.done.assign(n, 0);
  if (opt.session != nullptr && opt.session->distributed()) {
    evaluate_distributed(plan, out_dir, opt, *opt.session, run);
  } else {
    make_output_directories(out_dir);
    const LogLocation log_at(path_in(out_dir, "evaluations.log"), true);
    opt::EvaluationLog log(log_at.dir_fd(), log_at.name(), log_at.path(), opt.resume, log_base_document());
    std::vector<std::size_t> todo;
    for (std::size_t i = 0; i < n; ++i) {
      std::optional<SimulationResult> found = log.size() > 0 ? log.find(input_to_json(plan.evaluations[i].input).dump()) : std::nullopt;
      if (found) {
        run.results[i] = std::move(*found);
        run.done[i] = 1;
        ++run.reused;
      } else {
        todo.push_back(i);
      }
    }
    // The study's lookups are all made: the audit draws from exactly the records reused.
    const LogAudit audit = audit_log(log, opt);
    run.audit = audit.line;
    run.audit_interrupted = audit.interrupted;
    opt::EvaluatorOptions eo;
    eo.threads = opt.threads;
    eo.cancel = opt.cancel;
    run.threads = opt::resolved_threads(eo);
    Progress progress("study " + plan.name, todo.size(), opt.progress);
    // The interrupt also abandons the runs in flight (RunOptions::cancel): a cancelled run throws
    // before it has a result, so it is neither logged nor stored, and runs again on --resume.
    RunOptions ro;
    ro.cancel = opt.cancel;
    try {
      run.ran = opt::for_each_index(todo.size(), eo, [&](std::size_t j) {
        const std::size_t i = todo[j];
        SimulationResult r = simulate(plan.evaluations[i].input, ro);
        log.append(input_to_json(plan.evaluations[i].input).dump(), r);
        run.results[i] = std::move(r);
        run.done[i] = 1;
        progress.tick();
      });
    } catch (const SimulationCancelled&) {
      // Every task has ended here (the pool rethrows after them): count what was stored.
      run.ran = static_cast<std::size_t>(std::count_if(todo.begin(), todo.end(), [&](std::size_t i) { return run.done[i] != 0; }));
    }
    progress.finish();
  }
  run.interrupted = run.reused + run.ran < n || run.audit_interrupted;
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return run;
}

}  // namespace sadfor::app

namespace sadfor::app {

namespace {

const std::set<std::string> kStandardColumns = {"design.variant", "design.b_mm", "design.L_prime_mm", "design.lambda_deg",
                                                "design.alpha_en_deg", "design.alpha_ex_deg", "design.c_mm",
                                                "model.restitution", "model.mu", "model.mu1"};

}  // namespace

double StudyRequirement::peak_force_N(const SimulationResult& r) const {
  if (force == "F12") return r.max_F12_N;
  if (force == "F23") return r.max_F23_N;
  if (force == "largest") return std::max({r.max_F12_N, r.max_F23_N, r.max_Pn_N});
  return r.max_Pn_N;
}

std::string StudyRequirement::failure(const SimulationResult& r, double caliber_mm) const {
  const double d = caliber_mm * 1e-3;
  uq::ArmingWindow window{min_calibers * d + margin_m, std::nullopt};
  if (max_calibers) window.max_m = *max_calibers * d;
  const uq::FailureMode mode = uq::failure_mode(r.status, r.safety_distance_m, window);
  const std::string status = to_string(r.status);
  switch (mode) {
    case uq::FailureMode::Early: return r.status == RunStatus::Armed ? "early: below min_calibers" : "early: " + status;
    case uq::FailureMode::Late: return "late: beyond max_calibers";
    case uq::FailureMode::Dud:
    case uq::FailureMode::Invalid: return std::string(uq::to_string(mode)) + ": " + status;
    case uq::FailureMode::None: break;
  }
  if (max_force_N && peak_force_N(r) > *max_force_N) return "force over max_force_N";
  return "";
}

namespace {

/// The rows of evaluations.csv; line_done() is called after each line (the header included).
void evaluation_rows(const StudyPlan& plan, const std::vector<SimulationResult>& results, std::ostream& os,
                     const std::function<void()>& line_done) {
  std::vector<std::string> extra;
  for (const StudyVariable& v : plan.variables)
    if (!kStandardColumns.count(v.key)) extra.push_back(v.key);
  os << "index,design,row,variant,b_mm,L_prime_mm,lambda_deg,alpha_en_deg,alpha_ex_deg,c_mm,restitution,mu,mu1";
  for (const std::string& k : extra) os << "," << k;
  os << ",case,spin_rpm,muzzle_velocity_mps,caliber_mm,status,arming_time_s,revolutions_to_arm,safety_distance_m,"
        "safety_distance_calibers,cycles,impacts,tooth_skips,end_face_impacts,max_penetration_mm,max_F12_N,max_F23_N,max_Pn_N,key,message";
  if (plan.requirement) os << ",pass,failed_rule";
  os << "\n";
  line_done();
  for (std::size_t i = 0; i < plan.evaluations.size(); ++i) {
    const StudyEvaluation& e = plan.evaluations[i];
    const SimulationInput& in = e.input;
    const SimulationResult& r = results.at(i);
    const ResolvedPallet p = resolved_pallet(in);
    os << i << "," << e.design << "," << plan.design_row[e.design] << "," << in.design.variant << "," << num(in.design.b_mm)
       << "," << num(in.design.L_prime_mm) << "," << num(in.design.lambda_deg) << "," << num(p.alpha_en_deg) << ","
       << num(p.alpha_ex_deg) << "," << num(p.c_mm) << "," << num(in.model.restitution) << ","
       << num(in.model.mu) << "," << num(in.model.mu1);
    for (const std::string& k : extra) {
      const nlohmann::json& v = plan.design_values[e.design].at(k);
      os << "," << (v.is_number() ? num(v.get<double>()) : v.is_string() ? csv_field(v.get<std::string>()) : csv_field(v.dump()));
    }
    os << "," << csv_field(plan.cases[e.case_index].name) << "," << num(in.launch.spin_rpm) << ","
       << num(in.launch.muzzle_velocity_mps) << "," << num(in.launch.caliber_mm) << "," << to_string(r.status) << ","
       << num(r.arming_time_s) << "," << num(r.revolutions_to_arm) << "," << num(r.safety_distance_m) << ","
       << num(r.safety_distance_calibers) << "," << r.cycles << "," << r.impacts << "," << r.tooth_skips << ","
       << r.end_face_impacts << "," << num(r.max_penetration_mm) << "," << num(r.max_F12_N) << "," << num(r.max_F23_N) << "," << num(r.max_Pn_N) << "," << e.key << ","
       << csv_field(r.message);
    if (plan.requirement) {
      const std::string why = plan.requirement->failure(r, in.launch.caliber_mm);
      os << "," << (why.empty() ? "pass" : "fail") << "," << why;
    }
    os << "\n";
    line_done();
  }
}

}  // namespace

std::string evaluations_csv(const StudyPlan& plan, const std::vector<SimulationResult>& results) {
  std::ostringstream os;
  evaluation_rows(plan, results, os, [] {});
  return os.str();
}

void write_evaluations_csv(const StudyPlan& plan, const std::vector<SimulationResult>& results, const std::string& path) {
  StreamedFile file(path);
  evaluation_rows(plan, results, file.out(), [&file] { file.line_done(); });
  file.commit();
}

namespace {

/// study.resolved.json, evaluations.csv and the layout's outputs of a finished run; returns the
/// summary lines.
std::string write_study_run(const StudyPlan& plan, const StudyRun& run, const std::string& out_dir, int threads) {
  const std::vector<SimulationResult>& results = run.results;
  nlohmann::json resolved = {{"study", plan.doc},
                             {"file", escaped_text(plan.file)},
                             {"sadfor", version_json()},
                             {"sampling", {{"method", plan.sampling}, {"samples", plan.samples}, {"seed", plan.seed}}},
                             {"designs", plan.designs},
                             {"evaluations", plan.evaluations.size()},
                             {"base_input", input_to_json(plan.evaluations.front().input)}};
  write_file_atomically(path_in(out_dir, "study.resolved.json"), resolved.dump(2) + "\n");
  write_evaluations_csv(plan, results, path_in(out_dir, "evaluations.csv"));
  std::vector<std::string> written = write_study_outputs(plan, results, out_dir);
  // Evaluations by status: only "armed" is a regular arming, every other count is a failure mode.
  std::string by_status;
  for (RunStatus st : kAllRunStatuses) {
    std::size_t n = 0;
    for (const SimulationResult& r : results) n += r.status == st;
    if (n > 0 || st == RunStatus::Armed) by_status += (by_status.empty() ? "" : ", ") + std::to_string(n) + " " + to_string(st);
  }
  std::string summary =
      formatted("study %s: %zu evaluations (%zu designs x %zu cases), %s; %zu run, %zu reused from the log; %.2f s on %d thread(s)\n",
                plan.name.c_str(), plan.evaluations.size(), plan.designs, plan.cases.size(), by_status.c_str(), run.ran, run.reused,
                run.seconds, threads);
  summary += run.audit;
  summary += "wrote " + path_in(out_dir, "evaluations.csv");
  for (const std::string& w : written) summary += ", " + w;
  return summary + "\n";
}

}  // namespace

CommandResult run_study_command(const std::string& file, const std::string& out_dir, const LoggedRunOptions& opt) {
  const bool writer = opt.session == nullptr || opt.session->root();
  StudyPlan plan;
  StudyRun run;
  LoggedCommand command;
  command.name = "study";
  command.parse = [&] { plan = load_study_plan(file, opt.progress && writer, kMaxStudyEvaluations, opt.cancel); };
  command.plan_fingerprint = [&] {
    // The resolved study document and every evaluation's key (its resolved input) fix the work.
    std::uint64_t h = cluster::fingerprint(plan.doc.dump());
    for (const StudyEvaluation& e : plan.evaluations) h = cluster::fingerprint(e.key, cluster::fingerprint("\n", h));
    return h;
  };
  command.outputs = [&] {
    std::vector<std::string> files = {"evaluations.csv", "evaluations.log", "study.resolved.json"};
    for (const std::string& f : study_output_names(plan)) files.push_back(f);
    return OutputClaim{"study", plan.name, files, ""};
  };
  command.evaluate = [&](int) {
    run = evaluate_study(plan, out_dir, opt);
    if (!run.interrupted) return CommandResult{};
    return CommandResult{CommandStatus::Interrupted, "",
                         "sadfor: interrupted: " + std::to_string(run.reused + run.ran) + " of " + std::to_string(plan.evaluations.size()) +
                             " evaluations are kept in " + path_in(out_dir, "evaluations.log") + "; rerun with --resume to finish\n"};
  };
  command.report = [&](int threads, CommandResult& result) {
    result.summary = write_study_run(plan, run, out_dir, threads);
    result.notice += missing_gnuplot_notice();
  };
  return run_logged(command, file, out_dir, opt);
}

}  // namespace sadfor::app
