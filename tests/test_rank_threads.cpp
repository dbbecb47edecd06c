#include <catch2/catch.hpp>

#include <string>
#include <vector>

#include "cluster/rank_threads.h"

using namespace sadfor::cluster;

TEST_CASE("threads_available: each rank runs at most its usable cores", "[rank_threads]") {
  CHECK(threads_available({}, 4) == 0);
  CHECK(threads_available({8}, 4) == 4);
  CHECK(threads_available({8, 8}, 4) == 8);
  CHECK(threads_available({1, 1}, 2) == 2);
  CHECK(threads_available({1, 4, 2}, 3) == 1 + 3 + 2);
}

TEST_CASE("binding_warning: none with enough cores, else one line naming the first short rank and the fix", "[rank_threads]") {
  CHECK(binding_warning({2, 2}, 2).empty());
  CHECK(binding_warning({1, 1}, 1).empty());
  CHECK(binding_warning({16}, 4).empty());
  CHECK(binding_warning({1, 1}, 2) ==
        "sadfor: warning: rank 0 (and 1 more rank) may use 1 core, fewer than its 2 threads (--threads): it runs 1; the job "
        "runs 2 threads, not 4; start mpirun with --bind-to none (or --map-by node:PE=2) to give each rank its cores");
  const std::string w = binding_warning({4, 4, 2, 1}, 4);
  CHECK(w.find("rank 2 (and 1 more rank) may use 2 cores") != std::string::npos);
  CHECK(w.find("the job runs 11 threads, not 16") != std::string::npos);
  CHECK(w.find('\n') == std::string::npos);
  CHECK(binding_warning({1, 1, 1}, 2).find("rank 0 (and 2 more ranks)") != std::string::npos);
}
