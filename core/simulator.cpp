#include "core/simulator.h"

#include "core/hybrid/hybrid_run.h"

namespace sadfor {

const char* to_string(RunStatus s) {
  switch (s) {
    case RunStatus::Armed: return "armed";
    case RunStatus::Runaway: return "runaway";
    case RunStatus::Stalled: return "stalled";
    case RunStatus::ToothSkip: return "tooth_skip";
    case RunStatus::Jam: return "jam";
    case RunStatus::Penetration: return "penetration";
    case RunStatus::EventLimit: return "event_limit";
    case RunStatus::TimeLimit: return "time_limit";
  }
  return "unknown";
}

const char* to_string(Phase p) {
  switch (p) {
    case Phase::EntranceCoupled: return "entrance_coupled";
    case Phase::ExitCoupled: return "exit_coupled";
    case Phase::Free: return "free";
    case Phase::EntranceEndCoupled: return "entrance_end_coupled";
    case Phase::ExitEndCoupled: return "exit_end_coupled";
  }
  return "unknown";
}

SimulationResult simulate(const SimulationInput& in, const RunOptions& opt) { return hybrid::run_hybrid(in, opt); }

}  // namespace sadfor
