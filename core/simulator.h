// The hybrid simulation of one arming run (event-driven; see docs/model.md).
#pragma once

#include <string>
#include <vector>

#include "core/parameters.h"

namespace sadfor {

enum class RunStatus { Armed, Stalled, ToothSkip, Jam, EventLimit, TimeLimit };
const char* to_string(RunStatus s);

enum class Phase { EntranceCoupled, ExitCoupled, Free };
const char* to_string(Phase p);

/// One row of the optional time history (SI units, angles in rad).
struct HistoryRow {
  double t_s, phi_rad, phidot_rad_s, psi_rad, psidot_rad_s, phi_cum_rad;
  double F12_N, F23_N, Pn_N;
  Phase phase;
  int tooth;
};

/// One impact of the log.
struct ImpactRecord {
  double t_s;
  std::string surface;  ///< "entrance" | "exit"
  int tooth;
  /// Normal velocities of the contact points along the surface normal (-sin theta, cos theta):
  /// VS = A phidot (wheel), VP = D psidot (pallet); equal after a plastic impact.
  double vs_before_mps, vp_before_mps, vs_after_mps, vp_after_mps;
  double energy_lost_J;
};

struct EnergyLedger {
  double drive_work_J = 0, kinetic_J = 0, friction_loss_J = 0, impact_loss_J = 0, balance_rel_error = 0;
};

struct SimulationResult {
  RunStatus status = RunStatus::TimeLimit;
  std::string message;
  double arming_time_s = 0;         ///< time at which the cumulative wheel angle reached PHICUTD (or end time)
  double revolutions_to_arm = 0;    ///< projectile revolutions N_p = t*n/60
  double safety_distance_m = 0;     ///< s = v0 * t
  double safety_distance_calibers = 0;  ///< s / caliber, 0 when no caliber given
  int cycles = 0;                   ///< full pallet cycles (teeth passed)
  int impacts = 0;
  int tooth_skips = 0;              ///< teeth that left the pallet without touching a surface
  int events = 0;
  int steps = 0;                    ///< accepted integrator steps
  int rejected_steps = 0;           ///< rejected DOPRI5 trial steps
  long rhs_evals = 0;               ///< evaluations of the right-hand side
  double max_F12_N = 0, max_F23_N = 0, max_Pn_N = 0;
  double final_phi_cum_deg = 0;
  EnergyLedger energy;
  std::vector<HistoryRow> history;    ///< filled only when requested
  std::vector<ImpactRecord> impact_log;  ///< filled only when requested
};

struct RunOptions {
  bool record_history = false;
};

/// Runs one simulation. Never throws for physical outcomes; the input must be valid (validate()).
SimulationResult simulate(const SimulationInput& in, const RunOptions& opt = {});

}  // namespace sadfor
