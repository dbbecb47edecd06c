#include "app/optimize.h"

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <thread>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <set>
#include <sstream>

#include "app/config_json.h"
#include "app/doc_rules.h"
#include "app/output.h"
#include "app/pareto_report.h"
#include "app/plausibility.h"
#include "app/progress.h"
#include "app/safe_output.h"
#include "app/study.h"
#include "app/study_outputs.h"
#include "app/text_format.h"
#include "optimizer/evaluator.h"

namespace sadfor::app {

namespace {

using nlohmann::json;

json outcome_cases(const opt::RobustPalletProblem& p, const opt::RobustOutcome& o) {
  json cases = json::array();
  for (std::size_t k = 0; k < o.scenarios.size(); ++k) {
    const opt::Scenario& sc = p.spec().scenarios[k];
    const opt::ScenarioOutcome& so = o.scenarios[k];
    cases.push_back({{"name", sc.name},
                     {"launch", {{"spin_rpm", sc.launch.spin_rpm}, {"muzzle_velocity_mps", sc.launch.muzzle_velocity_mps},
                                 {"caliber_mm", sc.launch.caliber_mm}}},
                     {"restitution", sc.restitution},
                     {"status", so.valid ? to_string(so.status) : "invalid"},
                     {"message", so.message},
                     {"arming_time_s", so.arming_time_s},
                     {"revolutions_to_arm", so.revolutions_to_arm},
                     {"safety_distance_m", so.safety_distance_m},
                     {"safety_distance_calibers", so.safety_distance_m / (sc.launch.caliber_mm * 1e-3)},
                     {"peak_force_N", so.peak_force_N},
                     {"max_force_N", {{"F12", so.max_F12_N}, {"F23", so.max_F23_N}, {"Pn", so.max_Pn_N}}},
                     {"tooth_skips", so.tooth_skips},
                     {"max_penetration_mm", so.max_penetration_mm}});
  }
  return cases;
}

json design_object(const opt::RobustPalletProblem& p, const std::vector<double>& x) {
  return input_to_json(p.input_for(x, 0)).at("design");
}

}  // namespace

OptimizeFile load_optimize_file(const std::string& path) {
  OptimizeFile f;
  f.file = path;
  f.doc = read_input_file(path);
  const json& d = f.doc;
  const std::string W = path + ":";
  only_keys(d, path, {"name", "title", "note", "mode", "base", "variants", "caliber_mm", "cases", "restitution", "bounds",
                      "requirement", "optimizer", "pareto"});
  const json& name = required(d, "name", W);
  if (!name.is_string() || name.get<std::string>().empty()) reject(W + " name", name, "must be a non-empty string");
  f.name = name.get<std::string>();
  for (const char* k : {"title", "note", "mode"})
    if (d.contains(k) && !d.at(k).is_string()) reject(W + " " + k, d.at(k), "must be a string");
  f.title = d.value("title", f.name);
  f.mode = d.value("mode", std::string("optimize"));
  if (f.mode != "optimize" && f.mode != "pareto") reject(W + " mode", d.at("mode"), "must be \"optimize\" or \"pareto\"");

  json base = default_input_json();
  if (d.contains("base")) {
    only_keys(d.at("base"), W + " base", {"design", "model", "train", "materials"});
    for (const auto& [k, v] : d.at("base").items()) {
      if (!v.is_object()) reject(W + " base." + k, v, "must be an object");
      overlay(base[k], v);
    }
  }
  const double caliber = finite_number(required(d, "caliber_mm", W), W + " caliber_mm");
  if (!(caliber > 0)) reject(W + " caliber_mm", d.at("caliber_mm"), "must be > 0");

  const json& variants = required(d, "variants", W);
  if (!variants.is_array() || variants.empty()) reject(W + " variants", variants, "must be a non-empty array such as [\"V2\"]");
  for (const json& v : variants) {
    if (!v.is_string()) reject(W + " variants", v, "must be variant names");
    f.variants.push_back(v.get<std::string>());
  }
  const json& er = required(d, "restitution", W);
  if (!er.is_array() || er.empty()) reject(W + " restitution", er, "must be a non-empty array of e_r values, e.g. [0, 0.3]");
  const json& cases = required(d, "cases", W);
  if (!cases.is_array() || cases.empty()) reject(W + " cases", cases, "must be a non-empty array of {name, launch}");

  opt::RobustSpec proto;
  proto.caliber_mm = caliber;
  for (std::size_t c = 0; c < cases.size(); ++c) {
    const std::string w = W + " cases[" + std::to_string(c) + "]";
    only_keys(cases[c], w, {"name", "launch"});
    const json& cn = required(cases[c], "name", w);
    if (!cn.is_string()) reject(w + ".name", cn, "must be a string");
    json launch = required(cases[c], "launch", w);
    if (!launch.is_object()) reject(w + ".launch", launch, "must be an object");
    if (launch.contains("caliber_mm") && launch.at("caliber_mm") != d.at("caliber_mm"))
      reject(w + ".launch.caliber_mm", launch.at("caliber_mm"), "must equal the file's caliber_mm (one calibre per optimization)");
    launch["caliber_mm"] = caliber;
    json probe = base;
    overlay(probe["launch"], launch);
    SimulationInput in;
    try {
      in = checked_input(probe);
    } catch (const InputError& e) {
      throw InputError(w + ": " + e.what());
    }
    for (std::size_t k = 0; k < er.size(); ++k) {
      const double e = finite_number(er[k], W + " restitution[" + std::to_string(k) + "]");
      if (!(e >= 0 && e <= 1)) reject(W + " restitution[" + std::to_string(k) + "]", er[k], "must be in [0, 1]");
      proto.scenarios.push_back({cn.get<std::string>(), in.launch, e});
    }
  }

  if (d.contains("bounds")) {
    const json& b = d.at("bounds");
    only_keys(b, W + " bounds", {"b_mm", "lambda_deg", "L_prime_mm"});
    const char* keys[3] = {"b_mm", "lambda_deg", "L_prime_mm"};
    for (int i = 0; i < 3; ++i) {
      if (!b.contains(keys[i])) continue;
      const json& r = b.at(keys[i]);
      const std::string w = W + " bounds." + keys[i];
      if (!r.is_array() || r.size() != 2) reject(w, r, "must be [min, max]");
      proto.lower[i] = finite_number(r[0], w + "[0]");
      proto.upper[i] = finite_number(r[1], w + "[1]");
      if (!(proto.upper[i] > proto.lower[i])) reject(w, r, "max must be greater than min");
      // The box must lie inside the inputs' own ranges: NLopt is handed only a box every point of
      // which is a plausible design (a huge box makes COBYLA loop without end).
      double lo = 60, hi = 130;  // design.lambda_deg, an open interval in sadfor::validate
      bool open = true;
      for (const PlausibleRange& pr : plausible_ranges())
        if (std::string(pr.key) == std::string("design.") + keys[i]) lo = pr.min, hi = pr.max, open = false;
      for (int k = 0; k < 2; ++k) {
        const double v = k == 0 ? proto.lower[i] : proto.upper[i];
        if (open ? !(v > lo && v < hi) : !(v >= lo && v <= hi))
          reject(w + "[" + std::to_string(k) + "]", r[k],
                 std::string("must be in ") + (open ? "(" : "[") + num(lo) + ", " + num(hi) + (open ? ")" : "]") + ", the range of design." + keys[i]);
      }
    }
  }
  const json& req = required(d, "requirement", W);
  only_keys(req, W + " requirement", {"min_calibers", "margin_m", "target_distance_m", "max_force_N", "force"});
  if (req.contains("force")) {
    const json& fm = req.at("force");
    if (!fm.is_string() || !opt::parse_force_measure(fm.get<std::string>(), proto.force_measure))
      reject(W + " requirement.force", fm, "must be \"Pn\", \"F12\", \"F23\" or \"largest\"");
  }
  if (req.contains("min_calibers")) proto.min_calibers = finite_number(req.at("min_calibers"), W + " requirement.min_calibers");
  if (req.contains("margin_m")) proto.margin_m = finite_number(req.at("margin_m"), W + " requirement.margin_m");
  proto.target_distance_m = finite_number(required(req, "target_distance_m", W + " requirement"), W + " requirement.target_distance_m");
  proto.max_force_N = finite_number(required(req, "max_force_N", W + " requirement"), W + " requirement.max_force_N");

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
    f.specs.push_back(std::move(spec));
  }

  if (d.contains("optimizer")) {
    const json& o = d.at("optimizer");
    const std::string w = W + " optimizer";
    only_keys(o, w, {"algorithm", "local_algorithm", "starts", "max_evaluations", "max_seconds", "xtol_rel", "ftol_rel",
                     "constraint_tol", "initial_step_fraction", "seed"});
    opt::NloptSettings& s = f.settings.nlopt;
    if (o.contains("algorithm")) {
      if (!o.at("algorithm").is_string()) reject(w + ".algorithm", o.at("algorithm"), "must be a string");
      s.algorithm = o.at("algorithm").get<std::string>();
    }
    if (o.contains("local_algorithm")) {
      if (!o.at("local_algorithm").is_string()) reject(w + ".local_algorithm", o.at("local_algorithm"), "must be a string");
      s.local_algorithm = o.at("local_algorithm").get<std::string>();
    }
    auto integer = [&](const char* k, int lo, int hi) {
      const json& x = o.at(k);
      if (!x.is_number_integer() || x.get<long long>() < lo || x.get<long long>() > hi)
        reject(w + "." + k, x, "must be an integer from " + std::to_string(lo) + " to " + std::to_string(hi));
      return x.get<int>();
    };
    if (o.contains("starts")) f.settings.starts = integer("starts", 1, 1000);
    if (o.contains("max_evaluations")) s.max_evaluations = integer("max_evaluations", 1, 1000000);
    if (o.contains("max_seconds")) s.max_seconds = finite_number(o.at("max_seconds"), w + ".max_seconds");
    if (o.contains("xtol_rel")) s.xtol_rel = finite_number(o.at("xtol_rel"), w + ".xtol_rel");
    if (o.contains("ftol_rel")) s.ftol_rel = finite_number(o.at("ftol_rel"), w + ".ftol_rel");
    if (o.contains("constraint_tol")) s.constraint_tol = finite_number(o.at("constraint_tol"), w + ".constraint_tol");
    if (o.contains("initial_step_fraction")) s.initial_step_fraction = finite_number(o.at("initial_step_fraction"), w + ".initial_step_fraction");
    if (o.contains("seed")) {
      if (!o.at("seed").is_number_unsigned()) reject(w + ".seed", o.at("seed"), "must be a non-negative integer");
      f.settings.seed = o.at("seed").get<std::uint64_t>();
    }
  }
  try {
    opt::check_settings(f.settings.nlopt, 3);
  } catch (const std::invalid_argument& e) {
    throw InputError(W + " " + e.what());
  }

  if (f.mode == "pareto") {
    const json& p = required(d, "pareto", W);
    const std::string w = W + " pareto";
    only_keys(p, w, {"method", "samples", "seed"});
    if (p.contains("method")) {
      if (p.at("method") != "sobol" && p.at("method") != "lhs") reject(w + ".method", p.at("method"), "must be \"sobol\" or \"lhs\"");
      f.pareto_method = p.at("method").get<std::string>();
    }
    const json& n = required(p, "samples", w);
    if (!n.is_number_integer() || n.get<long long>() < 1 || n.get<long long>() > 100000) reject(w + ".samples", n, "must be an integer from 1 to 100000");
    f.pareto_samples = n.get<std::size_t>();
    if (p.contains("seed")) {
      if (!p.at("seed").is_number_unsigned()) reject(w + ".seed", p.at("seed"), "must be a non-negative integer");
      f.pareto_seed = p.at("seed").get<std::uint64_t>();
    }
  } else if (d.contains("pareto")) {
    reject(W + " pareto", d.at("pareto"), "only with mode \"pareto\"");
  }
  return f;
}

namespace {

int run_optimization(const OptimizeFile& f, const std::string& out, const OptimizeOptions& oo) {
  std::vector<opt::RobustPalletProblem> problems;
  for (const opt::RobustSpec& s : f.specs) problems.emplace_back(s);
  const std::size_t per_start = static_cast<std::size_t>(f.settings.nlopt.max_evaluations);
  Progress progress("optimize " + f.name + " (evaluations, at most)", problems.size() * f.settings.starts * per_start, oo.progress);
  std::vector<opt::BoxProblem> boxes;
  for (const auto& p : problems) {
    boxes.push_back({[&p, &progress](const std::vector<double>& x) {
                       opt::Evaluation e = p.evaluate_for_optimizer(x);
                       progress.tick();
                       return e;
                     },
                     p.constraint_count(), p.bounds().first, p.bounds().second});
  }
  opt::MultistartSettings ms = f.settings;
  ms.threads = oo.threads;
  ms.cancel = oo.cancel;
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<opt::StartResult> runs = opt::multistart(boxes, ms);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  progress.finish();
  if (oo.cancel && oo.cancel->load()) {
    std::cerr << "sadfor: interrupted; an optimization is not resumable, nothing was written\n";
    return 130;
  }
  const std::size_t b = opt::best_start(runs);
  if (b == runs.size()) throw std::runtime_error("no optimization run produced a point");
  const opt::RobustPalletProblem& bp = problems[runs[b].problem];
  const std::vector<double>& x = runs[b].run.best_x;
  // Re-simulate the chosen design from scratch, so best.json reports fresh runs of the saved design.
  const opt::RobustOutcome best = bp.evaluate(x);

  std::ostringstream hist;
  hist << "variant,start,evaluation,b_mm,lambda_deg,L_prime_mm,objective,c_distance,c_force,c_not_armed,feasible\n";
  json nlopt_runs = json::array();
  std::size_t evaluations = 0;
  for (const opt::StartResult& r : runs) {
    evaluations += r.run.history.size();
    for (std::size_t k = 0; k < r.run.history.size(); ++k) {
      const auto& h = r.run.history[k];
      hist << f.variants[r.problem] << "," << r.start << "," << k << "," << num(h.x[0]) << "," << num(h.x[1]) << "," << num(h.x[2])
           << "," << num(h.eval.objective) << "," << num(h.eval.constraints[0]) << "," << num(h.eval.constraints[1]) << ","
           << num(h.eval.constraints[2]) << "," << (h.eval.violation() == 0 ? 1 : 0) << "\n";
    }
    nlopt_runs.push_back({{"variant", f.variants[r.problem]},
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
  const opt::RobustSpec& spec = bp.spec();
  const ResolvedPallet pallet = resolved_pallet(bp.input_for(x, 0));
  json result = {{"design", design_object(bp, x)},
                 {"pallet", {{"c_mm", pallet.c_mm}, {"alpha_en_deg", pallet.alpha_en_deg}, {"alpha_ex_deg", pallet.alpha_ex_deg}}},
                 {"cases", outcome_cases(bp, best)},
                 {"feasible", best.feasible()},
                 {"objective", best.objective},
                 {"constraints", {{"distance", best.constraints[0]}, {"force", best.constraints[1]}, {"not_armed", best.constraints[2]}}},
                 {"worst_case_distance_m", best.s_min_m},
                 {"largest_distance_m", best.s_max_m},
                 {"required_distance_m", spec.required_distance_m()},
                 {"target_distance_m", spec.target_distance_m},
                 {"peak_force_N", best.peak_force_N},
                 {"max_force_N", spec.max_force_N},
                 {"force_measure", opt::to_string(spec.force_measure)},
                 {"seed", f.settings.seed},
                 {"algorithm", f.settings.nlopt.algorithm},
                 {"local_algorithm", f.settings.nlopt.local_algorithm},
                 {"nlopt_runs", nlopt_runs},
                 {"evaluations", evaluations},
                 {"input", {{"file", f.file}, {"optimize", f.doc}, {"base_input", input_to_json(bp.input_for(x, 0))}}}};
  write_file_atomically(path_in(out, "history.csv"), hist.str());
  write_file_atomically(path_in(out, "best.json"), result.dump(2) + "\n");
  std::printf("optimize %s: best %s b = %.4f mm, lambda = %.3f deg, L' = %.4f mm: %s, worst-case s = %.2f m (required %.2f m, target %.2f m), "
              "peak %s %.3g N (limit %.3g N)\n",
              f.name.c_str(), f.variants[runs[b].problem].c_str(), x[0], x[1], x[2], best.feasible() ? "feasible" : "INFEASIBLE",
              best.s_min_m, spec.required_distance_m(), spec.target_distance_m, opt::to_string(spec.force_measure), best.peak_force_N,
              spec.max_force_N);
  for (const opt::StartResult& r : runs)
    std::printf("  %s start %zu: %s after %zu evaluations%s%s\n", f.variants[r.problem].c_str(), r.start, r.run.code_name.c_str(),
                r.run.history.size(), r.run.message.empty() ? "" : ": ", r.run.message.c_str());
  std::printf("  %zu evaluations in %.1f s on %d thread(s); wrote %s, %s\n", evaluations, seconds, opt::resolved_threads({oo.threads, nullptr}),
              path_in(out, "best.json").c_str(), path_in(out, "history.csv").c_str());
  return 0;
}

}  // namespace

int run_optimize_command(const std::string& file, const std::string& out_dir, const OptimizeOptions& opt) {
  const OptimizeFile f = load_optimize_file(file);
  std::optional<OutputDirectoryLock> lock;
  try {
    lock.emplace(out_dir);
  } catch (const OutputError& e) {
    throw InputError("--out: value " + json(out_dir).dump() + ": " + e.what());
  }
  const std::vector<std::string> files =
      f.mode == "pareto"
          ? std::vector<std::string>{"pareto.json", "pareto.csv", "pareto.md", "pareto_samples.dat", "pareto_front.dat",
                                     "pareto.png", "pareto.svg", "pareto.png.gp", "pareto.svg.gp", "pareto.png.gp.err",
                                     "pareto.svg.gp.err"}
          : std::vector<std::string>{"best.json", "history.csv"};
  claim_output_directory(out_dir, f.mode == "pareto" ? "Pareto study" : "optimization", f.name, files);
  // An NLopt run polls the interrupt only when it evaluates a point; should it be stuck inside the
  // algorithm, the first Ctrl-C still ends the command after a grace period (nothing is written
  // before the optimization ends, so there is nothing to leave half done).
  std::mutex m;
  std::condition_variable cv;
  bool done = false;
  std::thread watchdog([&] {
    std::unique_lock<std::mutex> lk(m);
    while (!done) {
      cv.wait_for(lk, std::chrono::milliseconds(100));
      if (done || !opt.cancel || !opt.cancel->load()) continue;
      if (cv.wait_for(lk, std::chrono::seconds(5), [&] { return done; })) break;
      std::fputs("sadfor: interrupted; the optimizer did not stop within 5 s, nothing was written\n", stderr);
      std::_Exit(130);
    }
  });
  int rc = 0;
  try {
    rc = f.mode == "pareto" ? run_pareto(f, out_dir, opt) : run_optimization(f, out_dir, opt);
  } catch (...) {
    {
      std::lock_guard<std::mutex> lk(m);
      done = true;
    }
    cv.notify_all();
    watchdog.join();
    throw;
  }
  {
    std::lock_guard<std::mutex> lk(m);
    done = true;
  }
  cv.notify_all();
  watchdog.join();
  return rc;
}

}  // namespace sadfor::app
