#include "cli/interrupt.h"

#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <thread>

#include "io/safe_output.h"

namespace sadfor::app {

namespace {

std::atomic<bool> g_interrupted{false};
static_assert(std::atomic<bool>::is_always_lock_free, "the flag is set from a signal handler");

extern "C" void on_sigint(int) {
  g_interrupted.store(true);
  // A second Ctrl-C ends the process at once, removing the temporaries of files being written.
  std::signal(SIGINT, sadfor_remove_temporaries_and_reraise);
}

}  // namespace

const std::atomic<bool>& install_interrupt_flag() {
  struct sigaction sa {};
  sa.sa_handler = on_sigint;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  sigaction(SIGINT, &sa, nullptr);
  return g_interrupted;
}

void run_with_stop_watchdog(const std::atomic<bool>& cancel, const std::function<void()>& work) {
  std::mutex m;
  std::condition_variable cv;
  bool done = false;
  std::thread watchdog([&] {
    std::unique_lock<std::mutex> lk(m);
    while (!done) {
      cv.wait_for(lk, std::chrono::milliseconds(100));
      if (done || !cancel.load()) continue;
      if (cv.wait_for(lk, std::chrono::seconds(5), [&] { return done; })) break;
      std::fputs("sadfor: interrupted; the optimizer did not stop within 5 s, nothing was written\n", stderr);
      std::_Exit(130);
    }
  });
  const auto stop = [&] {
    {
      std::lock_guard<std::mutex> lk(m);
      done = true;
    }
    cv.notify_all();
    watchdog.join();
  };
  try {
    work();
  } catch (...) {
    stop();
    throw;
  }
  stop();
}

}  // namespace sadfor::app
