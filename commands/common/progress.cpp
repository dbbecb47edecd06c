#include "commands/common/progress.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>

namespace sadfor::app {

Progress::Progress(std::string label, std::size_t total, bool enabled)
    : label_(std::move(label)), total_(total), enabled_(enabled && total > 0), tty_(::isatty(STDERR_FILENO) == 1),
      start_(std::chrono::steady_clock::now()), last_draw_(start_) {}

void Progress::tick() {
  const std::size_t done = done_.fetch_add(1) + 1;
  if (!enabled_) return;
  std::unique_lock<std::mutex> lock(mutex_, std::try_to_lock);
  if (tty_) {
    if (!lock.owns_lock()) return;
    const auto now = std::chrono::steady_clock::now();
    if (done < total_ && now - last_draw_ < std::chrono::milliseconds(100)) return;
    last_draw_ = now;
    draw(done, false);
  } else {
    if (!lock.owns_lock()) lock.lock();  // a 10 % line must not be lost
    if (done * 10 >= next_decile_ * total_ && next_decile_ <= 10) {
      while (next_decile_ <= 10 && done * 10 >= next_decile_ * total_) ++next_decile_;
      draw(done, false);
    }
  }
}

void Progress::finish() {
  if (!enabled_) return;
  std::lock_guard<std::mutex> lock(mutex_);
  draw(done_.load(), true);
}

void Progress::draw(std::size_t done, bool final_line) {
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double rate = elapsed > 0 ? static_cast<double>(done) / elapsed : 0.0;
  const double eta = rate > 0 ? static_cast<double>(total_ - std::min(done, total_)) / rate : 0.0;
  const int pct = static_cast<int>(std::floor(100.0 * static_cast<double>(done) / static_cast<double>(total_)));
  if (tty_) {
    constexpr int kWidth = 30;
    const int filled = pct * kWidth / 100;
    std::string bar(static_cast<std::size_t>(filled), '#');
    bar.resize(kWidth, '.');
    std::fprintf(stderr, "\r%s [%s] %3d%% %zu/%zu %.1f/s ETA %.0f s   ", label_.c_str(), bar.c_str(), pct, done, total_,
                 rate, eta);
    if (final_line) std::fprintf(stderr, "\n");
  } else if (final_line) {
    std::fprintf(stderr, "%s: %zu/%zu evaluations in %.1f s (%.1f/s)\n", label_.c_str(), done, total_, elapsed, rate);
  } else {
    std::fprintf(stderr, "%s: %d%% (%zu/%zu) %.1f/s, ETA %.0f s\n", label_.c_str(), pct, done, total_, rate, eta);
  }
  std::fflush(stderr);
}

}  // namespace sadfor::app
