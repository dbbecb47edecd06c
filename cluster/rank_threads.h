// The threads a distributed run really has. A rank runs its share on a oneTBB arena of --threads
// threads, but oneTBB never runs more threads than the cores the rank may use: a launcher that binds
// each rank to one core (Open MPI's default with several ranks per node) leaves it one thread
// whatever --threads says. Results do not depend on it; the summary line's thread count and the
// time do, so the count reported is the one available, and rank 0 warns once.
#pragma once

#include <string>
#include <vector>

namespace sadfor::cluster {

/// The sum over ranks of min(threads, usable_cores[r]): the threads the run has.
int threads_available(const std::vector<int>& usable_cores, int threads);

/// "" when every rank has at least threads cores; otherwise one warning line naming the first rank
/// with fewer, its cores, how many ranks are short, and the fix (mpirun --bind-to none).
std::string binding_warning(const std::vector<int>& usable_cores, int threads);

}  // namespace sadfor::cluster
