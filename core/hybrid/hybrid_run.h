// The hybrid automaton of one arming run (docs/model.md 9): smooth modes integrated to their
// earliest guard crossing (core/hybrid/mode_system.h), and for each kind of event its reset
// handler, which sets the next mode's discrete state (the branch) and continuous state, or ends the
// run with its status.
#pragma once

#include "core/simulator.h"

namespace sadfor::hybrid {

/// One run; simulate() (core/simulator.h) is this.
SimulationResult run_hybrid(const SimulationInput& in, const RunOptions& opt);

}  // namespace sadfor::hybrid
