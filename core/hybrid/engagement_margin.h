// The regulation margin of a run (docs/model.md 9.7): the smallest engagement of a tooth with the
// pallet at its catches (the lock, eq. (R1)), negative for a tooth that passed an arm untouched
// (its closest approach, eq. (R2)), and the smallest clearance of every other tooth from the
// pallet while one tooth is held (the clearance to the double contact of a lock, eq. (R3)).
// A pure observer: it reads the run's catches, samples and passages and never changes them. It
// measures the regulated part of a run: after the first skip the escapement has failed, and what a
// runaway does next (model.stop_on_tooth_skip = false) does not count.
#pragma once

#include <array>
#include <limits>
#include <optional>

#include "core/escapement.h"
#include "core/hybrid/passage_ledger.h"

namespace sadfor::hybrid {

/// Engagement (m) of a tooth caught by surface s with contact k, eq. (R1): on a working face the
/// contact's position g along the face from the arm tip (> 0: the tip landed on the face, g of
/// eq. (M6)); on an arm's end face minus its position g' along the end face, the depth behind the
/// working face at which the arm's end met the tip (<= 0: the arm came too late, docs/model.md 2.6).
inline double catch_engagement(Surface s, const SurfaceContact& k) { return is_end_face(s) ? -k.g : k.g; }

/// An extreme of the run: its value (m), the tooth (the run's signed index, docs/model.md 2.1), the
/// time (s) and the arm (Entrance or Exit).
struct MarginPoint {
  double value_m = std::numeric_limits<double>::infinity();
  int tooth = 0;
  double t_s = 0;
  Surface arm = Surface::Entrance;
  bool set() const { return value_m != std::numeric_limits<double>::infinity(); }
  void keep_if_lower(double v, int j, double t, Surface a) {
    if (v < value_m) *this = MarginPoint{v, j, t, a};
  }
};

class EngagementMargin final : public PassageObserver {
 public:
  /// A catch (an impact): tooth j struck surface s at time t_s with contact k (before the impact's
  /// reset), eq. (R1).
  void catch_at(Surface s, int j, const SurfaceContact& k, double t_s) {
    if (!failed_) engagement_.keep_if_lower(catch_engagement(s, k), j, t_s, arm_of(s));
  }

  /// A sample (every step end and event) of tooth j against the solid of arm `arm`: clearance_m is
  /// the Penetration guard times b (max(gap, -g, g - l), > 0 when clear, docs/model.md 9.2). It
  /// keeps the tooth's closest approach to the arm during its passage (eq. (R2)) and, when
  /// other_than_held (the run holds a different tooth, or this tooth against the other arm), the
  /// clearance to a double contact (eq. (R3)). Inline: the contact invariant calls it for every
  /// candidate tooth at every sample.
  void sample(Surface arm, int j, double clearance_m, double t_s, bool other_than_held) {
    MarginPoint& c = closest_[static_cast<int>(arm)][ring(j)];
    c.keep_if_lower(clearance_m, j, t_s, arm);
    if (other_than_held && !failed_) double_contact_.keep_if_lower(clearance_m, j, t_s, arm);
  }

  /// Tooth j left the pallet (PassageLedger::advance): a skip (skip != nullptr) is an engagement of
  /// minus its closest approach to the arm it passed untouched, eq. (R2), at the time of that
  /// approach (booked at t_s, 0 engagement, if it was never sampled); its passage's samples end. The
  /// first skip ends the measurement.
  void left(int j, const ToothSkip* skip, double t_s) override;

  /// The smallest engagement of the run, eq. (R4); unset when no tooth was caught or skipped.
  std::optional<MarginPoint> engagement() const { return engagement_.set() ? std::optional(engagement_) : std::nullopt; }
  /// The smallest clearance to a double contact while a tooth was held; unset when none was sampled.
  std::optional<MarginPoint> double_contact() const {
    return double_contact_.set() ? std::optional(double_contact_) : std::nullopt;
  }

 private:
  /// The closest approaches by arm and tooth mod 64, as PassageLedger's flags: far more than the
  /// teeth inside the pallet at once.
  static constexpr int kRing = 64;
  static int ring(int j) { return ((j % kRing) + kRing) % kRing; }
  std::array<std::array<MarginPoint, kRing>, 2> closest_{};
  MarginPoint engagement_, double_contact_;
  bool failed_ = false;  ///< a tooth has skipped: nothing after it counts
};

}  // namespace sadfor::hybrid
