// Rebound flights of a Newton impact and the end of a rebound sequence (docs/model.md 7, "Rebound
// sequences"). Pure functions; the simulator decides with them whether a rebound is a flight the
// integrator resolves or the start of a Zeno sequence that is over within the event resolution.
#pragma once

namespace sadfor {

/// Flight of a contact after a rebound. Over the (short) flight the gap is modelled as
/// gap(t) = v t + a t^2 / 2, with v > 0 the gap rate just after the impact and a the gap
/// acceleration of free motion there (docs/model.md (E6)). Units are the caller's: the simulator
/// uses gap / b and tau = omega t.
struct ReboundFlight {
  bool returns = false;      ///< a < 0 and v > 0: the forces close the gap again
  double flight = 0;         ///< time to the next impact, 2 v / |a| (+inf when it does not return)
  double apex_time = 0;      ///< time of the largest gap, v / |a|
  double apex = 0;           ///< the largest gap, v^2 / (2 |a|)
  /// Duration of the whole Zeno sequence the flight starts under restitution e < 1: the flights
  /// shrink by e each impact, so they sum to flight / (1 - e) (+inf for e >= 1 or no return).
  double accumulation = 0;
};

ReboundFlight predict_rebound_flight(double v, double a, double e);

}  // namespace sadfor
