// The hybrid simulation of one arming run (event-driven; see docs/model.md).
#pragma once

#include <atomic>
#include <exception>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/parameters.h"

namespace sadfor {

/// How a run ended (docs/model.md 9.4). Only Armed is a regular arming: the escapement regulated
/// the whole run, every tooth touched a working face and no tip entered a pallet solid.
enum class RunStatus {
  Armed,        ///< reached the arming angle, fully regulated
  Runaway,      ///< reached the arming angle after one or more tooth skips: early arming, a failure
  Stalled,      ///< friction holds the train
  ToothSkip,    ///< a tooth passed the pallet untouched (model.stop_on_tooth_skip: the run ends there)
  Jam,          ///< a demonstrated lock: a wedge, two teeth interfering, a tip driven into the pallet body
  Penetration,  ///< the contact invariant failed: a tip went deeper into a pallet solid than the tolerance
  EventLimit,
  TimeLimit,
};
const char* to_string(RunStatus s);
/// Every status, in the order of the enum (for parsers and per-status counts).
inline constexpr RunStatus kAllRunStatuses[] = {RunStatus::Armed,      RunStatus::Runaway,     RunStatus::Stalled,
                                                RunStatus::ToothSkip,  RunStatus::Jam,         RunStatus::Penetration,
                                                RunStatus::EventLimit, RunStatus::TimeLimit};

enum class Phase { EntranceCoupled, ExitCoupled, Free, EntranceEndCoupled, ExitEndCoupled };
const char* to_string(Phase p);

/// One row of the optional time history (SI units, angles in rad).
struct HistoryRow {
  double t_s, phi_rad, phidot_rad_s, psi_rad, psidot_rad_s, phi_cum_rad;
  double F12_N, F23_N, Pn_N;
  Phase phase;
  int tooth;
  double penetration_mm;  ///< deepest tip inside a pallet solid at this row (0 when none is)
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
  int tooth_skips = 0;              ///< teeth that left the pallet without touching a working face
  double first_skip_time_s = -1;    ///< when the first of them left (-1: none)
  int first_skip_cycle = -1;        ///< teeth that had passed regularly before it (-1: none)
  /// Contact invariant (docs/model.md 9.6): the deepest any tooth tip was inside a pallet solid at
  /// the step ends and events, and the tolerance beyond which the run ends as Penetration.
  double max_penetration_mm = 0;
  double penetration_tol_mm = 0;
  int end_face_impacts = 0;         ///< impacts on the end of an arm (corner contacts)
  /// Regulation margin (docs/model.md 9.7, eq. (R4)): the smallest engagement of a tooth with the
  /// pallet over the run, mm: at a catch on a working face the contact's distance along the face
  /// from the arm tip (> 0), at a strike on an arm's end minus the depth behind the working face
  /// (<= 0), at the first skip minus the tooth's closest approach to the arm it passed (<= 0; nothing
  /// after the first skip counts). Its tooth (signed run index), time and arm ("entrance" | "exit").
  /// Unset when no tooth was caught or skipped.
  std::optional<double> engagement_margin_mm;
  int engagement_margin_tooth = 0;
  double engagement_margin_time_s = 0;
  std::string engagement_margin_arm;
  /// Clearance to a double contact (eq. (R3)), mm: while a tooth is held on an arm, the smallest
  /// clearance of any other tooth from either arm's solid (<= 0 at a second contact, the lock of
  /// two teeth), sampled at step ends and events; its tooth, time and arm. Unset when never sampled.
  std::optional<double> double_contact_clearance_mm;
  int double_contact_clearance_tooth = 0;
  double double_contact_clearance_time_s = 0;
  std::string double_contact_clearance_arm;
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

/// Where the RK4 baseline (model.integrator "rk4") places an event that a guard's sign change
/// between two step ends shows (IntegratorSettings::Rk4Events): RootFind, the simulator's own (the
/// root on the RK4 step length); Linear (the zero of the guard's chord between the step ends) and
/// StepEnd (the step end itself, the paper's fixed-step program) exist for `sadfor bench` only.
/// With Linear and StepEnd a tip may overshoot a face by up to a step's travel before the impact
/// is seen, so the contact invariant's tolerance becomes 10 rk4_step b (at least the usual one).
enum class Rk4EventLocation { RootFind, Linear, StepEnd };

struct RunOptions {
  bool record_history = false;
  Rk4EventLocation rk4_events = Rk4EventLocation::RootFind;  ///< RK4 only, see Rk4EventLocation
  /// Cancellation: when set, the flag is read (relaxed) after every accepted integration step, and
  /// once it is true the run is abandoned by throwing SimulationCancelled. The caller owns the flag
  /// (an interrupt handler's, or a binding's) and keeps it alive for the run; nullptr: never cancelled.
  const std::atomic<bool>* cancel = nullptr;
  /// Polling: when set, called on the run's own thread after every kPollSteps-th accepted step,
  /// just before the cancel flag is read; it may set that flag. It lets a caller that must watch
  /// for something on its own thread (a binding: its interpreter's signals) run the simulation
  /// there. Must not throw; empty: never called.
  std::function<void()> poll;
  static constexpr long kPollSteps = 256;
};

/// Thrown by simulate() when RunOptions::cancel was set during the run. A cancelled run has no
/// result at all: it is not a physical outcome, so nothing can log, count or report it as one.
/// Not a std::runtime_error, so that no handler of the integrator's failures takes it for a jam.
class SimulationCancelled : public std::exception {
 public:
  const char* what() const noexcept override { return "simulation cancelled"; }
};

/// Runs one simulation. Never throws for physical outcomes; the input must be valid (validate()).
/// Throws SimulationCancelled when opt.cancel is set before the run ends.
SimulationResult simulate(const SimulationInput& in, const RunOptions& opt = {});

}  // namespace sadfor
