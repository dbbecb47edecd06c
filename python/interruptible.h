// Long work off the interpreter: the GIL is released, the work runs on a thread of its own, and the
// calling (Python) thread polls PyErr_CheckSignals. On Ctrl-C it sets the work's cancel flag (the
// evaluator's: no new run starts, runs in flight finish) and, once the work has returned, raises the
// KeyboardInterrupt. No signal handler is installed: Python's own turns SIGINT into that exception.
#pragma once

#include <atomic>
#include <functional>

#include "core/simulator.h"

namespace sadfor::python {

/// Runs work(cancel) as described; rethrows what work throws. Returns normally only when no signal
/// handler raised; otherwise throws pybind11::error_already_set with the Python exception (usually
/// KeyboardInterrupt) after work has returned. Call with the GIL held.
void run_interruptibly(const std::function<void(const std::atomic<bool>& cancel)>& work);

/// One simulation, interruptible as above but on the calling thread (a hand-over to a worker
/// costs a few per cent of a nominal run): the GIL is released and RunOptions::poll takes it back
/// at most every 50 ms to check the signals. opt.cancel and opt.poll are replaced. Call with the
/// GIL held.
SimulationResult simulate_interruptibly(const SimulationInput& in, RunOptions opt);

}  // namespace sadfor::python
