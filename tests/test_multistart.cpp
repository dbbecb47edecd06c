// Tests of optimizer/multistart: reproducible start points, results independent of the thread
// count, and the choice of the best run on a problem with two local minima.
#include <catch2/catch.hpp>

#include <atomic>
#include <cmath>
#include <cstring>

#include "optimizer/multistart.h"

using namespace sadfor::opt;

namespace {

/// Two wells in [-2, 2]: f = (x^2 - 1)^2 + 0.03 (x + 1)^2 + 0.05 x is about -0.05 near x = -1 (the
/// global minimum) and 0.17 near x = +1 (a local one); the constraint x <= 1.5 is inactive at both.
BoxProblem two_wells() {
  return {[](const std::vector<double>& x) {
            const double a = x[0] * x[0] - 1;
            return Evaluation{a * a + 0.03 * (x[0] + 1) * (x[0] + 1) + 0.05 * x[0], {x[0] - 1.5}};
          },
          1, {-2.0}, {2.0}};
}

}  // namespace

TEST_CASE("multistart: start points are the centre and a seeded hypercube inside the box") {
  const BoxProblem p{nullptr, 0, {0.0, 10.0}, {1.0, 20.0}};
  const auto a = start_points(p, 5, 42, 0), b = start_points(p, 5, 42, 0), c = start_points(p, 5, 43, 0), d = start_points(p, 5, 42, 1);
  REQUIRE(a.size() == 5);
  CHECK(a[0] == std::vector<double>{0.5, 15.0});
  CHECK(a == b);
  CHECK(a != c);
  CHECK(a != d);
  for (const auto& x : a) {
    CHECK(x[0] >= 0.0);
    CHECK(x[0] <= 1.0);
    CHECK(x[1] >= 10.0);
    CHECK(x[1] <= 20.0);
  }
}

TEST_CASE("multistart: the same best point on 1 and 2 threads, and the global well is found") {
  MultistartSettings s;
  s.starts = 6;
  s.seed = 7;
  s.nlopt.max_evaluations = 200;
  s.nlopt.xtol_rel = 1e-8;
  const std::vector<BoxProblem> problems = {two_wells(), two_wells()};
  s.threads = 1;
  const auto one = multistart(problems, s);
  s.threads = 2;
  const auto two = multistart(problems, s);
  REQUIRE(one.size() == 12);
  REQUIRE(two.size() == 12);
  for (std::size_t i = 0; i < one.size(); ++i) {
    CHECK(one[i].ran);
    CHECK(one[i].run.history.size() == two[i].run.history.size());
    CHECK(std::memcmp(&one[i].run.best.objective, &two[i].run.best.objective, sizeof(double)) == 0);
  }
  const std::size_t b1 = best_start(one), b2 = best_start(two);
  CHECK(b1 == b2);
  CHECK(one[b1].run.best_x[0] == Approx(-1.0).margin(0.05));  // the deeper well
  CHECK(one[b1].problem == 0);       // ties between identical problems go to the first
}

TEST_CASE("multistart: nothing ran means no best") {
  std::atomic<bool> cancel{true};
  MultistartSettings s;
  s.cancel = &cancel;
  const auto r = multistart({two_wells()}, s);
  CHECK(best_start(r) == r.size());
}

TEST_CASE("multistart: a stochastic algorithm (GN_ISRES) is reproducible from the seed on any thread count") {
  MultistartSettings s;
  s.nlopt.algorithm = "GN_ISRES";
  s.nlopt.max_evaluations = 300;
  s.starts = 3;
  s.seed = 11;
  s.threads = 1;
  const auto a = multistart({two_wells()}, s);
  s.threads = 2;
  const auto b = multistart({two_wells()}, s);
  const auto c = multistart({two_wells()}, s);
  REQUIRE(a.size() == 3);
  for (std::size_t i = 0; i < a.size(); ++i) {
    REQUIRE(a[i].run.history.size() == b[i].run.history.size());
    for (std::size_t k = 0; k < a[i].run.history.size(); ++k) {
      CHECK(a[i].run.history[k].x == b[i].run.history[k].x);
      CHECK(b[i].run.history[k].x == c[i].run.history[k].x);
    }
  }
  s.seed = 12;
  const auto d = multistart({two_wells()}, s);
  CHECK(d[0].run.history[5].x != a[0].run.history[5].x);
}
