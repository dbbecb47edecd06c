// The first step of a segment after an impact or a train stop (docs/model.md 11). The step proposal
// carried over from the segment before (often max_step after a free flight, or a coupled phase's
// long step before the recoil reverses) suits the new segment badly and is rejected once or twice;
// the segment after the previous event of the same class is a far better guess, the escapement
// repeats its cycle. The memory keeps, per class, the proposal the last such segment ended with.
#pragma once

#include <array>

#include "core/escapement.h"

namespace sadfor::hybrid {

/// Segments whose first step is remembered, each per surface (struck or engaged).
enum class SegmentClass {
  ImpactThenCoupled,   ///< after an impact that keeps the contact
  ImpactThenFree,      ///< after a rebound, or an impact whose contact separates at once
  TrainStopCoupled,    ///< after the train stopped and restarted while coupled
  TrainStopFree,       ///< after the train stopped and restarted in free motion (one class)
};

class RestartMemory {
 public:
  /// A segment of class c (surface s) starts: the first step to use, 0 when none is known yet
  /// (keep the integrator's proposal).
  double begin(SegmentClass c, Surface s) {
    current_ = index(c, s);
    return steps_[current_];
  }
  /// The current segment ends with the integrator's step proposal, kept for the next segment of its
  /// class (nothing when the segment has no class).
  void end(double proposal) {
    if (current_ >= 0) steps_[current_] = proposal;
    current_ = -1;
  }

 private:
  static constexpr int kSurfaces = 4;  ///< Surface: two working faces, two end faces
  static_assert(static_cast<int>(Surface::ExitEnd) == kSurfaces - 1);
  static int index(SegmentClass c, Surface s) {
    return c == SegmentClass::TrainStopFree ? 3 * kSurfaces : static_cast<int>(c) * kSurfaces + static_cast<int>(s);
  }
  std::array<double, 3 * kSurfaces + 1> steps_{};
  int current_ = -1;  ///< the class index of the current segment, -1 if it has none
};

}  // namespace sadfor::hybrid
