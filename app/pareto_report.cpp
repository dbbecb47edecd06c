#include "app/pareto_report.h"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "app/config_json.h"
#include "app/doc_rules.h"
#include "app/output.h"
#include "app/plot.h"
#include "app/progress.h"
#include "app/study_outputs.h"
#include "app/text_format.h"
#include "app/version.h"
#include "optimizer/evaluation_log.h"
#include "optimizer/evaluator.h"
#include "optimizer/pareto.h"
#include "optimizer/sampling.h"

namespace sadfor::app {

namespace {

using nlohmann::json;

struct Sample {
  std::size_t problem;
  std::vector<double> x;
  opt::RobustOutcome outcome;
};

}  // namespace

const std::vector<std::string>& pareto_objective_names() {
  static const std::vector<std::string> n{"safety_margin", "max_distance_m", "peak_force_N"};
  return n;
}

const std::vector<opt::Sense>& pareto_senses() {
  static const std::vector<opt::Sense> s{opt::Sense::Maximize, opt::Sense::Minimize, opt::Sense::Minimize};
  return s;
}

std::vector<double> pareto_objectives(const opt::RobustSpec& spec, const opt::RobustOutcome& o) {
  return {o.s_min_m / (spec.min_calibers * spec.caliber_mm * 1e-3), o.s_max_m, o.peak_force_N};
}

int run_pareto(const OptimizeFile& f, const std::string& out, const OptimizeOptions& oo) {
  std::vector<opt::RobustPalletProblem> problems;
  for (const opt::RobustSpec& s : f.specs) problems.emplace_back(s);
  opt::EvaluationLog log(path_in(out, "evaluations.log"), oo.resume);
  const std::size_t logged = log.size();
  const opt::RobustPalletProblem::SimulateFn sim = logged_simulate(log);
  const std::size_t dim = problems.front().dimension();
  const auto unit = f.pareto_method == "lhs" ? opt::latin_hypercube(f.pareto_samples, dim, f.pareto_seed)
                                             : opt::sobol(f.pareto_samples, dim, 0, f.pareto_seed);
  std::vector<Sample> samples;
  for (std::size_t p = 0; p < problems.size(); ++p) {
    const auto [lo, hi] = problems[p].bounds();
    for (const auto& u : unit) {
      std::vector<double> x(dim);
      for (std::size_t i = 0; i < dim; ++i) x[i] = opt::scale(u[i], lo[i], hi[i]);
      samples.push_back({p, x, {}});
    }
  }
  Progress progress("pareto " + f.name, samples.size(), oo.progress);
  opt::EvaluatorOptions eo{oo.threads, oo.cancel};
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t ran = opt::for_each_index(samples.size(), eo, [&](std::size_t i) {
    samples[i].outcome = problems[samples[i].problem].evaluate(samples[i].x, sim);
    progress.tick();
  });
  progress.finish();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (ran < samples.size()) {
    std::cerr << "sadfor: interrupted after " << ran << " of " << samples.size() << " designs; the finished simulations are in "
              << path_in(out, "evaluations.log") << ": rerun with --resume to continue\n";
    return 130;
  }

  const std::vector<opt::Sense>& senses = pareto_senses();
  const std::vector<std::string>& names = pareto_objective_names();
  // Candidates meet the whole requirement: every scenario arms inside the window [min, max] and
  // under the force limit (every constraint of the robust problem holds).
  std::vector<std::size_t> candidates;
  std::vector<std::vector<double>> objs;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const opt::RobustOutcome& o = samples[i].outcome;
    if (!o.feasible()) continue;
    candidates.push_back(i);
    objs.push_back(pareto_objectives(problems[samples[i].problem].spec(), o));
  }
  const std::vector<std::size_t> front = opt::sort_front(objs, opt::non_dominated(objs, senses));

  const opt::RobustPalletProblem& p0 = problems.front();
  const opt::RobustSpec& spec0 = p0.spec();
  const double d0 = spec0.caliber_mm * 1e-3;
  const std::string window = fixed(spec0.required_distance_m(), 2) + " m (" + num(spec0.min_calibers) + " calibres + " +
                             num(spec0.margin_m) + " m) to " +
                             (spec0.has_max_distance() ? fixed(spec0.allowed_distance_m(), 2) + " m (" + num(spec0.max_calibers) + " calibres)"
                                                       : std::string("no upper limit"));
  json objectives = json::array();
  for (std::size_t k = 0; k < names.size(); ++k) objectives.push_back({{"name", names[k]}, {"sense", opt::to_string(senses[k])}});
  json points = json::array();
  std::ostringstream csv, md, dat_all, dat_front, dat_failed;
  csv << "point,variant";
  for (const std::string& v : spec0.variables) csv << "," << v;
  csv << ",alpha_en_deg,alpha_ex_deg,c_mm";
  for (const opt::Scenario& sc : spec0.scenarios) {
    const std::string tag = " [" + sc.name + " e_r=" + num(sc.restitution) + "]";
    for (const char* col : {"status", "t_s", "Np", "s_m", "s_calibers", "peak_force_N", "tooth_skips", "pass"}) csv << "," << csv_field(std::string(col) + tag);
  }
  for (const std::string& n : names) csv << "," << n;
  csv << ",min_distance_m,active_constraint";
  for (const std::string& c : p0.constraint_names()) csv << ",c_" << c;
  csv << "\n";
  md << "# " << f.title << "\n\nRegenerated by `build/sadfor optimize " << f.file << "` (" << version_line() << "): " << samples.size()
     << " sampled designs (" << f.pareto_method << ", seed " << f.pareto_seed << ", " << problems.size() << " variant(s)); "
     << candidates.size() << " meet the requirement in every scenario (armed inside the window " << window << ", peak "
     << opt::to_string(spec0.force_measure) << " <= " << num(spec0.max_force_N) << " N); " << front.size()
     << " of them are non-dominated in (safety margin s_min/(" << num(spec0.min_calibers)
     << " d): max, greatest arming distance s_max: min, peak contact force " << opt::to_string(spec0.force_measure)
     << ": min). The pallet (c, alpha_en, alpha_ex) is constructed from lambda and L'.\n\n";
  for (std::size_t k = 0; k < spec0.scenarios.size(); ++k) {
    const opt::Scenario& sc = spec0.scenarios[k];
    md << "- scenario " << k + 1 << ": " << sc.name << " (n = " << fixed(sc.launch.spin_rpm, 0) << " rev/min, v0 = "
       << fixed(sc.launch.muzzle_velocity_mps, 0) << " m/s), e_r = " << num(sc.restitution);
    if (sc.model)
      md << ", own model: mu = " << num(sc.model->mu) << ", mu1 = " << num(sc.model->mu1) << ", impact law " << sc.model->impact_law;
    md << "\n";
  }
  // Every scenario run by status: only "armed" is a regular arming; a design with any other
  // status in any scenario is not a candidate.
  md << "\nScenario runs by status (" << samples.size() << " designs x " << spec0.scenarios.size() << " scenarios):";
  std::size_t invalid = 0, failed_designs = 0, outside = 0;
  for (const Sample& s : samples) {
    for (const opt::ScenarioOutcome& so : s.outcome.scenarios) invalid += !so.valid;
    failed_designs += s.outcome.not_armed > 0;
    outside += s.outcome.not_armed == 0 && !s.outcome.feasible();
  }
  bool first = true;
  for (RunStatus st : kAllRunStatuses) {
    std::size_t n = 0;
    for (const Sample& s : samples)
      for (const opt::ScenarioOutcome& so : s.outcome.scenarios) n += so.valid && so.status == st;
    if (n == 0 && st != RunStatus::Armed) continue;
    md << (first ? " " : ", ") << n << " " << to_string(st);
    first = false;
  }
  if (invalid > 0) md << ", " << invalid << " invalid geometry";
  md << ". Designs: " << failed_designs << " with a scenario that did not arm, " << outside
     << " armed everywhere but outside the window or over the force limit, " << candidates.size() << " candidates.\n";
  md << "\n| No. | variant";
  for (const std::string& v : spec0.variables) md << " | " << v;
  md << " | alpha_en (deg) | alpha_ex (deg) | c (mm)";
  for (std::size_t k = 0; k < spec0.scenarios.size(); ++k)
    md << " | t (s) [" << k + 1 << "] | N_p [" << k + 1 << "] | s (m) [" << k + 1 << "] | s (cal) [" << k + 1 << "]";
  md << " | margin | s_max (m) | peak " << opt::to_string(spec0.force_measure) << " (N) | active constraint | pass |\n|---|---";
  for (std::size_t i = 0; i < spec0.variables.size(); ++i) md << "|---";
  md << "|---|---|---";
  for (std::size_t k = 0; k < spec0.scenarios.size(); ++k) md << "|---|---|---|---";
  md << "|---|---|---|---|---|\n";
  for (const Sample& s : samples) {
    const opt::RobustOutcome& o = s.outcome;
    if (o.feasible()) dat_all << num(o.s_max_m) << " " << num(o.peak_force_N) << "\n";
    else if (o.not_armed == 0) dat_failed << num(o.s_max_m) << " " << num(o.peak_force_N) << "\n";
  }
  for (std::size_t n = 0; n < front.size(); ++n) {
    const Sample& s = samples[candidates[front[n]]];
    const opt::RobustPalletProblem& p = problems[s.problem];
    const SimulationInput in = p.input_for(s.x, 0);
    const ResolvedPallet pal = resolved_pallet(in);
    const std::vector<double>& ob = objs[front[n]];
    json cases = outcome_cases(p, s.outcome, s.x);
    csv << n + 1 << "," << in.design.variant;
    for (double xi : s.x) csv << "," << num(xi);
    csv << "," << num(pal.alpha_en_deg) << "," << num(pal.alpha_ex_deg) << "," << num(pal.c_mm);
    md << "| " << n + 1 << " | " << in.design.variant;
    for (double xi : s.x) md << " | " << fixed(xi, 4);
    md << " | " << fixed(pal.alpha_en_deg, 2) << " | " << fixed(pal.alpha_ex_deg, 2) << " | " << fixed(pal.c_mm, 3);
    for (std::size_t k = 0; k < s.outcome.scenarios.size(); ++k) {
      const opt::ScenarioOutcome& so = s.outcome.scenarios[k];
      csv << "," << scenario_status(so) << "," << num(so.arming_time_s) << "," << num(so.revolutions_to_arm) << "," << num(so.safety_distance_m)
          << "," << num(so.safety_distance_m / d0) << "," << num(so.peak_force_N) << "," << so.tooth_skips << ","
          << (cases[k].at("pass").get<bool>() ? "pass" : "fail");
      md << " | " << fixed(so.arming_time_s, 4) << " | " << fixed(so.revolutions_to_arm, 2) << " | " << fixed(so.safety_distance_m, 1) << " | "
         << fixed(so.safety_distance_m / d0, 0);
    }
    json point = {{"objectives", ob},
                  {"variables", json::object()},
                  {"design", input_to_json(in).at("design")},
                  {"pallet", {{"c_mm", pal.c_mm}, {"alpha_en_deg", pal.alpha_en_deg}, {"alpha_ex_deg", pal.alpha_ex_deg}}},
                  {"cases", cases}};
    for (std::size_t i = 0; i < s.x.size(); ++i) point["variables"][p.spec().variables[i]] = s.x[i];
    add_requirement_report(point, p, s.outcome);
    for (double o : ob) csv << "," << num(o);
    csv << "," << num(s.outcome.s_min_m) << "," << point.at("active_constraint").get<std::string>();
    for (double c : s.outcome.constraints) csv << "," << num(c);
    csv << "\n";
    md << " | " << fixed(ob[0], 3) << " | " << fixed(ob[1], 1) << " | " << fixed(ob[2], 3) << " | "
       << point.at("active_constraint").get<std::string>() << " | pass |\n";
    points.push_back(point);
    dat_front << num(ob[1]) << " " << num(ob[2]) << " " << n + 1 << " " << num(ob[0]) << "\n";
  }
  const json doc = {{"objectives", objectives},
                    {"points", points},
                    {"sampled", samples.size()},
                    {"candidates", candidates.size()},
                    {"designs_with_a_failed_scenario", failed_designs},
                    {"designs_outside_the_window_or_force_limit", outside},
                    {"method", f.pareto_method},
                    {"seed", f.pareto_seed},
                    {"sadfor", version_json()},
                    {"input", {{"file", f.file}, {"optimize", f.doc}}}};
  std::vector<std::string> written = {path_in(out, "pareto.json"), path_in(out, "pareto.csv"), path_in(out, "pareto.md")};
  write_file_atomically(written[0], doc.dump(2) + "\n");
  write_file_atomically(written[1], csv.str());
  write_file_atomically(written[2], md.str());
  if (!have_gnuplot()) {
    std::cerr << "sadfor: gnuplot not found; wrote the front's data but no plot\n";
  } else {
    write_file_atomically(path_in(out, "pareto_samples.dat"), dat_all.str() + "\n");
    write_file_atomically(path_in(out, "pareto_outside.dat"), dat_failed.str() + "\n");
    write_file_atomically(path_in(out, "pareto_front.dat"), dat_front.str());
    std::ostringstream gp;
    // The key sits below the plot and the colour box at the right, so neither covers a point.
    gp << "set title " << gp_quote(f.title) << " noenhanced\n"
       << "set xlabel 'greatest arming distance s_max (m)' noenhanced\nset ylabel 'peak contact force "
       << opt::to_string(spec0.force_measure) << " (N)' noenhanced\n"
       << "set grid\nset key outside below center horizontal noenhanced\nset cblabel 'safety margin s_min / (" << num(spec0.min_calibers)
       << " d)' noenhanced\nset palette rgb 33,13,10\n"
       << "plot " << gp_quote(path_in(out, "pareto_outside.dat"))
       << " using 1:2 with points pt 2 ps 0.6 lc rgb '#d62728' title 'armed, outside the window or over the force limit', "
       << gp_quote(path_in(out, "pareto_samples.dat"))
       << " using 1:2 with points pt 6 ps 0.6 lc rgb '#7f7f7f' title 'meet the requirement (dominated)', "
       << gp_quote(path_in(out, "pareto_front.dat"))
       << " using 1:2:4 with points pt 7 ps 1.3 lc palette title 'non-dominated, coloured by the safety margin (pareto.md lists them)'";
    render_plot(path_in(out, "pareto"), gp.str(), written);
  }
  std::printf("pareto %s: %zu designs in %.1f s, %zu meet the requirement (window %s) in every scenario, %zu on the front\n", f.name.c_str(),
              samples.size(), seconds, candidates.size(), window.c_str(), front.size());
  std::printf("wrote");
  for (const std::string& w : written) std::printf(" %s", w.c_str());
  std::printf("\n");
  return 0;
}

}  // namespace sadfor::app
