#include <catch2/catch.hpp>

#include <atomic>
#include <cmath>
#include <limits>

#include "cluster/distributed_multistart.h"

using namespace sadfor;

namespace {

opt::Evaluation bowl(const std::vector<double>& x) {
  return {(x[0] - 0.25) * (x[0] - 0.25) + (x[1] - 0.5) * (x[1] - 0.5), {x[0] - x[1]}};
}

}  // namespace

TEST_CASE("a packed start result round-trips bit for bit, also NaN, infinities and empty runs", "[distributed_multistart]") {
  opt::StartResult r;
  r.problem = 3;
  r.start = 7;
  r.x0 = {0.1, -2.5e-300};
  r.ran = true;
  r.run.best_x = {std::nextafter(1.0, 2.0), 0.0};
  r.run.best = {std::numeric_limits<double>::infinity(), {-0.0, std::numeric_limits<double>::quiet_NaN()}};
  r.run.code = -4;
  r.run.code_name = "ROUNDOFF_LIMITED";
  r.run.success = true;
  r.run.message = std::string("a\0b", 3);
  r.run.history = {{{1, 2}, {3, {4}}}, {{}, {-std::numeric_limits<double>::infinity(), {}}}};
  const std::string bytes = cluster::pack_start(r);
  const opt::StartResult back = cluster::unpack_start(bytes);
  CHECK(cluster::pack_start(back) == bytes);
  CHECK(back.problem == 3);
  CHECK(back.start == 7);
  CHECK(back.run.code == -4);
  CHECK(back.run.message == r.run.message);
  CHECK(std::isnan(back.run.best.constraints[1]));
  CHECK(std::signbit(back.run.best.constraints[0]));
  REQUIRE(back.run.history.size() == 2);
  CHECK(back.run.history[0].eval.constraints == std::vector<double>{4});
  CHECK(cluster::pack_start(cluster::unpack_start(cluster::pack_start(opt::StartResult{}))) == cluster::pack_start(opt::StartResult{}));
  CHECK_THROWS_AS(cluster::unpack_start(bytes.substr(0, bytes.size() - 1)), std::invalid_argument);
  CHECK_THROWS_AS(cluster::unpack_start(bytes + "x"), std::invalid_argument);
  std::string huge = bytes;
  huge[16] = '\xFF';  // x0's element count far beyond the buffer
  CHECK_THROWS_AS(cluster::unpack_start(huge), std::invalid_argument);
}

TEST_CASE("one process: the distributed multistart equals opt::multistart, and every evaluation's message reaches on_emit",
          "[distributed_multistart]") {
  const cluster::Session session;
  const std::vector<opt::BoxProblem> problems = {{bowl, 1, {-1, -1}, {1, 1}}, {bowl, 1, {0, 0}, {2, 3}}};
  for (int threads : {1, 2}) {
    opt::MultistartSettings ms;
    ms.starts = 3;
    ms.seed = 4;
    ms.threads = threads;
    ms.nlopt.max_evaluations = 30;
    std::atomic<std::size_t> emitted{0}, arrived{0};
    const auto got = cluster::distributed_multistart(
        session, problems, ms,
        [&](std::size_t pi, cluster::TaskContext& ctx) -> opt::EvaluateFn {
          return [&, pi](const std::vector<double>& x) {
            ctx.emit("x");
            return problems[pi].f(x);
          };
        },
        [&](const std::string& m) {
          CHECK(m == "x");
          ++emitted;
        },
        [&](std::size_t, const opt::StartResult&) { ++arrived; });
    const auto want = opt::multistart(problems, ms);
    REQUIRE(got.size() == want.size());
    std::size_t evaluations = 0;
    for (std::size_t i = 0; i < want.size(); ++i) {
      CHECK(cluster::pack_start(got[i]) == cluster::pack_start(want[i]));
      CHECK(got[i].ran);
      evaluations += want[i].run.history.size();
    }
    CHECK(evaluations > 0);
    CHECK(emitted == evaluations);
    CHECK(arrived == want.size());
    CHECK(opt::best_start(got) == opt::best_start(want));
  }
}

TEST_CASE("one process: an interrupted distributed multistart leaves the starts it did not run unrun", "[distributed_multistart]") {
  const cluster::Session session;
  const std::vector<opt::BoxProblem> problems = {{bowl, 1, {-1, -1}, {1, 1}}};
  std::atomic<bool> cancel{true};
  opt::MultistartSettings ms;
  ms.starts = 4;
  ms.threads = 1;
  ms.cancel = &cancel;
  const auto got = cluster::distributed_multistart(
      session, problems, ms, [&](std::size_t, cluster::TaskContext&) -> opt::EvaluateFn { return bowl; }, {});
  REQUIRE(got.size() == 4);
  for (const auto& r : got) CHECK_FALSE(r.ran);
  CHECK(opt::best_start(got) == got.size());
}
