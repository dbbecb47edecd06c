#include "cluster/rank_threads.h"

#include <algorithm>

namespace sadfor::cluster {

int threads_available(const std::vector<int>& usable_cores, int threads) {
  int total = 0;
  for (const int cores : usable_cores) total += std::min(threads, cores);
  return total;
}

std::string binding_warning(const std::vector<int>& usable_cores, int threads) {
  int first = -1, short_ranks = 0;
  for (std::size_t r = 0; r < usable_cores.size(); ++r) {
    if (usable_cores[r] >= threads) continue;
    if (first < 0) first = static_cast<int>(r);
    ++short_ranks;
  }
  if (first < 0) return "";
  const int cores = usable_cores[static_cast<std::size_t>(first)];
  const std::string others = short_ranks > 1 ? " (and " + std::to_string(short_ranks - 1) + " more rank" +
                                                   (short_ranks > 2 ? "s" : "") + ")"
                                             : "";
  return "sadfor: warning: rank " + std::to_string(first) + others + " may use " + std::to_string(cores) + " core" +
         (cores == 1 ? "" : "s") + ", fewer than its " + std::to_string(threads) + " threads (--threads): it runs " +
         std::to_string(cores) + "; the job runs " + std::to_string(threads_available(usable_cores, threads)) +
         " threads, not " + std::to_string(threads * static_cast<int>(usable_cores.size())) +
         "; start mpirun with --bind-to none (or --map-by node:PE=" + std::to_string(threads) + ") to give each rank its cores";
}

}  // namespace sadfor::cluster
