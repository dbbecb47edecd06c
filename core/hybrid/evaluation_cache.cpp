// The run's evaluation of the dynamics at events, recorded for the restart that may reuse it.
#include "core/hybrid/evaluation_cache.h"

namespace sadfor::hybrid {

Dynamics evaluate_at_event(const Model& m, const Branch& br, double w, const State& y, const LastEvaluation& last,
                           EventEvaluation& e) {
  const double* Ts = last.valid ? last.d.T : nullptr;
  evaluate_from(m, br, kinematics_of(y, w), w, Ts, e.d);
  e.y = y;
  e.br = br;
  freeze_mesh_branch(m, e.br, y[0]);  // what evaluate looked up, as FrozenRhs holds it
  // A branch frozen elsewhere was evaluated with its own mesh branch: recorded only if that is y's.
  e.valid = !br.mesh_frozen || e.br == br;
  e.warm = Ts != nullptr;
  if (Ts != nullptr) std::copy(Ts, Ts + 4, e.T_start);
  return e.d;
}

}  // namespace sadfor::hybrid
