// Rendering of a simulation result: the JSON summary printed by `sadfor simulate` and the history
// and impact-log CSV files, written atomically so no partial file ever exists.
#pragma once

#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "core/parameters.h"
#include "core/simulator.h"
#include "io/safe_output.h"

namespace sadfor::app {

/// The summary object: status, message, arming_time_s, revolutions_to_arm, safety_distance_m,
/// safety_distance_calibers (only when in.launch.caliber_mm > 0), cycles, impacts, events, steps,
/// max_force_N {F12, F23, Pn} (N), energy {drive_work_J, kinetic_J, friction_loss_J, impact_loss_J,
/// balance_rel_error}, and input (input_to_json(in), the resolved input of the run).
nlohmann::json result_to_json(const SimulationResult& r, const SimulationInput& in);

/// The time history as CSV with header
/// t_s,phi_rad,phidot_rad_s,psi_rad,psidot_rad_s,phi_cum_rad,F12_N,F23_N,Pn_N,phase,tooth.
std::string history_csv(const SimulationResult& r);

/// The impact log as CSV with header
/// t_s,surface,tooth,vs_before_mps,vp_before_mps,vs_after_mps,vp_after_mps,energy_lost_J.
std::string impacts_csv(const SimulationResult& r);

/// The impact-log path that goes with a history path: h.csv -> h.impacts.csv (h -> h.impacts.csv).
std::string impacts_path_for(const std::string& history_path);

/// Writes history_csv to history_path and impacts_csv to impacts_path_for(history_path). Both are
/// complete before either is renamed into place. Throws OutputError.
void write_history_files(const std::string& history_path, const SimulationResult& r);

}  // namespace sadfor::app
