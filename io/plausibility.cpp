#include "io/plausibility.h"

#include <charconv>
#include <cmath>

#include <nlohmann/json.hpp>

#include "io/config_json.h"
#include "io/key_path.h"
#include "io/text_format.h"

namespace sadfor::app {

namespace {

std::string format_bound(double v) {
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 3);
  return std::string(buf, res.ptr);
}

}  // namespace

const std::vector<PlausibleRange>& plausible_ranges() {
  // Around the paper's 76 mm clockwork (parts of a few mm, grams, g mm^2) with two to three orders of
  // magnitude either way; the angles, friction and restitution coefficients, phases and fractions
  // already have their natural ranges in sadfor::validate.
  static const std::vector<PlausibleRange> ranges = {
      {"design.a_mm", 1, 50, "mm"},
      {"design.b_mm", 0.5, 50, "mm"},
      {"design.L_prime_mm", 0.1, 20, "mm"},
      {"design.c_mm", 0.1, 50, "mm"},
      {"design.c_deviation_mm", -1, 1, "mm"},
      {"design.alpha_en_deviation_deg", -10, 10, "deg"},
      {"design.alpha_ex_deviation_deg", -10, 10, "deg"},
      {"design.n_teeth", 6, 200, ""},
      {"design.face_length_en_mm", 0.01, 20, "mm"},
      {"design.face_length_ex_mm", 0.01, 20, "mm"},
      {"train.rotor_mass_g", 1e-3, 1000, "g"},
      {"train.gear2_mass_g", 1e-3, 1000, "g"},
      {"train.wheel_mass_g", 1e-3, 1000, "g"},
      {"train.pallet_mass_g", 1e-3, 1000, "g"},
      {"train.rotor_inertia_g_mm2", 1e-4, 1e5, "g mm^2"},
      {"train.gear2_inertia_g_mm2", 1e-4, 1e5, "g mm^2"},
      {"train.wheel_inertia_g_mm2", 1e-4, 1e5, "g mm^2"},
      {"train.pallet_inertia_g_mm2", 1e-4, 1e5, "g mm^2"},
      {"train.rotor_com_mm", 0.01, 50, "mm"},
      {"train.rho1_mm", 0.01, 10, "mm"},
      {"train.rho2_mm", 0.01, 10, "mm"},
      {"train.rho3_mm", 0.01, 10, "mm"},
      {"train.rho_p_mm", 0.01, 10, "mm"},
      {"train.pallet_com_mm", 0, 20, "mm"},
      {"train.N_G1", 3, 500, ""},
      {"train.N_P2", 3, 500, ""},
      {"train.N_G2", 3, 500, ""},
      {"train.N_P3", 3, 500, ""},
      {"train.R_P1_mm", 0.05, 100, "mm"},
      {"train.r_p2_mm", 0.05, 100, "mm"},
      {"train.R_b1_mm", 0.05, 100, "mm"},
      {"train.r_b2_mm", 0.05, 100, "mm"},
      {"train.R_o1_mm", 0.05, 100, "mm"},
      {"train.r_o2_mm", 0.05, 100, "mm"},
      {"train.R_P2_mm", 0.05, 100, "mm"},
      {"train.r_p3_mm", 0.05, 100, "mm"},
      {"train.R_b2_mm", 0.05, 100, "mm"},
      {"train.r_b3_mm", 0.05, 100, "mm"},
      {"train.R_o2_mm", 0.05, 100, "mm"},
      {"train.r_o3_mm", 0.05, 100, "mm"},
      {"train.R1_mm", 0.01, 200, "mm"},
      {"train.R2_mm", 0.01, 200, "mm"},
      {"train.R3_mm", 0.01, 200, "mm"},
      {"train.R4_mm", 0.01, 200, "mm"},
      {"materials.densities.*", 0.1, 25, "g/cm^3"},
      {"model.rel_tol", 1e-12, 1e-2, ""},
      {"model.abs_tol", 1e-15, 1e-2, ""},
      {"model.rk4_step", 1e-3, 0.1, ""},
      {"model.rest_gap_nm", 1e-3, 1e3, "nm"},
      {"model.max_rebounds", 0, 1000, ""},
      {"model.max_events", 1, kMaxEvents, ""},
      {"model.max_revolutions", 1e-3, 10000, "rev"},
      {"launch.spin_rpm", 100, 100000, "rpm"},
      {"launch.muzzle_velocity_mps", 1, 3000, "m/s"},
      {"launch.caliber_mm", 0, 1000, "mm"},
  };
  return ranges;
}

namespace {

/// The model's own ranges of the keys plausible_ranges() leaves to sadfor::validate
/// (core/parameters.cpp), as docs/input.md lists them.
const std::vector<std::pair<const char*, KeyRange>>& model_ranges() {
  static const std::string kSource = "the model's range, docs/input.md";
  static const std::vector<std::pair<const char*, KeyRange>> ranges = {
      {"design.lambda_deg", {60, 130, true, true, "deg", kSource}},
      {"design.alpha_en_deg", {0, 90, true, true, "deg", kSource}},
      {"design.alpha_ex_deg", {0, 90, true, true, "deg", kSource}},
      {"design.phi_start_deg", {90, 180, true, true, "deg", kSource}},
      {"train.phi_C_deg", {-180, 0, true, true, "deg", kSource}},
      {"train.working_angle_deg", {0, 180, true, true, "deg", kSource}},
      {"train.pallet_inertia_factor", {0, 2, true, false, "", kSource}},
      {"train.pallet_com_angle_deg", {-360, 360, false, false, "deg", kSource}},
      {"train.mesh1_phase", {0, 1, false, true, "", kSource}},
      {"train.mesh2_phase", {0, 1, false, true, "", kSource}},
      {"materials.rotor_fixed_fraction", {0, 1, false, false, "", kSource}},
      {"model.restitution", {0, 1, false, false, "", kSource}},
      {"model.mu", {0, 1, false, true, "", kSource}},
      {"model.mu1", {0, 1, false, true, "", kSource}},
  };
  return ranges;
}

}  // namespace

std::string KeyRange::text() const {
  return std::string(min_open ? "(" : "[") + shortest(min) + ", " + shortest(max) + (max_open ? ")" : "]") + (unit.empty() ? "" : " " + unit);
}

std::optional<KeyRange> key_range(const std::string& key) {
  for (const auto& [k, r] : model_ranges())
    if (key == k) return r;
  for (const PlausibleRange& r : plausible_ranges()) {
    const std::string k = r.key;
    const bool group = k.size() > 2 && k.compare(k.size() - 2, 2, ".*") == 0;
    const bool match = group ? key.size() > k.size() - 1 && key.compare(0, k.size() - 1, k, 0, k.size() - 1) == 0 &&
                                   key.find('.', k.size() - 1) == std::string::npos
                             : key == k;
    if (match) return KeyRange{r.min, r.max, false, false, r.unit, "the plausible range, README \"Input document\""};
  }
  return std::nullopt;
}

std::string check_values_in_range(const std::string& key, double lowest, const std::string& where_low, double highest,
                                  const std::string& where_high) {
  const std::optional<KeyRange> range = key_range(key);
  if (!range) return "";
  const auto outside = [&](double v, const std::string& where) {
    return "reaches " + formatted("%.6g", v) + " at " + where + ", outside " + key + "'s range " + range->text() + " (" + range->source +
           "): every value it draws must be a valid input";
  };
  if (!range->contains(lowest)) return outside(lowest, where_low);
  if (!range->contains(highest)) return outside(highest, where_high);
  return "";
}

double dopri_steps_per_revolution(double rel_tol) { return 2.6e3 * std::pow(rel_tol / 1e-12, -0.2); }

double worst_case_steps(const ModelOptions& m) {
  if (m.integrator == "rk4") return 2.0 * M_PI * m.max_revolutions / m.rk4_step;
  return m.max_revolutions * dopri_steps_per_revolution(m.rel_tol);
}

std::string check_plausibility(const SimulationInput& in) {
  const nlohmann::json doc = input_to_json(in);
  auto out_of_range = [](const std::string& key, double v, const PlausibleRange& r) {
    return key + ": value " + shortest(v) + ": must be in [" + shortest(r.min) + ", " + shortest(r.max) + "]" +
           (r.unit[0] ? std::string(" ") + r.unit : std::string()) + " (the plausible range, README \"Input document\")";
  };
  for (const PlausibleRange& r : plausible_ranges()) {
    const std::string key = r.key;
    if (key.size() > 2 && key.compare(key.size() - 2, 2, ".*") == 0) {
      const nlohmann::json* group = find_key_path(doc, key.substr(0, key.size() - 2));
      if (group == nullptr) continue;
      for (const auto& [name, value] : group->items()) {
        const double v = value.get<double>();
        if (!(v >= r.min && v <= r.max)) return out_of_range(key.substr(0, key.size() - 1) + name, v, r);
      }
      continue;
    }
    const nlohmann::json* value = find_key_path(doc, key);
    if (value == nullptr || !value->is_number()) continue;
    const double v = value->get<double>();
    if (!(v >= r.min && v <= r.max)) return out_of_range(key, v, r);
  }
  const ModelOptions& m = in.model;
  if (m.impact_law == "newton" && m.mu1 > 0 && m.restitution > kMaxRestitutionWithFriction)
    return "model.restitution: value " + shortest(m.restitution) + ": must be at most " + shortest(kMaxRestitutionWithFriction) +
           " with friction (model.mu1 = " + shortest(m.mu1) +
           ") under the newton impact law: above that, Newton restitution with Coulomb friction can create energy in an "
           "impact (docs/model.md 15)";
  const double steps = worst_case_steps(m);
  if (m.integrator == "rk4" && steps > kMaxRk4Steps)
    return "model.rk4_step: value " + shortest(m.rk4_step) + ": with model.max_revolutions = " + shortest(m.max_revolutions) +
           " the run may take 2 pi max_revolutions / rk4_step = " + format_bound(steps) + " RK4 steps; at most " +
           format_bound(kMaxRk4Steps) + " are allowed (raise model.rk4_step or lower model.max_revolutions)";
  if (m.integrator != "rk4" && steps > kMaxDopriSteps)
    return "model.rel_tol: value " + shortest(m.rel_tol) + ": with model.max_revolutions = " + shortest(m.max_revolutions) +
           " the run may take about " + format_bound(steps) + " DOPRI5 steps; at most " + format_bound(kMaxDopriSteps) +
           " are allowed (raise model.rel_tol or lower model.max_revolutions)";
  return "";
}

}  // namespace sadfor::app
