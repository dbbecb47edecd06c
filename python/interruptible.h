// Long work off the interpreter: the GIL is released, the work runs on a thread of its own, and the
// calling (Python) thread polls PyErr_CheckSignals. On Ctrl-C it sets the work's cancel flag (the
// evaluator's: no new run starts, runs in flight finish) and, once the work has returned, raises the
// KeyboardInterrupt. No signal handler is installed: Python's own turns SIGINT into that exception.
#pragma once

#include <atomic>
#include <functional>

namespace sadfor::python {

/// Runs work(cancel) as described; rethrows what work throws. Returns normally only when no signal
/// handler raised; otherwise throws pybind11::error_already_set with the Python exception (usually
/// KeyboardInterrupt) after work has returned. Call with the GIL held.
void run_interruptibly(const std::function<void(const std::atomic<bool>& cancel)>& work);

}  // namespace sadfor::python
