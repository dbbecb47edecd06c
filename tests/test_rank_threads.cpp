#include <catch2/catch.hpp>

#include <algorithm>
#include <string>
#include <thread>
#include <vector>

#include "cluster/rank_threads.h"

#ifdef __linux__
#include <sched.h>
#endif

using namespace sadfor::cluster;

TEST_CASE("threads_available: each rank runs at most its usable cores", "[rank_threads]") {
  CHECK(threads_available({}) == 0);
  CHECK(threads_available({{4, 8}}) == 4);
  CHECK(threads_available({{4, 8}, {4, 8}}) == 8);
  CHECK(threads_available({{2, 1}, {2, 1}}) == 2);
  CHECK(threads_available({{3, 1}, {3, 4}, {3, 2}}) == 1 + 3 + 2);
  // --threads may differ between ranks.
  CHECK(threads_available({{1, 2}, {2, 2}}) == 3);
}

TEST_CASE("binding_warning: none with enough cores, else one line naming the first short rank and the fix", "[rank_threads]") {
  CHECK(binding_warning({{2, 2}, {2, 2}}).empty());
  CHECK(binding_warning({{1, 1}, {1, 1}}).empty());
  CHECK(binding_warning({{4, 16}}).empty());
  CHECK(binding_warning({{2, 1}, {2, 1}}) ==
        "sadfor: warning: rank 0 (and 1 more rank) may use 1 core, fewer than its 2 threads (--threads): it runs 1; the job "
        "runs 2 threads, not 4; start mpirun with --bind-to none (or --map-by node:PE=2) to give each rank its cores");
  const std::string w = binding_warning({{4, 4}, {4, 4}, {4, 2}, {4, 1}});
  CHECK(w.find("rank 2 (and 1 more rank) may use 2 cores, fewer than its 4 threads") != std::string::npos);
  CHECK(w.find("the job runs 11 threads, not 16") != std::string::npos);
  CHECK(w.find('\n') == std::string::npos);
  CHECK(binding_warning({{2, 1}, {2, 1}, {2, 1}}).find("rank 0 (and 2 more ranks)") != std::string::npos);
  CHECK(binding_warning({{1, 1}, {3, 2}}).find("rank 1 may use 2 cores, fewer than its 3 threads") != std::string::npos);
}

TEST_CASE("usable_cores counts this process's CPU affinity", "[rank_threads]") {
  CHECK(usable_cores() >= 1);
  CHECK(usable_cores() <= static_cast<int>(std::max(1u, std::thread::hardware_concurrency())));
#ifdef __linux__
  // Pinned to one core (as a launcher's binding does), it counts one; restored, it counts them again.
  cpu_set_t before;
  REQUIRE(sched_getaffinity(0, sizeof before, &before) == 0);
  int first = 0;
  while (!CPU_ISSET(first, &before)) ++first;
  cpu_set_t one;
  CPU_ZERO(&one);
  CPU_SET(first, &one);
  REQUIRE(sched_setaffinity(0, sizeof one, &one) == 0);
  const int pinned = usable_cores();
  REQUIRE(sched_setaffinity(0, sizeof before, &before) == 0);
  CHECK(pinned == 1);
  CHECK(usable_cores() == CPU_COUNT(&before));
#endif
}
