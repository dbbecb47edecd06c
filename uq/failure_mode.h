// The failure mode of one run against an arming window [min, max] of safety distance. Early
// arming is the dangerous failure; a dud (the fuze never arms) the other; a run the model could
// not carry out is neither and is counted apart. Every output that counts failures (uq, the
// reliability requirement of optimize, the study requirement) classifies a run here, so that a
// stall is never counted as early arming and a runaway never as a regular arming.
#pragma once

#include <optional>

#include "core/simulator.h"

namespace sadfor::uq {

enum class FailureMode {
  None,     ///< a regular arming inside the window
  Early,    ///< the escapement failed (runaway, tooth skip: whatever its s), or a regular arming below min
  Dud,      ///< never arms: stalled, jam, event or time limit
  Late,     ///< a regular arming beyond max
  Invalid,  ///< the model failed (penetration) or the sampled input was refused (invalid_input)
};
const char* to_string(FailureMode m);

/// Safety distances bounding a regular arming, m. No max: no upper limit.
struct ArmingWindow {
  double min_m = 0;
  std::optional<double> max_m;
};

/// Classifies a run that was simulated. safety_distance_m is the run's own s (a runaway's too).
/// s == min_m is inside the window, as is s == max_m.
FailureMode failure_mode(RunStatus status, double safety_distance_m, const ArmingWindow& window);

/// True for the failure modes, false for None.
constexpr bool is_failure(FailureMode m) { return m != FailureMode::None; }

}  // namespace sadfor::uq
