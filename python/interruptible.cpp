#include "python/interruptible.h"

#include <chrono>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <thread>

#include <pybind11/pybind11.h>

namespace py = pybind11;

namespace sadfor::python {

void run_interruptibly(const std::function<void(const std::atomic<bool>& cancel)>& work) {
  std::atomic<bool> cancel{false};
  std::mutex m;
  std::condition_variable cv;
  bool done = false, raised = false;
  std::exception_ptr error;
  {
    py::gil_scoped_release release;
    std::thread worker([&] {
      try {
        work(cancel);
      } catch (...) {
        error = std::current_exception();
      }
      const std::lock_guard<std::mutex> lock(m);
      done = true;
      cv.notify_one();
    });
    std::unique_lock<std::mutex> lock(m);
    // 50 ms: a Ctrl-C is seen at once next to runs of milliseconds to seconds, at no measurable cost.
    while (!cv.wait_for(lock, std::chrono::milliseconds(50), [&] { return done; })) {
      if (raised) continue;
      lock.unlock();
      {
        py::gil_scoped_acquire acquire;
        // The exception stays set in this thread's state until it is raised below.
        if (PyErr_CheckSignals() != 0) raised = true;
      }
      if (raised) cancel = true;
      lock.lock();
    }
    lock.unlock();
    worker.join();
  }
  if (raised) throw py::error_already_set();
  if (error) std::rethrow_exception(error);
}

SimulationResult simulate_interruptibly(const SimulationInput& in, RunOptions opt) {
  std::atomic<bool> cancel{false};
  bool raised = false;
  auto last = std::chrono::steady_clock::now();
  opt.cancel = &cancel;
  opt.poll = [&] {
    const auto now = std::chrono::steady_clock::now();
    if (raised || now - last < std::chrono::milliseconds(50)) return;
    last = now;
    py::gil_scoped_acquire acquire;
    // PyErr_CheckSignals acts on the main thread only; a call from another thread is not interrupted.
    if (PyErr_CheckSignals() != 0) {
      raised = true;
      cancel = true;
    }
  };
  try {
    py::gil_scoped_release release;
    return simulate(in, opt);
  } catch (const SimulationCancelled&) {
    if (raised) throw py::error_already_set();
    throw;
  }
}

}  // namespace sadfor::python
