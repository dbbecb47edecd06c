// The contact invariant of a run (docs/model.md 9.6): no tooth tip may be deeper inside a pallet
// solid than a tolerance at any step end or event. The depth of each candidate tooth is the
// negated Penetration guard of its arm; a run keeps the deepest depth seen and the first sample
// beyond the tolerance, after which it ends as a penetration.
#pragma once

#include <algorithm>
#include <string>

#include "core/hybrid/engagement_margin.h"
#include "core/hybrid/mode_system.h"
#include "core/parameters.h"
#include "core/simulator.h"

namespace sadfor::hybrid {

/// The tolerance (m) for tip radius b (m). Legitimate depths are those of located events (the event
/// time is on the post-crossing side of a 1e-13 bracket, so about 1e-13 b); anything beyond 100
/// times the integrator's tolerances (within [1e-9, 1e-6] b) is a contact the event detection lost.
/// The bench's weaker RK4 event locations see a crossing only at the step end after it
/// (Rk4EventLocation): then at least 10 RK4 steps of tip travel.
double penetration_tolerance(double b, const ModelOptions& mo, Rk4EventLocation rk4_events);

/// The first sample beyond the tolerance.
struct Violation {
  double tau = 0;  ///< dimensionless time omega t
  double depth_m = 0;
  int tooth = 0;
  Surface arm = Surface::Entrance;
};

class ContactInvariant {
 public:
  ContactInvariant() = default;
  explicit ContactInvariant(double tolerance_m) : tolerance_m_(tolerance_m) {}

  /// One sample: the deepest tip (depth_m >= 0) at time tau, its tooth and arm.
  void record(double tau, double depth_m, int tooth, Surface arm) {
    max_depth_mm_ = std::max(max_depth_mm_, depth_m * 1e3);
    if (depth_m > tolerance_m_ && !violated_) {
      violated_ = true;
      first_ = Violation{tau, depth_m, tooth, arm};
    }
  }

  double tolerance_m() const { return tolerance_m_; }
  double max_depth_mm() const { return max_depth_mm_; }
  bool violated() const { return violated_; }
  const Violation& violation() const { return first_; }
  /// The run's message for the violation (n_teeth for the tooth's name, w the spin rate, rad/s).
  std::string message(int n_teeth, double w) const;

 private:
  double tolerance_m_ = 0;
  double max_depth_mm_ = 0;
  bool violated_ = false;
  Violation first_;
};

/// Deepest tip inside a pallet solid at y (m; 0 when none is), with its tooth and arm: every tooth
/// in the candidate sectors against both arms' solids, evaluated with probe (its model, branch, spin
/// rate and tooth tables set; its guard table is not used). Where memo holds the last full guard
/// evaluation at y of the mode `current` (may be null), a tooth that is one of current's Penetration
/// guards takes that value (the same function of the same inputs). Every tooth's clearance is also
/// handed to margin (may be null) as its sample at time t_s (s), the regulation margin's (9.7).
double deepest_penetration(const ModeSystem& probe, const ModeSystem* current, const GuardMemo& memo, const State& y,
                           int& tooth, Surface& arm, EngagementMargin* margin = nullptr, double t_s = 0);

}  // namespace sadfor::hybrid
