// Tests of optimizer/golden_section.{h,cpp}: the minimum of closed-form functions to the bracket
// width, the evaluation count the golden ratio implies, and a minimum at the bracket's end.
#include <catch2/catch.hpp>

#include <cmath>

#include "optimizer/golden_section.h"

using sadfor::opt::golden_section;

TEST_CASE("golden_section finds the minimum of a parabola within the bracket width") {
  int calls = 0;
  const auto f = [&calls](double x) {
    ++calls;
    return (x - 0.3) * (x - 0.3) + 2.0;
  };
  const auto fit = golden_section(f, -1.0, 2.0, 1e-6);
  CHECK(std::abs(fit.x - 0.3) < 1e-6);
  CHECK(fit.objective == Approx(2.0).margin(1e-12));
  CHECK(fit.evaluations == calls);
  // The bracket shrinks by 0.618 per step: 3 * 0.618^k <= 1e-6 after k = 31 steps, plus the two
  // first points and the final midpoint.
  CHECK(fit.evaluations == 31 + 3);
}

TEST_CASE("golden_section on a non-smooth function and a minimum at the end of the bracket") {
  const auto v = golden_section([](double x) { return std::abs(x - 1.25); }, 0.0, 4.0, 1e-8);
  CHECK(std::abs(v.x - 1.25) < 1e-8);
  const auto edge = golden_section([](double x) { return x; }, 2.0, 3.0, 1e-6);
  CHECK(edge.x - 2.0 < 1e-6);
  CHECK(edge.x >= 2.0);
}
