// SIGINT handling for long batches: the first Ctrl-C sets a flag that every phase polls (the
// parse and planning stop, no new evaluation starts, the core abandons the runs in flight, the
// output phase stops; docs/studies.md section 2); a second one terminates as usual.
#pragma once

#include <atomic>
#include <functional>

namespace sadfor::app {

/// Installs the handler (idempotent) and returns the flag it sets. The flag is the one piece of
/// process-wide state in sadfor: a signal can reach the program only through such a flag.
const std::atomic<bool>& install_interrupt_flag();

/// Runs work while a watchdog ends the process with exit status 130 should work not return within
/// 5 s of cancel being set. For `optimize`: an NLopt run polls the interrupt only when it evaluates a
/// point, and should it be stuck inside the algorithm the command still ends (only the append-only
/// log is written before the optimization ends, so there is nothing to leave half done).
void run_with_stop_watchdog(const std::atomic<bool>& cancel, const std::function<void()>& work);

}  // namespace sadfor::app
