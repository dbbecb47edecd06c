// The tooth-passage ledger (docs/model.md 9.3).
#include "core/hybrid/passage_ledger.h"

#include <cmath>
#include <sstream>

namespace sadfor::hybrid {

PassageLedger::PassageLedger(double pitch, double exit_crossing, double phi_start)
    : pitch_(pitch), exit_crossing_(exit_crossing),
      next_to_leave_(static_cast<int>(std::floor((exit_crossing - phi_start) / pitch))) {
  for (int j = next_to_leave_; j >= 0; --j) touched_[0][ring(j)] = touched_[1][ring(j)] = true;
}

std::optional<ToothSkip> PassageLedger::advance(double phi, double t_s, bool stop_on_skip, PassageObserver* observer) {
  while (phi + next_to_leave_ * pitch_ > exit_crossing_) {
    const int r = ring(next_to_leave_);
    if (!touched_[0][r] || !touched_[1][r]) {
      const ToothSkip skip{next_to_leave_, touched_[0][r] ? Surface::Exit : Surface::Entrance};
      if (observer != nullptr) observer->left(next_to_leave_, &skip, t_s);
      if (skips_ == 0) {
        first_skip_time_s_ = t_s;
        first_skip_cycle_ = cycles_;
      }
      ++skips_;
      if (stop_on_skip) return skip;
    } else if (observer != nullptr) {
      observer->left(next_to_leave_, nullptr, t_s);
    }
    touched_[0][r] = touched_[1][r] = false;
    --next_to_leave_;
    ++cycles_;
  }
  return std::nullopt;
}

std::string tooth_name(int j, int n) {
  const int physical = ((-j % n) + n) % n;
  std::ostringstream os;
  os << "tooth " << physical << " of " << n << " (";
  if (j <= 0) {
    const long k = 1L - j;  // 1 for the starting tooth
    const char* suffix = (k % 100 >= 11 && k % 100 <= 13) ? "th" : k % 10 == 1 ? "st" : k % 10 == 2 ? "nd" : k % 10 == 3 ? "rd" : "th";
    os << "the " << k << suffix << " to reach the pallet)";
  } else {
    os << j << " ahead of the starting tooth)";
  }
  return os.str();
}

}  // namespace sadfor::hybrid
