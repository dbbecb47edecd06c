// Tests of io/plausibility: each documented range admits its end points and rejects values beyond
// them naming the key, the work bound rejects step/revolution combinations whose worst case is too
// large, and every committed study and optimize file still passes.
#include <catch2/catch.hpp>

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "commands/optimize/optimize.h"
#include "commands/optimize/rbdo.h"
#include "commands/study/study.h"
#include "commands/uq/uq.h"
#include "io/config_json.h"
#include "io/plausibility.h"

using namespace sadfor;
using namespace sadfor::app;
using nlohmann::json;

namespace {

/// The default document with one dotted key set.
std::string check_with(const std::string& key, const json& value) {
  json doc = default_input_json();
  // c_mm is given together with the two angles, or not at all.
  if (key == "design.c_mm") doc["design"].update({{"alpha_en_deg", 42.7}, {"alpha_ex_deg", 30.3}});
  doc[json::json_pointer("/" + [&] {
    std::string p = key;
    for (char& c : p)
      if (c == '.') c = '/';
    return p;
  }())] = value;
  return check_plausibility(input_from_json(doc));
}

bool starts_with(const std::string& s, const std::string& p) { return s.rfind(p, 0) == 0; }

}  // namespace

TEST_CASE("plausibility: the default input passes") { CHECK(check_plausibility(input_from_json(default_input_json())).empty()); }

TEST_CASE("plausibility: every range admits its end points and rejects what lies beyond") {
  const json defaults = default_input_json();
  for (const PlausibleRange& r : plausible_ranges()) {
    std::string key = r.key;
    if (key == "materials.densities.*") key = "materials.densities.brass";
    INFO(key);
    const json::json_pointer ptr("/" + [&] {
      std::string p = key;
      for (char& c : p)
        if (c == '.') c = '/';
      return p;
    }());
    const bool integer = defaults.contains(ptr) && defaults.at(ptr).is_number_integer();
    if (integer) {
      CHECK(check_with(key, static_cast<long long>(r.min)).empty());
      CHECK(check_with(key, static_cast<long long>(r.max)).empty());
      CHECK(starts_with(check_with(key, static_cast<long long>(r.max) + 1), key + ": value "));
      if (r.min > 0) CHECK(starts_with(check_with(key, static_cast<long long>(r.min) - 1), key + ": value "));
    } else {
      // rk4_step and the tolerances at their ends may break the work bound instead; both name a key.
      const bool work = key == "model.rk4_step" || key == "model.rel_tol" || key == "model.max_revolutions";
      if (!work) CHECK(check_with(key, r.min).empty());
      CHECK(check_with(key, r.max).empty());
      CHECK(starts_with(check_with(key, r.max * 1.5 + 1e-300), key + ": value "));
      if (r.min > 0) CHECK(starts_with(check_with(key, r.min / 1.5), key + ": value "));
    }
  }
}

TEST_CASE("plausibility: overflowing launch and inertia values of the adversarial pass are rejected") {
  CHECK(starts_with(check_with("launch.spin_rpm", 1e200), "launch.spin_rpm: value 1e+200"));
  CHECK(starts_with(check_with("launch.spin_rpm", 4.9e-324), "launch.spin_rpm: value"));
  CHECK(starts_with(check_with("train.wheel_inertia_g_mm2", 1e300), "train.wheel_inertia_g_mm2: value 1e+300"));
  CHECK(starts_with(check_with("design.n_teeth", 2147483647), "design.n_teeth: value 2147483647"));
  CHECK(starts_with(check_with("design.n_teeth", 100000000), "design.n_teeth"));
}

TEST_CASE("plausibility: restitution above 0.7 needs a frictionless contact or the paper's law") {
  json doc = default_input_json();
  doc["model"]["restitution"] = 0.7;
  CHECK(check_plausibility(input_from_json(doc)).empty());
  doc["model"]["restitution"] = 0.8;
  CHECK(starts_with(check_plausibility(input_from_json(doc)), "model.restitution: value 0.8: must be at most 0.7 with friction (model.mu1 = 0.1)"));
  doc["model"]["mu1"] = 0.0;
  CHECK(check_plausibility(input_from_json(doc)).empty());
  doc["model"]["mu1"] = 0.1;
  doc["model"]["impact_law"] = "paper";
  CHECK(check_plausibility(input_from_json(doc)).empty());
}

TEST_CASE("plausibility: the work bound follows from the step and the time limit") {
  ModelOptions m;
  m.integrator = "rk4";
  m.rk4_step = 1e-3;
  m.max_revolutions = 2000;
  CHECK(worst_case_steps(m) == Approx(2 * M_PI * 2000 / 1e-3));
  json doc = default_input_json();
  doc["model"]["integrator"] = "rk4";
  doc["model"]["rk4_step"] = 1e-3;
  doc["model"]["max_revolutions"] = 10000;
  const std::string msg = check_plausibility(input_from_json(doc));
  CHECK(starts_with(msg, "model.rk4_step: value 0.001: with model.max_revolutions = 10000"));
  doc["model"]["max_revolutions"] = 3000;
  CHECK(check_plausibility(input_from_json(doc)).empty());
  // The adversarial pass's runs: 49 s, endless, > 20 s; now rejected before they start.
  doc = default_input_json();
  doc["model"]["integrator"] = "rk4";
  doc["model"]["rk4_step"] = 1e-5;
  CHECK(starts_with(check_plausibility(input_from_json(doc)), "model.rk4_step: value 1e-05"));
  doc["model"]["rk4_step"] = 1e-300;
  CHECK(starts_with(check_plausibility(input_from_json(doc)), "model.rk4_step"));
  doc = default_input_json();
  doc["model"]["rel_tol"] = 1e-20;
  doc["model"]["abs_tol"] = 1e-25;
  CHECK(starts_with(check_plausibility(input_from_json(doc)), "model.rel_tol"));
  doc = default_input_json();
  doc["model"]["rel_tol"] = 1e-12;
  doc["model"]["abs_tol"] = 1e-15;
  CHECK(check_plausibility(input_from_json(doc)).empty());
  doc["model"]["max_revolutions"] = 10000;
  CHECK(starts_with(check_plausibility(input_from_json(doc)), "model.rel_tol: value 1e-12: with model.max_revolutions = 10000"));
}

TEST_CASE("plausibility: every committed study and optimize file is inside the ranges") {
  namespace fs = std::filesystem;
  int files = 0;
  for (const auto& e : fs::directory_iterator(fs::path(SADFOR_SOURCE_DIR) / "studies")) {
    const std::string path = e.path().string();
    INFO(path);
    const json doc = read_input_file(path);
    // The three kinds of committed input: optimize files have a mode, uq files uncertain inputs
    // and a method, everything else is a study. Each loader checks every design against the ranges.
    // A reliability requirement's uncertain inputs are read by load_rbdo_options.
    if (doc.contains("mode")) CHECK_NOTHROW(load_rbdo_options(load_optimize_file(path)));
    else if (doc.contains("inputs") && doc.contains("method")) CHECK_NOTHROW(load_uq_options(path));
    else CHECK_NOTHROW(load_study_plan(path));
    ++files;
  }
  CHECK(files >= 11);
}

TEST_CASE("plausibility: every numeric key has its range, open or closed, and a spread is checked over it") {
  REQUIRE(key_range("design.b_mm"));
  CHECK(key_range("design.b_mm")->text() == "[0.5, 50] mm");
  CHECK(key_range("design.lambda_deg")->text() == "(60, 130) deg");
  CHECK(key_range("model.mu")->text() == "[0, 1)");
  CHECK(key_range("materials.densities.brass")->text() == "[0.1, 25] g/cm^3");
  CHECK_FALSE(key_range("materials.densities"));
  CHECK_FALSE(key_range("design.variant"));
  CHECK_FALSE(key_range("design.teeth_between"));
  CHECK(check_values_in_range("design.b_mm", 4.2, "low", 4.3, "high").empty());
  CHECK(check_values_in_range("design.b_mm", 999.9, "its 1e-09 quantile", 1000.1, "high") ==
        "reaches 999.9 at its 1e-09 quantile, outside design.b_mm's range [0.5, 50] mm (the plausible range, README \"Input "
        "document\"): every value it draws must be a valid input");
  CHECK(starts_with(check_values_in_range("design.lambda_deg", 94, "low", 130, "its support's upper end"),
                    "reaches 130 at its support's upper end, outside design.lambda_deg's range (60, 130) deg (the model's range"));
  CHECK(check_values_in_range("design.variant", -1e308, "low", 1e308, "high").empty());
}
