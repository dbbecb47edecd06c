#include "app/calibration.h"

#include <cmath>
#include <filesystem>
#include <iostream>
#include <vector>

#include <nlohmann/json.hpp>

#include "app/config_json.h"
#include "app/output.h"
#include "app/reproduce.h"

namespace sadfor::app {

namespace {

using nlohmann::json;

struct RatioData {
  std::vector<std::size_t> rows;
  std::vector<double> paper_ratio, t_v2;
};

}  // namespace

int run_calibrate(const std::string& studies_dir, const std::string& out_dir) {
  const std::string file = (std::filesystem::path(studies_dir) / "table6.json").string();
  const json study = read_input_file(file);
  const json& p2 = study.at("paper").at("V2");
  const json& p3 = study.at("paper").at("V3");
  RatioData d;
  // Variant 2 does not depend on the parameter (its rotor is the reference material): run it once.
  for (std::size_t i = 0; i < study.at("rows").size(); ++i) {
    if (!p2[i].is_array() || !p3[i].is_array()) continue;
    const SimulationResult r2 = simulate(study_row_input(study, i, "V2", file));
    if (r2.status != RunStatus::Armed) continue;
    d.rows.push_back(i);
    d.paper_ratio.push_back(p3[i][0].get<double>() / p2[i][0].get<double>());
    d.t_v2.push_back(r2.arming_time_s);
  }
  auto objective = [&](double f) {
    json over = {{"materials", {{"rotor_fixed_fraction", f}}}};
    double sum = 0;
    int n = 0;
    for (std::size_t k = 0; k < d.rows.size(); ++k) {
      const SimulationResult r3 = simulate(study_row_input(study, d.rows[k], "V3", file, over));
      if (r3.status != RunStatus::Armed) continue;
      const double e = std::log((r3.arming_time_s / d.t_v2[k]) / d.paper_ratio[k]);
      sum += e * e;
      ++n;
    }
    return n > 0 ? sum / n : 1e300;
  };
  // Golden-section search on [lo, hi]; the objective is unimodal in f over the bounds (checked on a
  // coarse scan in docs/model.md).
  const double lo0 = 0.0, hi0 = 0.95;
  const double gr = (std::sqrt(5.0) - 1.0) / 2.0;
  double a = lo0, b = hi0, x1 = b - gr * (b - a), x2 = a + gr * (b - a);
  double f1 = objective(x1), f2 = objective(x2);
  int evals = 2;
  while (b - a > 1e-3) {
    if (f1 < f2) {
      b = x2;
      x2 = x1;
      f2 = f1;
      x1 = b - gr * (b - a);
      f1 = objective(x1);
    } else {
      a = x1;
      x1 = x2;
      f1 = f2;
      x2 = a + gr * (b - a);
      f2 = objective(x2);
    }
    ++evals;
  }
  const double best = 0.5 * (a + b);
  const double rms = std::sqrt(objective(best));
  json out = {{"parameter", "materials.rotor_fixed_fraction"},
              {"value", best},
              {"bounds", {lo0, hi0}},
              {"data", "ratio t(V3)/t(V2) of Table 6, rows with paper values for both variants and both model runs armed"},
              {"rows_used", d.rows.size()},
              {"rms_log_ratio_error", rms},
              {"objective_evaluations", evals + 1},
              {"command", "build/sadfor calibrate --studies studies --out results"}};
  std::filesystem::create_directories(out_dir);
  write_file_atomically((std::filesystem::path(out_dir) / "calibration.json").string(), out.dump(2) + "\n");
  std::cout << "materials.rotor_fixed_fraction = " << best << " (bounds [" << lo0 << ", " << hi0 << "], rms log error of t(V3)/t(V2) "
            << rms << " over " << d.rows.size() << " rows)\n";
  return 0;
}

}  // namespace sadfor::app
