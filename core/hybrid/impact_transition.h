// The impact transition of the hybrid run (docs/model.md 7): which impact law a strike gets, the
// impact input at the struck contact, whether a Newton rebound is a flight the integrator resolves
// or the end of its rebound sequence, and the rebound count of the contact being struck. Pure
// functions and a small counter; the run applies the result to its state (HybridRun::on_impact).
#pragma once

#include <cmath>

#include "core/dynamics.h"
#include "core/escapement.h"
#include "core/impact.h"
#include "core/integration/integrator.h"
#include "core/parameters.h"
#include "core/rebound.h"

namespace sadfor::hybrid {

/// With RK4 a rebound flight must span this many fixed steps to be resolved (its guards are checked
/// at step ends only); a shorter one ends the rebound sequence like a flight below rest_gap.
constexpr double kRk4FlightSteps = 4.0;

/// The law a strike gets. Newton's and the energetic law rebound unless the impact is plastic (e_r =
/// 0 or the rebound limit reached); the paper's law keeps the contact whatever e_r is (coupled
/// motion follows at once).
struct ImpactLaw {
  bool paper = false;
  bool energetic = false;  ///< Stronge's energetic restitution instead of Newton's
  bool plastic = false;    ///< Newton's or the energetic law with e = 0
  double e = 0;            ///< the restitution the law is applied with
};
ImpactLaw impact_law_for(const ModelOptions& mo, int rebounds);

/// The impact of a law that rebounds (not the paper's), with the restitution ii.e:
/// resolve_impact_energetic for the energetic law, resolve_impact for Newton's.
ImpactOutput resolve_rebounding(const ImpactLaw& law, const ImpactInput& ii);

/// The impact input of tooth tip contact sc against surface s at state y (rates per omega, spin
/// rate w in rad/s); its restitution is left 0 (ImpactLaw::e).
ImpactInput impact_input(const Model& m, Surface s, const SurfaceContact& sc, const State& y, double w, double mu1);

/// Rebound sequences (docs/model.md 7): whether the flight f after a Newton rebound (gap rate
/// `rate` per omega b just after it) ends the sequence. A flight that rises less than rest_gap above
/// the face starts a Zeno sequence that accumulates within the event resolution (and, with RK4, a
/// flight shorter than kRk4FlightSteps steps cannot be resolved by its step-end checks): its limit
/// is the plastic impact. b: tip radius, m.
inline bool rebound_sequence_over(double rate, const ReboundFlight& f, double b, const ModelOptions& mo) {
  const bool rk4 = mo.integrator == "rk4";
  return !(rate > 0) ||
         (f.returns && (f.apex * b < mo.rest_gap_nm * 1e-9 || (rk4 && f.flight < kRk4FlightSteps * mo.rk4_step)));
}

/// Post-impact rates within round-off of zero (a sticking plastic impact stops both bodies) are
/// exactly zero, so that the direction of the next motion is decided by the forces, not by noise.
inline double snap_zero(double rate_per_omega) { return std::abs(rate_per_omega) < 1e-12 ? 0.0 : rate_per_omega; }

/// Rebounds in a row on one contact (surface and tooth): a strike on another contact starts a new
/// count, an impact that keeps the contact ends it.
class ReboundCount {
 public:
  void strike(Surface s, int tooth) {
    if (!(s == surface_ && tooth == tooth_)) count_ = 0;
    surface_ = s;
    tooth_ = tooth;
  }
  void rebounded() { ++count_; }
  void settled() { count_ = 0; }
  int count() const { return count_; }

 private:
  Surface surface_ = Surface::Entrance;
  int tooth_ = 0;
  int count_ = 0;
};

}  // namespace sadfor::hybrid
