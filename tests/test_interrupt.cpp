// Tests of cli/interrupt's stop watchdog: work that returns (cancelled or not) comes back normally,
// an exception from the work goes on to the caller, and work still running 5 s after the cancel
// flag was set ends the process with exit status 130 and one line (in a forked child).
#include <catch2/catch.hpp>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>

#include <sys/wait.h>
#include <unistd.h>

#include "cli/interrupt.h"

using sadfor::app::run_with_stop_watchdog;

TEST_CASE("stop watchdog: work that returns is left alone, cancelled or not") {
  std::atomic<bool> cancel{false};
  int runs = 0;
  run_with_stop_watchdog(cancel, [&] { ++runs; });
  cancel = true;
  run_with_stop_watchdog(cancel, [&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    ++runs;
  });
  CHECK(runs == 2);
}

TEST_CASE("stop watchdog: an exception from the work reaches the caller") {
  std::atomic<bool> cancel{false};
  CHECK_THROWS_AS(run_with_stop_watchdog(cancel, [] { throw std::runtime_error("x"); }), std::runtime_error);
}

TEST_CASE("stop watchdog: work stuck 5 s after the cancel ends the process with 130") {
  const pid_t child = fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    std::atomic<bool> cancel{true};
    run_with_stop_watchdog(cancel, [] { std::this_thread::sleep_for(std::chrono::seconds(20)); });
    _exit(0);
  }
  const auto t0 = std::chrono::steady_clock::now();
  int status = 0;
  REQUIRE(waitpid(child, &status, 0) == child);
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 130);
  CHECK(waited >= 4.9);
  CHECK(waited < 15.0);
}
