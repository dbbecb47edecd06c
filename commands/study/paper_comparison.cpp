#include "commands/study/paper_comparison.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "io/text_format.h"

namespace sadfor::app {

namespace {

using nlohmann::json;

}  // namespace

std::vector<std::string> plan_variants(const StudyPlan& plan) {
  std::vector<std::string> out;
  for (const StudyVariable& v : plan.variables)
    if (v.key == "design.variant")
      for (const json& x : v.values) out.push_back(x.get<std::string>());
  return out;
}

const SimulationInput& table6_input(const StudyPlan& plan, const std::string& variant, std::size_t i) {
  const std::vector<std::string> vs = plan_variants(plan);
  const std::size_t v = static_cast<std::size_t>(std::find(vs.begin(), vs.end(), variant) - vs.begin());
  const std::size_t rows = plan.doc.at("rows").size();
  if (v == vs.size() || i >= rows) throw std::out_of_range("table6_input: no cell " + variant + " row index " + std::to_string(i));
  return plan.evaluations.at((v * rows + i) * plan.cases.size()).input;
}

std::vector<Table6Cell> table6_cells(const StudyPlan& plan, const std::vector<SimulationResult>& results) {
  const json& paper = plan.doc.at("paper");
  const std::size_t rows = plan.doc.at("rows").size();
  std::vector<Table6Cell> cells;
  for (std::size_t d = 0; d < plan.designs; ++d) {
    Table6Cell c;
    c.row = plan.design_row[d];
    c.variant = plan.design_values[d].at("design.variant").get<std::string>();
    c.result = results.at(d * plan.cases.size());
    c.restitution = plan.evaluations[d * plan.cases.size()].input.model.restitution;
    c.impact_law = plan.evaluations[d * plan.cases.size()].input.model.impact_law;
    const json& pv = paper.at(c.variant);
    const std::size_t i = d % rows;
    if (pv[i].is_array()) {
      c.has_paper = true;
      c.paper_t_s = pv[i][0].get<double>();
      c.paper_Np = pv[i][1].get<double>();
      c.paper_s_m = pv[i][2].get<double>();
    }
    cells.push_back(std::move(c));
  }
  return cells;
}

Table6Report table6_report(std::string title, std::vector<Table6Cell> cells, const std::vector<std::string>& vs) {
  Table6Report rep;
  rep.title = std::move(title);
  rep.cells = std::move(cells);
  for (Table6Cell& c : rep.cells) {
    if (!c.has_paper) continue;
    ++rep.paper_cells;
    if (c.result.status != RunStatus::Armed) continue;
    c.err_t = c.result.arming_time_s / c.paper_t_s - 1.0;
    c.err_Np = c.result.revolutions_to_arm / c.paper_Np - 1.0;
    c.err_s = c.result.safety_distance_m / c.paper_s_m - 1.0;
    ++rep.compared;
    rep.mean_abs_err_t += std::abs(c.err_t);
    rep.mean_abs_err_Np += std::abs(c.err_Np);
    rep.mean_abs_err_s += std::abs(c.err_s);
    rep.max_abs_err_t = std::max(rep.max_abs_err_t, std::abs(c.err_t));
    rep.max_abs_err_Np = std::max(rep.max_abs_err_Np, std::abs(c.err_Np));
    rep.max_abs_err_s = std::max(rep.max_abs_err_s, std::abs(c.err_s));
  }
  if (rep.compared > 0) {
    rep.mean_abs_err_t /= rep.compared;
    rep.mean_abs_err_Np /= rep.compared;
    rep.mean_abs_err_s /= rep.compared;
  }

  auto subset = [&](const std::string& name, auto&& pred) {
    Table6Report::Subset s{name};
    for (const Table6Cell& c : rep.cells) {
      if (!c.has_paper || c.result.status != RunStatus::Armed || !pred(c)) continue;
      ++s.n;
      s.mean += std::abs(c.err_t);
      s.max = std::max(s.max, std::abs(c.err_t));
    }
    if (s.n > 0) s.mean /= s.n;
    rep.subsets.push_back(s);
  };
  subset("e_r = 0 cells", [&](const Table6Cell& c) { return c.restitution == 0.0; });
  subset("e_r = 0.3 cells", [&](const Table6Cell& c) { return c.restitution > 0.0; });
  subset("cells without a tooth skip", [](const Table6Cell& c) { return c.result.tooth_skips == 0; });
  subset("cells with tooth skips", [](const Table6Cell& c) { return c.result.tooth_skips > 0; });

  // Trend checks of the paper, each over every comparison where both runs armed without a tooth
  // skip (a run that skips teeth is not a working escapement; its time says nothing of the trend).
  auto cell = [&](const std::string& v, int no) -> const Table6Cell* {
    for (const Table6Cell& c : rep.cells)
      if (c.variant == v && c.row == no && c.result.status == RunStatus::Armed && c.result.tooth_skips == 0) return &c;
    return nullptr;
  };
  auto trend = [&](const std::string& name, const std::vector<std::pair<std::pair<std::string, int>, std::pair<std::string, int>>>& less) {
    int n = 0, ok = 0;
    for (const auto& [a, b] : less) {
      const Table6Cell* ca = cell(a.first, a.second);
      const Table6Cell* cb = cell(b.first, b.second);
      if (!ca || !cb) continue;
      ++n;
      // Where the paper prints both cells, the model is held to the paper's own order of the pair
      // (the paper breaks V1 < V3 in rows 9, 11 and 12); elsewhere to the stated trend.
      const bool expected = !(ca->has_paper && cb->has_paper) || ca->paper_t_s < cb->paper_t_s;
      if ((ca->result.arming_time_s < cb->result.arming_time_s) == expected) ++ok;
    }
    rep.trends.push_back({name + ": the model orders " + std::to_string(ok) + " of " + std::to_string(n) +
                              " pairs as the paper does", n > 0 && ok == n});
  };
  std::vector<std::pair<std::pair<std::string, int>, std::pair<std::string, int>>> lam, bsm, mat, rest;
  for (const std::string& v : vs) {
    for (int base : {0, 6})
      for (int k = 1; k <= 3; ++k) lam.push_back({{v, base + k + 1}, {v, base + k}});  // larger lambda arms earlier
    for (int k = 1; k <= 6; ++k) bsm.push_back({{v, k + 6}, {v, k}});                 // b = 4.175 before 4.250
    for (auto [r3, r0] : {std::pair{5, 3}, {6, 4}, {11, 9}, {12, 10}}) rest.push_back({{v, r3}, {v, r0}});
  }
  for (int k = 1; k <= 12; ++k) {
    mat.push_back({{"V2", k}, {"V1", k}});
    mat.push_back({{"V1", k}, {"V3", k}});
  }
  trend("t falls as lambda grows (rows 1-4, 7-10)", lam);
  trend("the smaller b arms earlier (row k+6 before row k)", bsm);
  trend("V2 < V1 < V3", mat);
  trend("e_r = 0.3 arms earlier than e_r = 0 (rows 5, 6, 11, 12 vs 3, 4, 9, 10)", rest);
  return rep;
}

std::string table6_markdown(const Table6Report& r) {
  std::ostringstream os;
  os << "# " << r.title << "\n\n";
  os << "Regenerated by `build/sadfor reproduce` (with the tolerance column and the impact-law comparison) or `build/sadfor study studies/table6.json`. "
        "Model: sadfor's event-driven simulation with the default model options (DOPRI5, rel_tol 1e-9), the calibrated "
        "parameters of docs/model.md and the impact law the study file sets (model.impact_law; `paper` = the paper's "
        "eq. (16)-(17), docs/model.md (P1); it differs from Newton restitution only when e_r > 0). Paper: the "
        "printed Table 6 (its column `t (ms)` holds seconds, `n` holds N_p). Errors are model/paper - 1.\n\n";
  os << "**Summary.** " << r.compared << " of " << r.paper_cells
     << " cells with a paper value armed in the model. Over those: mean |error| of t " << percent(r.mean_abs_err_t)
     << ", maximum " << percent(r.max_abs_err_t) << "; N_p mean " << percent(r.mean_abs_err_Np) << ", max "
     << percent(r.max_abs_err_Np) << "; s mean " << percent(r.mean_abs_err_s) << ", max " << percent(r.max_abs_err_s)
     << ". Target: mean <= 5 %, max <= 10 %.\n\n";
  os << "| subset | cells | mean abs err t | max abs err t |\n|---|---|---|---|\n";
  for (const auto& s : r.subsets) os << "| " << s.name << " | " << s.n << " | " << percent(s.mean) << " | " << percent(s.max) << " |\n";
  os << "\nThe runs go on through a tooth skip (model.stop_on_tooth_skip = false in the study) so that every "
        "cell has an arming time; the column `skips` counts the teeth that left the pallet without touching a "
        "working surface. A run with skips is not a regular escapement: the paper's program, which assumed the "
        "phase sequence, could not see them. For the e_r = 0.3 cells the last column reruns each cell at 1/100 of "
        "the integrator tolerances: the relative change of t (and that run's skips) shows how far the run is "
        "determined; the e_r = 0 cells change by less than 1e-7 under the same test.\n\n";
  os << "Trends:\n\n";
  for (const auto& [name, ok] : r.trends) os << "- " << (ok ? "[holds] " : "[fails] ") << name << "\n";
  std::string current;
  for (const Table6Cell& c : r.cells) {
    if (c.variant != current) {
      current = c.variant;
      os << "\n## Variant " << current.substr(1) << "\n\n";
      os << "| No. | status | skips | t paper (s) | t model (s) | err t | N_p paper | N_p model | err N_p | s paper (m) | s model (m) | err s | spread of t (skips) |\n";
      os << "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    }
    const SimulationResult& m = c.result;
    const bool armed = m.status == RunStatus::Armed;
    os << "| " << c.row << " | " << to_string(m.status) << " | " << m.tooth_skips << " | "
       << (c.has_paper ? fixed(c.paper_t_s, 4) : "-") << " | "
       << (armed ? fixed(m.arming_time_s, 4) : "-") << " | " << (c.has_paper && armed ? percent(c.err_t) : "-") << " | "
       << (c.has_paper ? fixed(c.paper_Np, 2) : "-") << " | " << (armed ? fixed(m.revolutions_to_arm, 2) : "-") << " | "
       << (c.has_paper && armed ? percent(c.err_Np) : "-") << " | " << (c.has_paper ? fixed(c.paper_s_m, 1) : "-") << " | "
       << (armed ? fixed(m.safety_distance_m, 1) : "-") << " | " << (c.has_paper && armed ? percent(c.err_s) : "-") << " | "
       << (c.spread_t >= 0 ? percent(c.spread_t) + " (" + std::to_string(c.spread_skips) + ")" : "-") << " |\n";
  }
  os << "\nCells whose run did not arm (status other than `armed`) give the status and its message:\n\n";
  for (const Table6Cell& c : r.cells)
    if (c.result.status != RunStatus::Armed)
      os << "- " << c.variant << " row " << c.row << ": " << to_string(c.result.status) << " after "
         << fixed(c.result.arming_time_s, 4) << " s: " << c.result.message << "\n";
  bool any_other = false;
  for (const Table6Cell& c : r.cells) any_other = any_other || c.has_other_law;
  if (!any_other) return os.str();
  // The e_r > 0 cells under both impact laws, with the mean and max |err t| of each over the cells
  // where both runs armed against a paper value.
  os << "\n## The e_r > 0 cells under both impact laws\n\n"
        "The same runs with model.impact_law = `paper` (the paper's eq. (16)-(17): impulse (1 - e_r) times the "
        "plastic one, contact kept) and `newton` (Newton restitution: the gap rate reverses to -e_r times its value "
        "and both bodies fly free until the next contact). Errors against the paper's t.\n\n"
        "| variant | No. | t paper (s) | paper law t (s) | err | skips | Newton t (s) | err | skips |\n"
        "|---|---|---|---|---|---|---|---|---|\n";
  double sum[2] = {0, 0}, mx[2] = {0, 0};
  int cnt = 0;
  for (const Table6Cell& c : r.cells) {
    if (!c.has_other_law) continue;
    const bool own_paper = c.impact_law == "paper";
    const SimulationResult& rp = own_paper ? c.result : c.other_law;
    const SimulationResult& rn = own_paper ? c.other_law : c.result;
    auto cell = [&](const SimulationResult& x) {
      const bool armed = x.status == RunStatus::Armed;
      return (armed ? fixed(x.arming_time_s, 4) : to_string(x.status)) + " | " +
             (armed && c.has_paper ? percent(x.arming_time_s / c.paper_t_s - 1.0) : "-") + " | " + std::to_string(x.tooth_skips);
    };
    os << "| " << c.variant << " | " << c.row << " | " << (c.has_paper ? fixed(c.paper_t_s, 4) : "-") << " | " << cell(rp)
       << " | " << cell(rn) << " |\n";
    if (c.has_paper && rp.status == RunStatus::Armed && rn.status == RunStatus::Armed) {
      ++cnt;
      const double e[2] = {std::abs(rp.arming_time_s / c.paper_t_s - 1.0), std::abs(rn.arming_time_s / c.paper_t_s - 1.0)};
      for (int k = 0; k < 2; ++k) {
        sum[k] += e[k];
        mx[k] = std::max(mx[k], e[k]);
      }
    }
  }
  if (cnt > 0)
    os << "\nOver the " << cnt << " cells where both laws armed: paper law mean |err t| " << percent(sum[0] / cnt) << ", max "
       << percent(mx[0]) << "; Newton restitution mean " << percent(sum[1] / cnt) << ", max " << percent(mx[1]) << ".\n";
  return os.str();
}

std::string table6_csv(const Table6Report& r) {
  std::ostringstream os;
  os << "variant,row,status,tooth_skips,t_paper_s,t_model_s,err_t,Np_paper,Np_model,err_Np,s_paper_m,s_model_m,err_s,cycles,impacts,"
        "max_F12_N,max_F23_N,max_Pn_N\n";
  os.precision(12);
  for (const Table6Cell& c : r.cells) {
    const SimulationResult& m = c.result;
    auto opt = [&](bool have, double v) { return have ? fixed(v, 10) : std::string(); };
    const bool cmp = c.has_paper && m.status == RunStatus::Armed;
    os << c.variant << ',' << c.row << ',' << to_string(m.status) << ',' << m.tooth_skips << ','
       << opt(c.has_paper, c.paper_t_s) << ','
       << fixed(m.arming_time_s, 10) << ',' << opt(cmp, c.err_t) << ',' << opt(c.has_paper, c.paper_Np) << ','
       << fixed(m.revolutions_to_arm, 10) << ',' << opt(cmp, c.err_Np) << ',' << opt(c.has_paper, c.paper_s_m) << ','
       << fixed(m.safety_distance_m, 10) << ',' << opt(cmp, c.err_s) << ',' << m.cycles << ',' << m.impacts << ','
       << fixed(m.max_F12_N, 10) << ',' << fixed(m.max_F23_N, 10) << ',' << fixed(m.max_Pn_N, 10) << "\n";
  }
  return os.str();
}

}  // namespace sadfor::app
