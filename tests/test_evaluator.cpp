// Tests of optimizer/evaluator: every index runs exactly once whatever the thread count, results
// written into preallocated slots do not depend on it, cancellation stops new tasks, and a task's
// exception reaches the caller.
#include <catch2/catch.hpp>

#include <atomic>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <vector>

#include "core/parameters.h"
#include "core/simulator.h"
#include "optimizer/evaluator.h"

using namespace sadfor;

TEST_CASE("evaluator: each index once, for 1, 2 and 7 threads") {
  for (int threads : {1, 2, 7}) {
    std::vector<std::atomic<int>> hits(1000);
    const std::size_t ran = opt::for_each_index(hits.size(), {threads, nullptr}, [&](std::size_t i) { hits[i].fetch_add(1); });
    CHECK(ran == hits.size());
    for (const auto& h : hits) REQUIRE(h.load() == 1);
  }
  CHECK(opt::for_each_index(0, {2, nullptr}, [](std::size_t) { FAIL("no task for an empty batch"); }) == 0);
}

TEST_CASE("evaluator: simulations give bit-identical results on 1 and 2 threads") {
  std::vector<SimulationInput> inputs;
  for (double lambda : {93.0, 93.7, 94.4, 95.1}) {
    SimulationInput in;
    in.design.lambda_deg = lambda;
    in.model.rel_tol = 1e-6;
    inputs.push_back(in);
  }
  auto run = [&](int threads) {
    std::vector<double> t(inputs.size(), -1.0);
    opt::for_each_index(inputs.size(), {threads, nullptr}, [&](std::size_t i) { t[i] = simulate(inputs[i]).arming_time_s; });
    return t;
  };
  const auto one = run(1), two = run(2);
  for (std::size_t i = 0; i < one.size(); ++i) {
    CHECK(one[i] > 0);
    CHECK(std::memcmp(&one[i], &two[i], sizeof(double)) == 0);
  }
}

TEST_CASE("evaluator: a set cancel flag starts no task") {
  std::atomic<bool> cancel{true};
  std::atomic<int> calls{0};
  CHECK(opt::for_each_index(100, {2, &cancel}, [&](std::size_t) { calls.fetch_add(1); }) == 0);
  CHECK(calls.load() == 0);
  // Cancelling from inside a task: later tasks of a single thread do not start.
  std::atomic<bool> stop{false};
  const std::size_t ran = opt::for_each_index(100, {1, &stop}, [&](std::size_t i) {
    if (i == 9) stop.store(true);
  });
  CHECK(ran == 10);
}

TEST_CASE("evaluator: an exception in a task is rethrown") {
  CHECK_THROWS_AS(opt::for_each_index(50, {2, nullptr},
                                      [](std::size_t i) {
                                        if (i == 17) throw std::runtime_error("task 17");
                                      }),
                  std::runtime_error);
  CHECK_THROWS_AS(opt::resolved_threads({-1, nullptr}), std::invalid_argument);
  CHECK(opt::resolved_threads({3, nullptr}) == 3);
  CHECK(opt::resolved_threads({0, nullptr}) >= 1);
}
