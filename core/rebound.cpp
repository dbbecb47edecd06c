#include "core/rebound.h"

#include <cmath>
#include <limits>

namespace sadfor {

ReboundFlight predict_rebound_flight(double v, double a, double e) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  ReboundFlight f;
  if (!(v > 0) || !(a < 0)) {
    // Opening with no closing force (or not opening at all): no return within the model.
    f.returns = false;
    f.flight = f.apex_time = f.apex = f.accumulation = v > 0 ? inf : 0.0;
    return f;
  }
  f.returns = true;
  f.apex_time = v / -a;
  f.flight = 2.0 * f.apex_time;
  f.apex = 0.5 * v * f.apex_time;
  // Flight k lasts e^k * flight (the impact speed equals the rebound speed for a constant a), so
  // the sequence accumulates after flight * sum e^k = flight / (1 - e).
  f.accumulation = e < 1.0 ? f.flight / (1.0 - e) : inf;
  return f;
}

}  // namespace sadfor
