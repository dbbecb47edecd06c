// The tooth-passage ledger of a run (docs/model.md 9.3): which working faces each tooth touched
// before its tip left the pallet, the regular passages (cycles) and the tooth skips. The run tracks
// tooth j as a signed count of pitches from the tooth engaged at t = 0 (docs/model.md 2.5); teeth
// leave in decreasing j.
#pragma once

#include <array>
#include <optional>
#include <string>

#include "core/escapement.h"

namespace sadfor::hybrid {

/// A tooth that left the pallet without touching a working face.
struct ToothSkip {
  int tooth;         ///< its signed count
  Surface untouched;  ///< the working face it passed untouched (the entrance one when it touched neither)
};

/// Told of every tooth the ledger books as it leaves the pallet (the regulation margin, 9.7).
class PassageObserver {
 public:
  /// Tooth j left at time t_s; skip names the working face it passed untouched, null for a cycle.
  virtual void left(int j, const ToothSkip* skip, double t_s) = 0;

 protected:
  ~PassageObserver() = default;
};

class PassageLedger {
 public:
  PassageLedger() = default;
  /// Teeth leave where their tips pass exit_crossing (rad, the exit crossing of the tip circle
  /// with the arm-tip circle). The teeth already inside the pallet at tooth-0 angle phi_start are
  /// exempt: the run starts in the middle of their passage.
  PassageLedger(double pitch, double exit_crossing, double phi_start);

  /// Tooth j touched a working face (an end face does not regulate a tooth, 9.3).
  void touch(Surface working_face, int j) { touched_[static_cast<int>(working_face)][ring(j)] = true; }

  /// Books every tooth whose tip has left at tooth-0 angle phi (at time t_s): a tooth that touched
  /// both working faces is a cycle, any other a skip. With stop_on_skip the first skip is returned
  /// (that tooth is not booked as a cycle); otherwise the run goes on and nothing is returned.
  /// Every tooth booked, the returned skip included, is reported to observer (may be null) first.
  std::optional<ToothSkip> advance(double phi, double t_s, bool stop_on_skip, PassageObserver* observer = nullptr);

  int cycles() const { return cycles_; }
  int skips() const { return skips_; }
  double first_skip_time_s() const { return first_skip_time_s_; }  ///< -1: none
  int first_skip_cycle() const { return first_skip_cycle_; }       ///< cycles before the first skip, -1: none
  int next_to_leave() const { return next_to_leave_; }

 private:
  /// The flags are a ring indexed by tooth mod 64: far more than the teeth inside the pallet at once.
  static constexpr int kRing = 64;
  static int ring(int j) { return ((j % kRing) + kRing) % kRing; }

  double pitch_ = 0, exit_crossing_ = 0;
  int next_to_leave_ = 0;
  std::array<std::array<bool, kRing>, 2> touched_{};  ///< [working face][ring(tooth)]
  int cycles_ = 0, skips_ = 0;
  double first_skip_time_s_ = -1;
  int first_skip_cycle_ = -1;
};

/// A tooth for messages. A user needs the physical tooth and its place in the run: "tooth 17 of 22
/// (the 6th to reach the pallet)", or, for a tooth already past the entrance at the start, "tooth
/// 18 of 22 (4 ahead of the starting tooth)". Wheel teeth are numbered 0..N-1 from the starting
/// tooth against the sense of rotation, the order in which they arrive.
std::string tooth_name(int j, int n);

}  // namespace sadfor::hybrid
