// The regulation margin of a run (docs/model.md 9.7).
#include "core/hybrid/engagement_margin.h"

#include <algorithm>

namespace sadfor::hybrid {

void EngagementMargin::left(int j, const ToothSkip* skip, double t_s) {
  const int r = ring(j);
  if (skip != nullptr && !failed_) {
    const MarginPoint& c = closest_[static_cast<int>(skip->untouched)][r];
    // eq. (R2): a tooth that never came within reach of the arm's solid engages by minus its
    // closest approach; one that grazed it (0 to round-off) sits on the cliff itself.
    if (c.set() && c.tooth == j)
      engagement_.keep_if_lower(-std::max(c.value_m, 0.0), j, c.t_s, skip->untouched);
    else
      engagement_.keep_if_lower(0.0, j, t_s, skip->untouched);
    failed_ = true;
  }
  closest_[0][r] = MarginPoint{};
  closest_[1][r] = MarginPoint{};
}

}  // namespace sadfor::hybrid
