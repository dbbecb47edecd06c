#include "io/output.h"

#include <filesystem>
#include <optional>

#include "core/escapement.h"
#include "io/config_json.h"
#include "io/text_format.h"

namespace sadfor::app {

using nlohmann::json;

namespace {

/// Shortest round-trip decimal form: CSV files stay compact and lose nothing.
void append_number(std::string& out, double v) { out += shortest(v); }

void append_number(std::string& out, int v) { out += std::to_string(v); }

}  // namespace

json result_to_json(const SimulationResult& r, const SimulationInput& in) {
  json out = json::object();
  out["status"] = to_string(r.status);
  out["message"] = r.message;
  out["arming_time_s"] = r.arming_time_s;
  out["revolutions_to_arm"] = r.revolutions_to_arm;
  out["safety_distance_m"] = r.safety_distance_m;
  if (in.launch.caliber_mm > 0) out["safety_distance_calibers"] = r.safety_distance_calibers;
  out["cycles"] = r.cycles;
  out["impacts"] = r.impacts;
  out["tooth_skips"] = r.tooth_skips;
  if (r.tooth_skips > 0) out["first_skip"] = {{"t_s", r.first_skip_time_s}, {"after_cycles", r.first_skip_cycle}};
  out["end_face_impacts"] = r.end_face_impacts;
  // The regulation margin (docs/model.md 9.7): null, not 0, for a run that caught no tooth.
  const auto margin = [&out](const std::string& name, const std::optional<double>& mm, int tooth, double t_s,
                             const std::string& arm) {
    out[name + "_mm"] = mm ? json(*mm) : json(nullptr);
    out[name + "_tooth"] = mm ? json(tooth) : json(nullptr);
    out[name + "_time_s"] = mm ? json(t_s) : json(nullptr);
    out[name + "_arm"] = mm ? json(arm) : json(nullptr);
  };
  margin("engagement_margin", r.engagement_margin_mm, r.engagement_margin_tooth, r.engagement_margin_time_s,
         r.engagement_margin_arm);
  margin("double_contact_clearance", r.double_contact_clearance_mm, r.double_contact_clearance_tooth,
         r.double_contact_clearance_time_s, r.double_contact_clearance_arm);
  out["max_penetration_mm"] = r.max_penetration_mm;
  out["penetration_tol_mm"] = r.penetration_tol_mm;
  out["events"] = r.events;
  out["steps"] = r.steps;
  out["rejected_steps"] = r.rejected_steps;
  out["rhs_evals"] = r.rhs_evals;
  out["max_force_N"] = {{"F12", r.max_F12_N}, {"F23", r.max_F23_N}, {"Pn", r.max_Pn_N}};
  out["energy"] = {{"drive_work_J", r.energy.drive_work_J},
                   {"kinetic_J", r.energy.kinetic_J},
                   {"friction_loss_J", r.energy.friction_loss_J},
                   {"impact_loss_J", r.energy.impact_loss_J},
                   {"balance_rel_error", r.energy.balance_rel_error}};
  // What the input left to the model: the pallet (constructed from lambda and L', or as given) and
  // NT, so that a designer sees the geometry that was simulated.
  const ResolvedPallet pal = resolved_pallet(in);
  out["geometry"] = {{"c_mm", pal.c_mm},
                     {"alpha_en_deg", pal.alpha_en_deg},
                     {"alpha_ex_deg", pal.alpha_ex_deg},
                     {"pallet", pal.constructed ? "constructed" : "given"},
                     {"teeth_between", make_escapement(in.design).teeth_between}};
  out["input"] = input_to_json(in);
  return out;
}

std::string history_csv(const SimulationResult& r) {
  std::string out = "t_s,phi_rad,phidot_rad_s,psi_rad,psidot_rad_s,phi_cum_rad,F12_N,F23_N,Pn_N,phase,tooth,penetration_mm\n";
  for (const HistoryRow& h : r.history) {
    for (const double v : {h.t_s, h.phi_rad, h.phidot_rad_s, h.psi_rad, h.psidot_rad_s, h.phi_cum_rad, h.F12_N,
                           h.F23_N, h.Pn_N}) {
      append_number(out, v);
      out += ',';
    }
    out += to_string(h.phase);
    out += ',';
    append_number(out, h.tooth);
    out += ',';
    append_number(out, h.penetration_mm);
    out += '\n';
  }
  return out;
}

std::string impacts_csv(const SimulationResult& r) {
  std::string out = "t_s,surface,tooth,vs_before_mps,vp_before_mps,vs_after_mps,vp_after_mps,energy_lost_J\n";
  for (const ImpactRecord& i : r.impact_log) {
    append_number(out, i.t_s);
    out += ',' + i.surface + ',';
    append_number(out, i.tooth);
    for (const double v : {i.vs_before_mps, i.vp_before_mps, i.vs_after_mps, i.vp_after_mps, i.energy_lost_J}) {
      out += ',';
      append_number(out, v);
    }
    out += '\n';
  }
  return out;
}

std::string impacts_path_for(const std::string& history_path) {
  std::filesystem::path p(history_path);
  p.replace_extension(".impacts.csv");
  return p.string();
}

void write_history_files(const std::string& history_path, const SimulationResult& r) {
  const std::string impacts_path = impacts_path_for(history_path);
  StagedFile history(history_path);
  history.write(history_csv(r));
  StagedFile impacts(impacts_path);
  impacts.write(impacts_csv(r));
  impacts.commit();
  history.commit();
}

}  // namespace sadfor::app
