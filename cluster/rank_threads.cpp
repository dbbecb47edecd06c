#include "cluster/rank_threads.h"

#include <algorithm>
#include <thread>

#ifdef __linux__
#include <sched.h>
#endif

namespace sadfor::cluster {

int threads_available(const std::vector<RankThreads>& ranks) {
  int total = 0;
  for (const RankThreads& r : ranks) total += std::min(r.threads, r.cores);
  return total;
}

std::string binding_warning(const std::vector<RankThreads>& ranks) {
  int first = -1, short_ranks = 0, asked = 0;
  for (std::size_t r = 0; r < ranks.size(); ++r) {
    asked += ranks[r].threads;
    if (ranks[r].cores >= ranks[r].threads) continue;
    if (first < 0) first = static_cast<int>(r);
    ++short_ranks;
  }
  if (first < 0) return "";
  const RankThreads& f = ranks[static_cast<std::size_t>(first)];
  const std::string others = short_ranks > 1 ? " (and " + std::to_string(short_ranks - 1) + " more rank" +
                                                   (short_ranks > 2 ? "s" : "") + ")"
                                             : "";
  return "sadfor: warning: rank " + std::to_string(first) + others + " may use " + std::to_string(f.cores) + " core" +
         (f.cores == 1 ? "" : "s") + ", fewer than its " + std::to_string(f.threads) + " threads (--threads): it runs " +
         std::to_string(f.cores) + "; the job runs " + std::to_string(threads_available(ranks)) + " threads, not " +
         std::to_string(asked) + "; start mpirun with --bind-to none (or --map-by node:PE=" + std::to_string(f.threads) +
         ") to give each rank its cores";
}

int usable_cores() {
#ifdef __linux__
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) == 0) return std::max(1, CPU_COUNT(&set));
#endif
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

}  // namespace sadfor::cluster
