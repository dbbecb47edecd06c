#include "commands/study/study_outputs.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include "commands/common/version.h"
#include "commands/study/paper_comparison.h"
#include "core/escapement.h"
#include "io/config_json.h"
#include "io/doc_rules.h"
#include "io/output.h"
#include "io/plot.h"
#include "io/text_format.h"

namespace sadfor::app {

namespace {

using nlohmann::json;

const std::vector<std::string> kFigureY = {"safety_distance_m", "arming_time_s", "revolutions_to_arm",
                                           "safety_distance_calibers"};

double output_value(const SimulationResult& r, const std::string& y) {
  if (y == "arming_time_s") return r.arming_time_s;
  if (y == "revolutions_to_arm") return r.revolutions_to_arm;
  if (y == "safety_distance_calibers") return r.safety_distance_calibers;
  return r.safety_distance_m;
}

bool is_variable(const StudyPlan& plan, const std::string& key) {
  for (const StudyVariable& v : plan.variables)
    if (v.key == key) return true;
  return false;
}

const SimulationResult& result_of(const std::vector<SimulationResult>& results, const StudyPlan& plan, std::size_t d,
                                  std::size_t c) {
  return results[d * plan.cases.size() + c];
}

std::string case_heading(const StudyCase& c, const SimulationInput& in) {
  std::string h = c.name + " (n = " + fixed(in.launch.spin_rpm, 0) + " rev/min, v0 = " + fixed(in.launch.muzzle_velocity_mps, 0) + " m/s";
  if (in.launch.caliber_mm > 0)
    h += ", " + fixed(in.launch.caliber_mm, 0) + " mm: 400 cal = " + fixed(0.4 * in.launch.caliber_mm, 1) + " m";
  return h + ")";
}

/// The design columns of the paper's tables: b, L', lambda, alpha_en, alpha_ex, c, e_r.
std::string design_cells_md(const SimulationInput& in) {
  const ResolvedPallet p = resolved_pallet(in);
  return fixed(in.design.b_mm, 3) + " | " + fixed(in.design.L_prime_mm, 2) + " | " + fixed(in.design.lambda_deg, 2) + " | " +
         fixed(p.alpha_en_deg, 2) + " | " + fixed(p.alpha_ex_deg, 2) + " | " + fixed(p.c_mm, 3) + " | " +
         fixed(in.model.restitution, 2);
}
std::string design_cells_csv(const SimulationInput& in) {
  const ResolvedPallet p = resolved_pallet(in);
  return num(in.design.b_mm) + "," + num(in.design.L_prime_mm) + "," + num(in.design.lambda_deg) + "," + num(p.alpha_en_deg) +
         "," + num(p.alpha_ex_deg) + "," + num(p.c_mm) + "," + num(in.model.restitution);
}
const char* kDesignHeadMd = "b (mm) | L' (mm) | lambda (deg) | alpha_en (deg) | alpha_ex (deg) | c (mm) | e_r";
const char* kDesignHeadCsv = "b_mm,L_prime_mm,lambda_deg,alpha_en_deg,alpha_ex_deg,c_mm,restitution";

/// The varied inputs the paper's design columns do not show (model.mu, model.mu1, launch or any
/// other key), so that a sampled study's table keeps every input it varied.
std::vector<std::string> extra_keys(const StudyPlan& plan) {
  static const std::set<std::string> shown = {"design.variant", "design.b_mm", "design.L_prime_mm", "design.lambda_deg",
                                              "design.alpha_en_deg", "design.alpha_ex_deg", "design.c_mm", "model.restitution"};
  std::vector<std::string> keys;
  for (const StudyVariable& v : plan.variables)
    if (!shown.count(v.key)) keys.push_back(v.key);
  return keys;
}
std::string extra_cell(const StudyPlan& plan, std::size_t d, const std::string& key, bool md) {
  const json& v = plan.design_values[d].at(key);
  if (v.is_number()) return md ? fixed(v.get<double>(), 4) : num(v.get<double>());
  if (v.is_string()) return md ? v.get<std::string>() : csv_field(v.get<std::string>());
  return md ? v.dump() : csv_field(v.dump());
}

/// t, N_p, s of one run; a run that did not arm shows its status, one with tooth skips their count
/// (a skipped tooth is an escapement that let the wheel run, not a regular arming).
std::string tnp_md(const SimulationResult& r) {
  if (r.status != RunStatus::Armed) return std::string("- (") + to_string(r.status) + ") | - | -";
  const std::string skips = r.tooth_skips > 0 ? " [" + std::to_string(r.tooth_skips) + " skips]" : "";
  return fixed(r.arming_time_s, 4) + skips + " | " + fixed(r.revolutions_to_arm, 2) + " | " + fixed(r.safety_distance_m, 1);
}
std::string tnp_csv(const SimulationResult& r) {
  return std::string(to_string(r.status)) + "," + std::to_string(r.tooth_skips) + "," + num(r.arming_time_s) + "," +
         num(r.revolutions_to_arm) + "," + num(r.safety_distance_m);
}
/// s in calibres of a regular arming when the case gives a calibre; empty otherwise (a run that did
/// not arm has no safety distance to compare with a requirement).
std::string calibers_cell(const SimulationResult& r, bool has_caliber, bool md) {
  if (!has_caliber || r.status != RunStatus::Armed) return md ? "-" : "";
  return md ? fixed(r.safety_distance_calibers, 0) : num(r.safety_distance_calibers);
}

std::string header_note(const StudyPlan& plan) {
  std::string note = "Regenerated by `build/sadfor study " + plan.file + "` (" + version_line() + "; " +
                     std::to_string(plan.evaluations.size()) + " simulations; every evaluation with its full input key is in evaluations.csv).";
  if (plan.layout != "designs")
    note += " t in s, N_p in projectile revolutions, s in m; a run that did not arm gives its status, and [k skips] marks a "
            "run in which k teeth passed the pallet without touching a working surface (a run that goes on after a skip, "
            "model.stop_on_tooth_skip = false; a large count is a runaway, not a regular arming).";
  note += "\n\n";
  if (plan.doc.contains("note")) note += plan.doc.at("note").get<std::string>() + "\n\n";
  return note;
}

/// NAME.md and NAME.csv of a layout.
void write_table(const StudyPlan& plan, const std::string& out, const std::string& md, const std::string& csv,
                 std::vector<std::string>& written) {
  written.push_back(path_in(out, plan.name + ".md"));
  write_file_atomically(written.back(), md);
  written.push_back(path_in(out, plan.name + ".csv"));
  write_file_atomically(written.back(), csv);
}

/// Table 5 layout: one row per design.
void write_designs(const StudyPlan& plan, const std::string& out, std::vector<std::string>& written) {
  std::ostringstream md, csv;
  md << "# " << plan.title << "\n\n" << header_note(plan);
  md << "| No. | " << kDesignHeadMd << " | pallet |\n|---|---|---|---|---|---|---|---|---|\n";
  csv << "no," << kDesignHeadCsv << ",pallet\n";
  for (std::size_t d = 0; d < plan.designs; ++d) {
    const SimulationInput& in = plan.evaluations[d * plan.cases.size()].input;
    const int no = plan.design_row[d] > 0 ? plan.design_row[d] : static_cast<int>(d + 1);
    const char* src = resolved_pallet(in).constructed ? "constructed" : "given";
    md << "| " << no << " | " << design_cells_md(in) << " | " << src << " |\n";
    csv << no << "," << design_cells_csv(in) << "," << src << "\n";
  }
  write_table(plan, out, md.str(), csv.str(), written);
}

/// Table 8 layout: one row per design, t, N_p, s (m and calibres) per case; with a requirement also
/// the peak force and pass/fail per case and for the design.
void write_cases(const StudyPlan& plan, const std::vector<SimulationResult>& results, const std::string& out,
                 std::vector<std::string>& written) {
  std::ostringstream md, csv;
  const std::vector<std::string> extra = extra_keys(plan);
  const bool req = plan.requirement.has_value();
  md << "# " << plan.title << "\n\n" << header_note(plan);
  for (std::size_t c = 0; c < plan.cases.size(); ++c)
    md << "- case " << c + 1 << ": " << case_heading(plan.cases[c], plan.evaluations[c].input) << "\n";
  if (req) {
    const StudyRequirement& r = *plan.requirement;
    md << "- requirement: armed beyond " << num(r.min_calibers) << " calibres + " << num(r.margin_m) << " m"
       << (r.max_calibers ? ", before " + num(*r.max_calibers) + " calibres" : std::string())
       << (r.max_force_N ? ", peak " + r.force + " <= " + num(*r.max_force_N) + " N" : std::string()) << "\n";
  }
  md << "\n| No. | " << kDesignHeadMd;
  csv << "no,variant," << kDesignHeadCsv;
  for (const std::string& k : extra) {
    md << " | " << k;
    csv << "," << csv_field(k);
  }
  for (std::size_t c = 0; c < plan.cases.size(); ++c) {
    md << " | t (s) [" << c + 1 << "] | N_p [" << c + 1 << "] | s (m) [" << c + 1 << "] | s (cal) [" << c + 1 << "]";
    if (req) md << " | peak " << plan.requirement->force << " (N) [" << c + 1 << "] | pass [" << c + 1 << "]";
    const std::string n = plan.cases[c].name;
    csv << "," << csv_field("status [" + n + "]") << "," << csv_field("tooth_skips [" + n + "]") << "," << csv_field("t_s [" + n + "]")
        << "," << csv_field("Np [" + n + "]") << "," << csv_field("s_m [" + n + "]") << "," << csv_field("s_calibers [" + n + "]");
    if (req) csv << "," << csv_field("peak_force_N [" + n + "]") << "," << csv_field("pass [" + n + "]");
  }
  if (req) {
    md << " | pass";
    csv << ",pass";
  }
  md << " |\n|---|---|---|---|---|---|---|---|";
  for (std::size_t i = 0; i < extra.size(); ++i) md << "---|";
  for (std::size_t c = 0; c < plan.cases.size(); ++c) md << (req ? "---|---|---|---|---|---|" : "---|---|---|---|");
  if (req) md << "---|";
  md << "\n";
  csv << "\n";
  std::size_t passing = 0;
  for (std::size_t d = 0; d < plan.designs; ++d) {
    const SimulationInput& in = plan.evaluations[d * plan.cases.size()].input;
    const int no = plan.design_row[d] > 0 ? plan.design_row[d] : static_cast<int>(d + 1);
    md << "| " << no << " | " << design_cells_md(in);
    csv << no << "," << in.design.variant << "," << design_cells_csv(in);
    for (const std::string& k : extra) {
      md << " | " << extra_cell(plan, d, k, true);
      csv << "," << extra_cell(plan, d, k, false);
    }
    bool all = true;
    for (std::size_t c = 0; c < plan.cases.size(); ++c) {
      const SimulationResult& r = result_of(results, plan, d, c);
      const bool armed = r.status == RunStatus::Armed;
      md << " | " << tnp_md(r) << " | " << (armed ? fixed(r.safety_distance_calibers, 0) : std::string("-"));
      csv << "," << tnp_csv(r) << "," << num(r.safety_distance_calibers);
      if (req) {
        const double cal = plan.evaluations[d * plan.cases.size() + c].input.launch.caliber_mm;
        const std::string why = plan.requirement->failure(r, cal);
        all = all && why.empty();
        md << " | " << fixed(plan.requirement->peak_force_N(r), 3) << " | " << (why.empty() ? "pass" : "FAIL (" + why + ")");
        csv << "," << num(plan.requirement->peak_force_N(r)) << "," << (why.empty() ? "pass" : "fail");
      }
    }
    if (req) {
      passing += all;
      md << " | " << (all ? "pass" : "FAIL");
      csv << "," << (all ? "pass" : "fail");
    }
    md << " |\n";
    csv << "\n";
  }
  if (req) md << "\n" << passing << " of " << plan.designs << " designs pass the requirement in every case.\n";
  write_table(plan, out, md.str(), csv.str(), written);
}

/// Tables 6 and 7 layout: design rows, t, N_p, s per variant; with paper values, Table 6's comparison.
void write_variants(const StudyPlan& plan, const std::vector<SimulationResult>& results, const std::string& out,
                    std::vector<std::string>& written) {
  const std::vector<std::string> variants = plan_variants(plan);
  if (plan.doc.contains("paper")) {
    const Table6Report rep = table6_report(plan.title, table6_cells(plan, results), variants);
    write_table(plan, out, table6_markdown(rep), table6_csv(rep), written);
    return;
  }
  // A table row: the design without its variant (row number and the other variables).
  std::vector<std::string> row_ids;
  std::map<std::string, std::map<std::string, std::size_t>> design_of;  // row id -> variant -> design
  std::map<std::string, int> row_no;
  for (std::size_t d = 0; d < plan.designs; ++d) {
    json others = plan.design_values[d];
    const std::string v = others.at("design.variant").get<std::string>();
    others.erase("design.variant");
    const std::string id = std::to_string(plan.design_row[d]) + others.dump();
    if (!design_of.count(id)) {
      row_ids.push_back(id);
      row_no[id] = plan.design_row[d] > 0 ? plan.design_row[d] : static_cast<int>(row_ids.size());
    }
    design_of[id][v] = d;
  }
  std::ostringstream md, csv;
  const std::vector<std::string> extra = extra_keys(plan);  // design.variant is shown as the columns
  md << "# " << plan.title << "\n\n" << header_note(plan);
  csv << "case,no," << kDesignHeadCsv;
  for (const std::string& k : extra) csv << "," << csv_field(k);
  for (const std::string& v : variants)
    csv << ",status " << v << ",tooth_skips " << v << ",t_s " << v << ",Np " << v << ",s_m " << v << ",s_cal " << v;
  csv << "\n";
  for (std::size_t c = 0; c < plan.cases.size(); ++c) {
    const bool has_caliber = plan.evaluations[c].input.launch.caliber_mm > 0.0;
    md << "## " << case_heading(plan.cases[c], plan.evaluations[c].input) << "\n\n| No. | " << kDesignHeadMd;
    for (const std::string& k : extra) md << " | " << k;
    for (const std::string& v : variants) {
      md << " | t (s) " << v << " | N_p " << v << " | s (m) " << v;
      if (has_caliber) md << " | s (cal) " << v;
    }
    md << " |\n|---|---|---|---|---|---|---|---|";
    for (std::size_t k = 0; k < extra.size(); ++k) md << "---|";
    for (std::size_t k = 0; k < variants.size(); ++k) md << (has_caliber ? "---|---|---|---|" : "---|---|---|");
    md << "\n";
    for (const std::string& id : row_ids) {
      const SimulationInput& in = plan.evaluations[design_of[id].begin()->second * plan.cases.size() + c].input;
      md << "| " << row_no[id] << " | " << design_cells_md(in);
      csv << csv_field(plan.cases[c].name) << "," << row_no[id] << "," << design_cells_csv(in);
      for (const std::string& k : extra) {
        md << " | " << extra_cell(plan, design_of[id].begin()->second, k, true);
        csv << "," << extra_cell(plan, design_of[id].begin()->second, k, false);
      }
      for (const std::string& v : variants) {
        const auto it = design_of[id].find(v);
        if (it == design_of[id].end()) {
          md << (has_caliber ? " | | | |" : " | | |");
          csv << ",,,,,,";
          continue;
        }
        const SimulationResult& r = result_of(results, plan, it->second, c);
        md << " | " << tnp_md(r);
        if (has_caliber) md << " | " << calibers_cell(r, true, true);
        csv << "," << tnp_csv(r) << "," << calibers_cell(r, has_caliber, false);
      }
      md << " |\n";
      csv << "\n";
    }
    md << "\n";
  }
  write_table(plan, out, md.str(), csv.str(), written);
}

/// Label of one curve value, e.g. "b = 4.250 mm" for design.b_mm, "V2" for design.variant.
std::string curve_part(const std::string& key, const json& v) {
  if (key == "design.variant") return v.get<std::string>();
  const std::string field = key.substr(key.rfind('.') + 1);
  std::string name = field, unit;
  for (const char* suffix : {"_mm", "_deg", "_rpm", "_mps"}) {
    const std::string s = suffix;
    if (field.size() > s.size() && field.compare(field.size() - s.size(), s.size(), s) == 0) {
      name = field.substr(0, field.size() - s.size());
      unit = s == "_mm" ? " mm" : s == "_deg" ? " deg" : s == "_rpm" ? " rev/min" : " m/s";
    }
  }
  if (name == "L_prime") name = "L'";
  if (name == "restitution") name = "e_r";
  const std::string text = v.is_number() ? (unit == " mm" ? fixed(v.get<double>(), 3) : num(v.get<double>()))
                                         : v.is_string() ? v.get<std::string>() : v.dump();
  return name + " = " + text + unit;
}

/// Twelve colours that stay apart on screen and paper, each with its own point type; past twelve
/// curves the dash pattern changes too, so no two curves look alike.
std::string distinct_styles(std::size_t n) {
  static const char* colours[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b",
                                  "#e377c2", "#17becf", "#bcbd22", "#000000", "#7f7f7f", "#aec7e8"};
  static const int points[] = {7, 5, 9, 11, 13, 15, 4, 6, 8, 10, 12, 14};
  std::string s;
  for (std::size_t i = 0; i < n; ++i)
    s += "set linetype " + std::to_string(i + 1) + " lc rgb '" + colours[i % 12] + "' lw 2 pt " + std::to_string(points[i % 12]) +
         " dt " + std::to_string(1 + (i / 12) % 5) + "\n";
  return s;
}

/// The requirement's distances for a case: [s_req, s_allow] (s_allow only with max_calibers).
std::vector<std::pair<double, std::string>> requirement_levels(const StudyPlan& plan, const SimulationInput& in) {
  std::vector<std::pair<double, std::string>> levels;
  if (!plan.requirement || !(in.launch.caliber_mm > 0)) return levels;
  const StudyRequirement& r = *plan.requirement;
  const double d = in.launch.caliber_mm * 1e-3;
  levels.push_back({r.min_calibers * d + r.margin_m, "s = " + fixed(r.min_calibers * d + r.margin_m, 1) + " m (" + num(r.min_calibers) + " cal + " + num(r.margin_m) + " m)"});
  if (r.max_calibers) levels.push_back({*r.max_calibers * d, "s = " + fixed(*r.max_calibers * d, 1) + " m (" + num(*r.max_calibers) + " cal)"});
  return levels;
}

/// figure.type "map": a heat map (gnuplot pm3d) of z over the grid of the two variables x and y,
/// with the requirement's distances as contour lines and the designs that did not arm as crosses.
/// Writes the figure's data table DIR/BASE.csv; false (after saying so) when gnuplot is missing, so
/// the caller writes the table but no plot.
bool write_figure_csv(const std::string& out, const std::string& base, const std::string& csv,
                      std::vector<std::string>& written) {
  written.push_back(path_in(out, base + ".csv"));
  write_file_atomically(written.back(), csv);
  return have_gnuplot();
}

void write_map(const StudyPlan& plan, const std::vector<SimulationResult>& results, const std::string& out,
               std::vector<std::string>& written) {
  const json& f = plan.doc.at("figure");
  const std::string x = f.at("x").get<std::string>(), y = f.at("y").get<std::string>();
  const std::string z = f.value("z", std::string("safety_distance_m"));
  // Grid order: the first variable varies slowest; group rows by x for gnuplot's scan lines.
  std::vector<std::size_t> order(plan.designs);
  for (std::size_t d = 0; d < plan.designs; ++d) order[d] = d;
  auto val = [&](std::size_t d, const std::string& k) { return plan.design_values[d].at(k).get<double>(); };
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return val(a, x) < val(b, x) || (val(a, x) == val(b, x) && val(a, y) < val(b, y));
  });
  std::ostringstream csv, grid, failed;
  csv << x << "," << y << "," << z << ",status\n";
  double last_x = NAN;
  std::size_t n_failed = 0;
  for (std::size_t d : order) {
    const SimulationResult& r = result_of(results, plan, d, 0);
    const bool armed = r.status == RunStatus::Armed;
    if (!std::isnan(last_x) && val(d, x) != last_x) grid << "\n";
    last_x = val(d, x);
    grid << num(val(d, x)) << " " << num(val(d, y)) << " " << (armed ? num(output_value(r, z)) : std::string("NaN")) << "\n";
    if (!armed) {
      failed << num(val(d, x)) << " " << num(val(d, y)) << "\n";
      ++n_failed;
    }
    csv << num(val(d, x)) << "," << num(val(d, y)) << "," << (armed ? num(output_value(r, z)) : "") << "," << to_string(r.status) << "\n";
  }
  const std::string base = plan.name;
  if (!write_figure_csv(out, base, csv.str(), written)) return;
  const std::string dat_path = path_in(out, base + ".dat"), failed_path = path_in(out, base + "_failed.dat");
  write_file_atomically(dat_path, grid.str());
  write_file_atomically(failed_path, failed.str() + "\n");
  std::ostringstream gp;
  gp << "set title " << gp_quote(f.value("title", plan.title)) << " noenhanced\n"
     << "set xlabel " << gp_quote(f.value("xlabel", x)) << " noenhanced\n"
     << "set ylabel " << gp_quote(f.value("ylabel", y)) << " noenhanced\n"
     << "set cblabel " << gp_quote(f.value("zlabel", z)) << " noenhanced\n"
     << "set key outside below center vertical noenhanced box opaque\nset bmargin 9\nset palette rgb 33,13,10\n";
  // The requirement's distances as contours, in the map's unit (metres or calibres); none for a
  // time or revolution map.
  auto levels = requirement_levels(plan, plan.evaluations[0].input);
  if (z == "safety_distance_calibers")
    for (auto& l : levels) l.first /= plan.evaluations[0].input.launch.caliber_mm * 1e-3;
  else if (z != "safety_distance_m")
    levels.clear();
  std::string contour_plots;
  if (!levels.empty()) {
    // The contours are traced into a data block first, then drawn over the heat map.
    gp << "set contour base\nset cntrparam linear\nunset surface\nset view map\n";
    for (std::size_t i = 0; i < levels.size(); ++i) {
      gp << "set cntrparam levels discrete " << num(levels[i].first) << "\nset table $C" << i << "\nsplot " << gp_quote(dat_path)
         << " using 1:2:3 with lines notitle\nunset table\n";
      contour_plots += ", $C" + std::to_string(i) + " using 1:2 with lines lw 3 dt " + std::to_string(i + 1) + " lc rgb '" +
                       (i == 0 ? "#000000" : "#4d4d4d") + "' title " + gp_quote("contour " + levels[i].second);
    }
    gp << "unset contour\nset surface\n";
  }
  // The heat map proper: one cell per grid point centred on it (plot with image); a run that did not
  // arm leaves its cell blank and is marked with a cross.
  gp << "set view map\nset size ratio 0\nset tics out\nset autoscale fix\n";
  gp << "plot " << gp_quote(dat_path) << " using 1:2:3 with image title " << gp_quote(z + " (colour; blank: did not arm)") << contour_plots;
  if (n_failed > 0) gp << ", " << gp_quote(failed_path) << " using 1:2 with points pt 2 ps 1.5 lw 2 lc rgb '#d62728' title 'did not arm'";
  gp << "\n";
  render_plot(path_in(out, base), gp.str(), written);
}

void write_figure(const StudyPlan& plan, const std::vector<SimulationResult>& results, const std::string& out,
                  std::vector<std::string>& written) {
  const json& f = plan.doc.at("figure");
  if (f.value("type", std::string("curves")) == "map") {
    write_map(plan, results, out, written);
    return;
  }
  const std::string x = f.at("x").get<std::string>();
  const std::string y = f.value("y", std::string("safety_distance_m"));
  bool sampled_x = false;
  for (const StudyVariable& v : plan.variables) sampled_x = sampled_x || (v.key == x && v.sampled);
  // Sampled x: a scatter (points joined in sample order mean nothing); a grid: lines.
  const std::string style = f.value("style", std::string(sampled_x ? "points" : "lines"));
  const std::string color = f.value("color", std::string());
  std::vector<std::string> curve_keys;
  if (f.contains("curves"))
    for (const json& k : f.at("curves")) curve_keys.push_back(k.get<std::string>());
  // Curves in order of first appearance; points in design order (the grid order, x ascending).
  std::vector<std::string> labels;
  std::map<std::string, std::vector<std::pair<std::size_t, std::size_t>>> points;  // label -> (design, case)
  for (std::size_t d = 0; d < plan.designs; ++d) {
    for (std::size_t c = 0; c < plan.cases.size(); ++c) {
      std::string label;
      for (const std::string& k : curve_keys) label += (label.empty() ? "" : ", ") + curve_part(k, plan.design_values[d].at(k));
      if (plan.cases.size() > 1) label += (label.empty() ? "" : ", ") + plan.cases[c].name;
      if (!points.count(label)) labels.push_back(label);
      points[label].push_back({d, c});
    }
  }
  std::ostringstream csv, dat, failed;
  std::size_t n_failed = 0;
  double y_floor = INFINITY;  // where the runs that did not arm are drawn: the least y of the others
  csv << "curve," << x << "," << y << ",status,case\n";
  for (std::size_t i = 0; i < labels.size(); ++i) {
    dat << "# " << labels[i] << "\n";
    // Lines join the points in x order (a sampled x comes in sample order); stable for equal x.
    std::stable_sort(points[labels[i]].begin(), points[labels[i]].end(), [&](const auto& a, const auto& b) {
      return plan.design_values[a.first].at(x).template get<double>() < plan.design_values[b.first].at(x).template get<double>();
    });
    for (const auto& [d, c] : points[labels[i]]) {
      const SimulationResult& r = result_of(results, plan, d, c);
      const double xv = plan.design_values[d].at(x).get<double>();
      const bool armed = r.status == RunStatus::Armed;
      csv << csv_field(labels[i]) << "," << num(xv) << "," << (armed ? num(output_value(r, y)) : "") << "," << to_string(r.status)
          << "," << csv_field(plan.cases[c].name) << "\n";
      if (armed) {
        // Third column: the colour value (figure.color: a numeric variable or an output), else 0.
        double cv = 0;
        if (!color.empty()) cv = is_variable(plan, color) ? plan.design_values[d].at(color).get<double>() : output_value(r, color);
        dat << num(xv) << " " << num(output_value(r, y)) << " " << num(cv) << "\n";
      }
      if (armed) y_floor = std::min(y_floor, output_value(r, y));
      if (!armed) {
        failed << num(xv) << "\n";
        ++n_failed;
      }
    }
    dat << "\n\n";  // gnuplot data-set separator (index i)
  }
  const std::string base = plan.name;
  if (!write_figure_csv(out, base, csv.str(), written)) return;
  const std::string dat_path = path_in(out, base + ".dat");
  write_file_atomically(dat_path, dat.str());
  std::ostringstream gp;
  gp << "set title " << gp_quote(f.value("title", plan.title)) << " noenhanced\n";
  gp << "set xlabel " << gp_quote(f.value("xlabel", x)) << " noenhanced\n";
  gp << "set ylabel " << gp_quote(f.value("ylabel", y)) << " noenhanced\n";
  gp << "set grid\nset key outside below center horizontal maxcols 3 noenhanced\n" << distinct_styles(labels.size());
  if (!color.empty()) gp << "set palette rgb 33,13,10\nset cblabel " << gp_quote(color) << " noenhanced\nset colorbox default\nset rmargin 14\n";
  std::string plot = "plot ";
  const std::string with = style == "points" ? "with points ps 0.8" : style == "linespoints" ? "with linespoints ps 0.6" : "with lines";
  for (std::size_t i = 0; i < labels.size(); ++i) {
    if (i > 0) plot += ", ";
    // With figure.color the curves keep their point types and take their colour from the palette.
    plot += gp_quote(dat_path) + " index " + std::to_string(i) + (color.empty() ? " using 1:2 " : " using 1:2:3 ") + with + " lt " +
            std::to_string(i + 1) + (color.empty() ? "" : " lc palette") + " title " + gp_quote(labels[i]);
  }
  // Runs that did not arm have no y: a marker class of their own along the bottom of the plot.
  if (n_failed > 0) {
    const std::string failed_path = path_in(out, base + "_failed.dat");
    write_file_atomically(failed_path, failed.str());
    plot += ", " + gp_quote(failed_path) + " using 1:(" + num(std::isfinite(y_floor) ? y_floor : 0.0) +
            ") with points pt 2 ps 1.2 lc rgb '#000000' title " +
            gp_quote(std::to_string(n_failed) + " runs that did not arm (drawn at the least y)");
  }
  if (f.contains("hlines"))
    for (const json& h : f.at("hlines"))
      plot += ", " + num(h.at("y").get<double>()) + " with lines dt 2 lw 1.5 lc rgb 'black' title " + gp_quote(h.value("label", std::string()));
  gp << plot;
  render_plot(path_in(out, base), gp.str(), written);
}

}  // namespace

void check_study_outputs(const StudyPlan& plan) {
  const std::string& W = plan.file;
  if (plan.layout == "variants") {
    const StudyVariable* var = nullptr;
    for (const StudyVariable& v : plan.variables)
      if (v.key == "design.variant") var = &v;
    if (var == nullptr || var->sampled) reject(W + ": layout", plan.layout, "needs a variable {\"key\": \"design.variant\", \"values\": [...]}");
    if (plan.doc.contains("paper")) {
      const json& p = plan.doc.at("paper");
      if (!p.is_object()) reject(W + ": paper", p, "must be an object {variant: [[t_s, N_p, s_m] or null, ...]}");
      if (plan.cases.size() != 1) reject(W + ": cases", plan.doc.at("cases"), "a study with paper values has one case");
      if (plan.variables.size() != 1 || !plan.doc.contains("rows"))
        reject(W + ": paper", p, "paper values go with rows and the design.variant variable only (Table 6's layout)");
      for (const json& v : var->values) {
        const std::string name = v.get<std::string>();
        if (!p.contains(name) || !p.at(name).is_array()) reject(W + ": paper." + name, nullptr, "required: one entry per row");
        const std::size_t rows = plan.doc.contains("rows") ? plan.doc.at("rows").size() : 0;
        if (p.at(name).size() != rows)
          reject(W + ": paper." + name, p.at(name).size(), "needs one entry per row (" + std::to_string(rows) + "), null where the paper has none");
        for (std::size_t i = 0; i < p.at(name).size(); ++i) {
          const json& e = p.at(name)[i];
          const std::string w = W + ": paper." + name + "[" + std::to_string(i) + "]";
          if (e.is_null()) continue;
          if (!e.is_array() || e.size() != 3) reject(w, e, "must be [t_s, N_p, s_m] or null");
          for (const json& x : e)
            if (!x.is_number() || !(x.get<double>() > 0)) reject(w, e, "values must be positive numbers");
        }
      }
    }
  }
  if (!plan.doc.contains("figure")) return;
  const json& f = plan.doc.at("figure");
  const std::string w = W + ": figure";
  if (plan.layout != "list") reject(w, f, "a figure study has layout \"list\" (its files share the study's name)");
  if (!f.is_object()) reject(w, f, "must be an object {x, y, curves, title, xlabel, ylabel, hlines}");
  only_keys(f, w, {"type", "x", "y", "z", "curves", "style", "color", "title", "xlabel", "ylabel", "zlabel", "hlines"});
  if (f.contains("color")) {
    const json& c = f.at("color");
    bool ok = c.is_string() && std::find(kFigureY.begin(), kFigureY.end(), c.get<std::string>()) != kFigureY.end();
    for (const StudyVariable& v : plan.variables)
      if (c.is_string() && v.key == c.get<std::string>() && (v.sampled || (!v.values.empty() && v.values.front().is_number()))) ok = true;
    if (!ok) reject(w + ".color", c, "must be a numeric variable of the study or an output (safety_distance_m, arming_time_s, revolutions_to_arm, safety_distance_calibers)");
  }
  const std::string type = f.value("type", std::string("curves"));
  if (f.contains("type") && (!f.at("type").is_string() || (type != "curves" && type != "map")))
    reject(w + ".type", f.at("type"), "must be \"curves\" or \"map\"");
  if (f.contains("style") && (!f.at("style").is_string() || (f.at("style") != "lines" && f.at("style") != "points" && f.at("style") != "linespoints")))
    reject(w + ".style", f.at("style"), "must be \"lines\", \"points\" or \"linespoints\"");
  if (type == "map") {
    // A map: exactly two numeric grid variables (x and y), one case, z an output.
    for (const char* k : {"x", "y"}) {
      if (!f.contains(k)) throw InputError(w + "." + k + ": value missing: required (a gridded variable key)");
      const json& v = f.at(k);
      bool ok = false;
      for (const StudyVariable& sv : plan.variables)
        if (v.is_string() && sv.key == v.get<std::string>() && !sv.sampled && !sv.values.empty() && sv.values.front().is_number()) ok = true;
      if (!ok) reject(w + "." + k, v, "must be the key of a numeric listed or gridded variable of the study");
    }
    if (f.at("x") == f.at("y")) reject(w + ".y", f.at("y"), "must differ from figure.x");
    if (plan.variables.size() != 2 || plan.doc.contains("rows") || plan.samples > 0)
      reject(w + ".type", f.at("type"), "a map needs a study of exactly its two gridded variables (no rows, no samples)");
    if (plan.cases.size() != 1) reject(w + ".type", f.at("type"), "a map needs exactly one case");
    if (f.contains("z")) {
      const json& z = f.at("z");
      if (!z.is_string() || std::find(kFigureY.begin(), kFigureY.end(), z.get<std::string>()) == kFigureY.end())
        reject(w + ".z", z, "must be safety_distance_m, arming_time_s, revolutions_to_arm or safety_distance_calibers");
    }
    for (const char* k : {"title", "xlabel", "ylabel", "zlabel"})
      if (f.contains(k) && !f.at(k).is_string()) reject(w + "." + k, f.at(k), "must be a string");
    return;
  }
  if (!f.contains("x")) throw InputError(w + ".x: value missing: required (a variable key)");
  const json& x = f.at("x");
  if (!x.is_string() || !is_variable(plan, x.get<std::string>())) reject(w + ".x", x, "must be the key of a numeric variable of the study");
  for (const StudyVariable& v : plan.variables)
    if (v.key == x.get<std::string>() && !v.sampled)
      for (const json& val : v.values)
        if (!val.is_number()) reject(w + ".x", x, "must be the key of a numeric variable of the study");
  if (f.contains("y")) {
    const json& y = f.at("y");
    bool ok = y.is_string();
    if (ok) ok = std::find(kFigureY.begin(), kFigureY.end(), y.get<std::string>()) != kFigureY.end();
    if (!ok) reject(w + ".y", y, "must be safety_distance_m, arming_time_s, revolutions_to_arm or safety_distance_calibers");
  }
  if (f.contains("curves")) {
    const json& c = f.at("curves");
    if (!c.is_array()) reject(w + ".curves", c, "must be an array of variable keys");
    for (const json& k : c)
      if (!k.is_string() || !is_variable(plan, k.get<std::string>())) reject(w + ".curves", k, "must be the key of a variable of the study");
  }
  for (const char* k : {"title", "xlabel", "ylabel"})
    if (f.contains(k) && !f.at(k).is_string()) reject(w + "." + k, f.at(k), "must be a string");
  if (f.contains("hlines")) {
    const json& h = f.at("hlines");
    if (!h.is_array()) reject(w + ".hlines", h, "must be an array of {y, label}");
    for (const json& e : h) {
      if (!e.is_object() || !e.contains("y") || !e.at("y").is_number() || (e.contains("label") && !e.at("label").is_string()))
        reject(w + ".hlines", e, "each entry must be {\"y\": number, \"label\": string}");
      only_keys(e, w + ".hlines[]", {"y", "label"});
    }
  }
}

std::vector<std::string> study_output_names(const StudyPlan& plan) {
  std::vector<std::string> names;
  if (plan.layout != "list") names = {plan.name + ".md", plan.name + ".csv"};
  if (plan.doc.contains("figure"))
    for (const char* ext : {".csv", ".dat", "_failed.dat", ".png", ".svg", ".png.gp", ".svg.gp", ".png.gp.err", ".svg.gp.err"})
      names.push_back(plan.name + ext);
  return names;
}

std::vector<std::string> write_study_outputs(const StudyPlan& plan, const std::vector<SimulationResult>& results,
                                             const std::string& out_dir) {
  std::vector<std::string> written;
  if (plan.layout == "designs") write_designs(plan, out_dir, written);
  if (plan.layout == "cases") write_cases(plan, results, out_dir, written);
  if (plan.layout == "variants") write_variants(plan, results, out_dir, written);
  if (plan.doc.contains("figure")) write_figure(plan, results, out_dir, written);
  return written;
}

}  // namespace sadfor::app
