#include "optimizer/evaluator.h"

#include <stdexcept>
#include <thread>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>
#include <tbb/task_arena.h>

namespace sadfor::opt {

int resolved_threads(const EvaluatorOptions& opt) {
  if (opt.threads < 0) throw std::invalid_argument("threads must be >= 0");
  if (opt.threads > 0) return opt.threads;
  const unsigned hw = std::thread::hardware_concurrency();
  return hw > 0 ? static_cast<int>(hw) : 1;
}

std::size_t for_each_index(std::size_t n, const EvaluatorOptions& opt, const std::function<void(std::size_t)>& task) {
  std::atomic<std::size_t> ran{0};
  if (n == 0) return 0;
  tbb::task_arena arena(resolved_threads(opt));
  arena.execute([&] {
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, n, 1),
        [&](const tbb::blocked_range<std::size_t>& r) {
          for (std::size_t i = r.begin(); i != r.end(); ++i) {
            if (opt.cancel != nullptr && opt.cancel->load(std::memory_order_relaxed)) return;
            task(i);
            ran.fetch_add(1, std::memory_order_relaxed);
          }
        },
        tbb::simple_partitioner());
  });
  return ran.load();
}

}  // namespace sadfor::opt
