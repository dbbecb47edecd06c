// The threads a distributed run really has. A rank runs its share on a oneTBB arena of --threads
// threads, but oneTBB never runs more threads than the cores the rank may use: a launcher that binds
// each rank to one core (Open MPI's default with several ranks per node) leaves it one thread
// whatever --threads says. Results do not depend on it; the summary line's thread count and the
// time do, so the count reported is the one available, and rank 0 warns once.
#pragma once

#include <string>
#include <vector>

namespace sadfor::cluster {

/// One rank's threads: those --threads asks for (resolved) and the cores it may use.
struct RankThreads {
  int threads = 0;
  int cores = 0;
};

/// The sum over ranks of min(threads, cores): the threads the run has.
int threads_available(const std::vector<RankThreads>& ranks);

/// "" when every rank has at least as many cores as threads; otherwise one warning line naming the
/// first rank with fewer, its cores, how many ranks are short, and the fix (mpirun --bind-to none).
std::string binding_warning(const std::vector<RankThreads>& ranks);

/// The number of cores this process may run on (its CPU affinity, sched_getaffinity), at least 1.
int usable_cores();

}  // namespace sadfor::cluster
