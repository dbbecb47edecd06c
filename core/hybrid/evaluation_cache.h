// The right-hand side of a mode of the hybrid run and the run's memos of its evaluations of the
// dynamics (docs/model.md 11, "FSAL refresh"). The memos only save work: a memo is used where the
// evaluation it holds had exactly the inputs of the one asked for, so its bits are the same.
#pragma once

#include <algorithm>

#include "core/dynamics.h"
#include "core/integration/integrator.h"

namespace sadfor::hybrid {

/// Scale of the friction-energy state: y[4] = E_friction / (omega^2 * kEnergyScale), dimensionless.
constexpr double kEnergyScale = 1e-8;  // J s^2

/// The kinematics of a state in dimensionless time tau = omega t (rates divided by omega).
inline Kinematics kinematics_of(const State& y, double w) { return {y[0], y[1] * w, y[2], y[3] * w}; }

/// The state derivative (per omega) from an evaluation of the dynamics at y.
inline void state_rate(const Branch& br, double w, const State& y, const Dynamics& d, State& dy) {
  const double inv_w2 = 1.0 / (w * w);
  dy[0] = y[1];
  dy[1] = d.phidd * inv_w2;
  dy[2] = br.coupled ? d.dpsi * y[1] : y[3];
  dy[3] = d.psidd * inv_w2;
  dy[4] = -d.friction_power * inv_w2 / (w * kEnergyScale);
}

/// Right-hand side of one mode in tau. T_start: where the bearing-friction fixed point starts (see
/// evaluate_from; may be null).
inline Dynamics mode_rhs(const Model& m, const Branch& br, double w, const State& y, State& dy,
                         const double* T_start = nullptr) {
  Dynamics d = evaluate_from(m, br, kinematics_of(y, w), w, T_start);
  state_rate(br, w, y, d, dy);
  return d;
}

/// The last right-hand side a run's steps evaluated, with its inputs. DOPRI5's last stage of an
/// accepted step is its end point, which the observer is then called at: the observer reuses the
/// evaluation when the state and the branch are exactly those (so the forces are bit-identical)
/// instead of evaluating the same point again. One per run, never shared.
struct LastEvaluation {
  bool valid = false;
  State y{};
  Branch br;
  Dynamics d;
};

/// The run's last own evaluation of the dynamics at an event (the peak forces, a start direction,
/// the contact check after an impact), with everything it depended on: the state, the branch with
/// its mesh branch looked up at y, and the warm start of the fixed point. The restart's
/// first-same-as-last derivative is often that very evaluation (after a mesh hand-over the state and
/// the branch are unchanged; after an impact that keeps the contact, the check was made in the new
/// branch): equal inputs give the same bits, so it is taken from here. One per run, never shared.
struct EventEvaluation {
  bool valid = false;
  State y{};
  Branch br;
  bool warm = false;
  double T_start[4] = {};
  Dynamics d;
  /// Whether an evaluation at y in branch br (mesh branch frozen at y) started from T_start
  /// (null: the default start) would be this one.
  bool matches(const State& yy, const Branch& b, const double* Ts) const {
    if (!valid || !(yy == y) || !(b == br) || warm != (Ts != nullptr)) return false;
    return Ts == nullptr || std::equal(T_start, T_start + 4, Ts);
  }
};

/// The dynamics at y in branch br, the bearing friction warm-started from the run's last step
/// evaluation, recorded in `event` (the next restart's first derivative may be this evaluation).
Dynamics evaluate_at_event(const Model& m, const Branch& br, double w, const State& y, const LastEvaluation& last,
                           EventEvaluation& event);

/// The right-hand side with the mesh branch held for one step (see EventIntegrator::frozen): the
/// hand-overs and pitch points are discontinuities at known wheel angles, stopped at by guards.
struct FrozenRhs {
  const Model* m;
  Branch br;
  double w;
  LastEvaluation* last = nullptr;  ///< where each evaluation is recorded (may be null)
  const EventEvaluation* event = nullptr;  ///< the run's last evaluation at an event (may be null)
  /// The bearing-friction fixed point starts from the run's previous evaluation (its torques are
  /// those of a nearby state: the previous stage or step), a warm start kept per run, in the memo.
  void rhs(const State& y, State& dy, double) const {
    if (last == nullptr) {
      mode_rhs(*m, br, w, y, dy);
      return;
    }
    const double* Ts = last->valid ? last->d.T : nullptr;
    if (event != nullptr && event->matches(y, br, Ts)) {
      last->d = event->d;
      state_rate(br, w, y, last->d, dy);
    } else {
      evaluate_from(*m, br, kinematics_of(y, w), w, Ts, last->d);  // Ts may point into last->d
      state_rate(br, w, y, last->d, dy);
    }
    last->valid = true;
    last->y = y;
    last->br = br;
  }
};

}  // namespace sadfor::hybrid
