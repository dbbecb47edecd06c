// Tests of optimizer/hypervolume against areas and volumes computed by hand.
#include <catch2/catch.hpp>

#include <stdexcept>

#include "optimizer/hypervolume.h"

using sadfor::opt::hypervolume;

TEST_CASE("hypervolume: two points in 2-D give the union of their rectangles") {
  // [1,3]x[2,3] and [2,3]x[1,3] overlap in [2,3]x[2,3]: 2 + 2 - 1 = 3.
  CHECK(hypervolume({{1, 2}, {2, 1}}, {3, 3}) == Approx(3.0).epsilon(1e-14));
  // A dominated point adds nothing.
  CHECK(hypervolume({{1, 2}, {2, 1}, {2.5, 2.5}}, {3, 3}) == Approx(3.0).epsilon(1e-14));
}

TEST_CASE("hypervolume: 3-D boxes and points outside the reference") {
  CHECK(hypervolume({{0, 0, 0}}, {1, 2, 3}) == Approx(6.0).epsilon(1e-14));
  // Two boxes [0,2]x[0,1]x[0,1] and [0,1]x[0,2]x[0,1] (reference 2,2,1): 2 + 2 - 1 = 3.
  CHECK(hypervolume({{0, 1, 0}, {1, 0, 0}}, {2, 2, 1}) == Approx(3.0).epsilon(1e-14));
  // A point on or beyond the reference in any objective is left out.
  CHECK(hypervolume({{0, 0, 0}, {0.5, 0.5, 5}}, {1, 1, 1}) == Approx(1.0).epsilon(1e-14));
  CHECK(hypervolume({{1, 0, 0}}, {1, 1, 1}) == 0.0);
  CHECK(hypervolume({}, {1, 1, 1}) == 0.0);
  CHECK_THROWS_AS(hypervolume({{0, 0}}, {1, 1, 1}), std::invalid_argument);
}
