#include "uq/failure_mode.h"

namespace sadfor::uq {

const char* to_string(FailureMode m) {
  switch (m) {
    case FailureMode::None: return "none";
    case FailureMode::Early: return "early";
    case FailureMode::Dud: return "dud";
    case FailureMode::Late: return "late";
    case FailureMode::Invalid: return "invalid";
  }
  return "unknown";
}

FailureMode failure_mode(RunStatus status, double safety_distance_m, const ArmingWindow& window) {
  switch (status) {
    case RunStatus::Armed:
      if (safety_distance_m < window.min_m) return FailureMode::Early;
      if (window.max_m && safety_distance_m > *window.max_m) return FailureMode::Late;
      return FailureMode::None;
    case RunStatus::Runaway:
    case RunStatus::ToothSkip: return FailureMode::Early;
    case RunStatus::Stalled:
    case RunStatus::Jam:
    case RunStatus::EventLimit:
    case RunStatus::TimeLimit: return FailureMode::Dud;
    case RunStatus::Penetration: return FailureMode::Invalid;
  }
  return FailureMode::Invalid;
}

}  // namespace sadfor::uq
