#include <catch2/catch.hpp>

#include <atomic>
#include <stdexcept>

#include "cluster/distributed_map.h"

using sadfor::cluster::distributed_map;
using sadfor::cluster::MapOptions;
using sadfor::cluster::Session;

TEST_CASE("a session started without an MPI launcher is one process", "[distributed_map]") {
  int argc = 0;
  char** argv = nullptr;
  const Session s(&argc, &argv);
  CHECK(s.rank() == 0);
  CHECK(s.size() == 1);
  CHECK(s.root());
  CHECK_FALSE(s.distributed());
  CHECK(s.describe() == "1 process");
  std::string text = "unchanged";
  s.broadcast(text);
  CHECK(text == "unchanged");
}

TEST_CASE("single-process map: results by index for any thread count, on_result once each", "[distributed_map]") {
  int argc = 0;
  char** argv = nullptr;
  const Session s(&argc, &argv);
  for (int threads : {1, 2}) {
    MapOptions o;
    o.evaluator.threads = threads;
    std::atomic<int> calls{0};
    const auto r = distributed_map(s, 200, [](std::size_t i) { return std::to_string(i * i); }, o,
                                   [&](std::size_t, const std::string&) { ++calls; });
    REQUIRE(r.results.size() == 200);
    CHECK(r.ran == 200);
    CHECK_FALSE(r.cancelled);
    CHECK(calls == 200);
    for (std::size_t i = 0; i < 200; ++i) {
      CHECK(r.present[i]);
      CHECK(r.results[i] == std::to_string(i * i));
    }
  }
}

TEST_CASE("single-process map: a task's exception becomes a runtime_error - cancel stops the batch", "[distributed_map]") {
  int argc = 0;
  char** argv = nullptr;
  const Session s(&argc, &argv);
  MapOptions o;
  o.evaluator.threads = 1;
  CHECK_THROWS_WITH(distributed_map(s, 10, [](std::size_t i) -> std::string {
                      if (i == 3) throw std::invalid_argument("bad design");
                      return "";
                    }, o),
                    "bad design");
  std::atomic<bool> cancel{true};
  o.evaluator.cancel = &cancel;
  const auto r = distributed_map(s, 10, [](std::size_t) { return std::string("x"); }, o);
  CHECK(r.cancelled);
  CHECK(r.ran == 0);
  CHECK_FALSE(r.present[0]);
}

TEST_CASE("packed results round-trip, including empty and absent entries - malformed buffers are refused",
          "[distributed_map]") {
  using sadfor::cluster::pack_results;
  using sadfor::cluster::unpack_results;
  const std::vector<std::string> in{"abc", "", std::string("\0x\0", 3), "last"};
  const std::vector<bool> present{true, true, true, false};
  const std::string buf = pack_results(in, present);
  std::vector<std::string> out;
  std::vector<bool> pout;
  unpack_results(buf, out, pout);
  CHECK(out == in);
  CHECK(pout == present);
  CHECK_THROWS(unpack_results(buf.substr(0, buf.size() - 1), out, pout));
  CHECK_THROWS(unpack_results(buf + "x", out, pout));
  CHECK_THROWS(unpack_results("", out, pout));
}
