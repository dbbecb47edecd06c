#include "cli/interrupt.h"

#include <csignal>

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

}  // namespace sadfor::app
