#include "commands/paper/calibration.h"

#include <cmath>
#include <filesystem>
#include <functional>
#include <sstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "commands/paper/reproduce.h"
#include "commands/study/study.h"
#include "io/config_json.h"
#include "io/output.h"
#include "optimizer/golden_section.h"

namespace sadfor::app {

namespace {

using nlohmann::json;

using Fit = opt::GoldenSectionFit;
using opt::golden_section;

bool paper_value(const json& p, std::size_t i) { return i < p.size() && p[i].is_array(); }

}  // namespace

std::string run_calibrate(const std::string& studies_dir, const std::string& out_dir) {
  const std::string file = (std::filesystem::path(studies_dir) / "table6.json").string();
  const StudyPlan plan = load_study_plan(file);
  const std::size_t n_rows = plan.doc.at("rows").size();
  const json& p2 = plan.doc.at("paper").at("V2");
  const json& p3 = plan.doc.at("paper").at("V3");
  auto plastic = [&](std::size_t i) { return table6_input(plan, "V2", i).model.restitution == 0.0; };
  // A cell's input with the two calibrated fields set (the same fields the JSON keys
  // train.pallet_inertia_factor and materials.rotor_fixed_fraction map to).
  auto cell = [&](const std::string& variant, std::size_t i, double pallet_factor, double rotor_fraction) {
    SimulationInput in = table6_input(plan, variant, i);
    in.train.pallet_inertia_factor = pallet_factor;
    in.materials.rotor_fixed_fraction = rotor_fraction;
    return in;
  };
  const double rotor_default = table6_input(plan, "V2", 0).materials.rotor_fixed_fraction;

  // Step 1: pallet inertia factor on variant 2, e_r = 0.
  const double lo1 = 0.30, hi1 = 1.18;
  auto obj1 = [&](double k) {
    double sum = 0;
    int n = 0;
    for (std::size_t i = 0; i < n_rows; ++i) {
      if (!plastic(i) || !paper_value(p2, i)) continue;
      const SimulationResult r = simulate(cell("V2", i, k, rotor_default));
      const bool regular = r.status == RunStatus::Armed && r.tooth_skips == 0;
      const double e = regular ? std::log(r.arming_time_s / p2[i][0].get<double>()) : 1.0;
      sum += e * e;
      ++n;
    }
    return sum / n;
  };
  const Fit fit1 = golden_section(obj1, lo1, hi1, 1e-3);

  // Step 2: rotor fixed fraction on t(V3)/t(V2), with the fitted pallet factor.
  std::vector<std::size_t> used;
  std::vector<double> t2, ratio;
  for (std::size_t i = 0; i < n_rows; ++i) {
    if (!plastic(i) || !paper_value(p2, i) || !paper_value(p3, i)) continue;
    const SimulationResult r2 = simulate(cell("V2", i, fit1.x, rotor_default));
    if (r2.status != RunStatus::Armed || r2.tooth_skips > 0) continue;
    used.push_back(i);
    t2.push_back(r2.arming_time_s);
    ratio.push_back(p3[i][0].get<double>() / p2[i][0].get<double>());
  }
  const double lo2 = 0.0, hi2 = 0.95;
  auto obj2 = [&](double f) {
    double sum = 0;
    int n = 0;
    for (std::size_t k = 0; k < used.size(); ++k) {
      const SimulationResult r3 = simulate(cell("V3", used[k], fit1.x, f));
      const bool regular = r3.status == RunStatus::Armed && r3.tooth_skips == 0;
      const double e = regular ? std::log((r3.arming_time_s / t2[k]) / ratio[k]) : 1.0;
      sum += e * e;
      ++n;
    }
    return n > 0 ? sum / n : 1e300;
  };
  const Fit fit2 = golden_section(obj2, lo2, hi2, 1e-3);

  const json out = {
      {"parameters",
       {{{"key", "train.pallet_inertia_factor"},
         {"value", fit1.x},
         {"bounds", {lo1, hi1}},
         {"data", "t of the variant-2 rows with e_r = 0 of Table 6 (studies/table6.json)"},
         {"rms_log_error", std::sqrt(fit1.objective)},
         {"objective_evaluations", fit1.evaluations}},
        {{"key", "materials.rotor_fixed_fraction"},
         {"value", fit2.x},
         {"bounds", {lo2, hi2}},
         {"data", "ratios t(V3)/t(V2) of the e_r = 0 rows of Table 6 where both have paper values and the variant-2 run arms without tooth skips"},
         {"rows_used", used.size()},
         {"rms_log_error", std::sqrt(fit2.objective)},
         {"objective_evaluations", fit2.evaluations}}}},
      {"command", "build/sadfor calibrate --studies studies --out results"}};
  std::filesystem::create_directories(out_dir);
  write_file_atomically((std::filesystem::path(out_dir) / "calibration.json").string(), out.dump(2) + "\n");
  std::ostringstream summary;
  summary << "train.pallet_inertia_factor = " << fit1.x << " (bounds [" << lo1 << ", " << hi1
            << "], rms log error of t " << std::sqrt(fit1.objective) << ")\n"
            << "materials.rotor_fixed_fraction = " << fit2.x << " (bounds [" << lo2 << ", " << hi2
            << "], rms log error of t(V3)/t(V2) " << std::sqrt(fit2.objective) << " over " << used.size() << " rows)\n";
  return summary.str();
}

}  // namespace sadfor::app
