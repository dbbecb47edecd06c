// SIGINT handling for long batches: the first Ctrl-C sets a flag the evaluator polls (no new
// evaluation starts, running ones finish and are logged); a second one terminates as usual.
#pragma once

#include <atomic>

namespace sadfor::app {

/// Installs the handler (idempotent) and returns the flag it sets. The flag is the one piece of
/// process-wide state in sadfor: a signal can reach the program only through such a flag.
const std::atomic<bool>& install_interrupt_flag();

}  // namespace sadfor::app
