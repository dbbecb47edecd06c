// Progress of a batch on stderr: a redrawn bar with rate and ETA when stderr is a terminal, else one
// line at every 10 % (so logs of unattended runs stay short).
#pragma once

#include <atomic>
#include <chrono>
#include <cstddef>
#include <mutex>
#include <string>

namespace sadfor::app {

class Progress {
 public:
  /// enabled = false prints nothing. A total of 0 prints nothing either.
  Progress(std::string label, std::size_t total, bool enabled);
  /// One task finished. Safe to call from several threads; the terminal bar is redrawn at most
  /// every 0.1 s, by whichever thread gets the lock (others do not wait).
  void tick();
  /// Ends the bar line (terminal) and prints the final count and rate.
  void finish();

 private:
  void draw(std::size_t done, bool final_line);
  std::string label_;
  std::size_t total_;
  bool enabled_, tty_;
  std::atomic<std::size_t> done_{0};
  std::size_t next_decile_ = 1;  ///< guarded by mutex_
  std::chrono::steady_clock::time_point start_, last_draw_;
  std::mutex mutex_;
};

}  // namespace sadfor::app
