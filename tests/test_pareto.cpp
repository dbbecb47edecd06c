// Tests of optimizer/pareto.{h,cpp}: dominance and the non-dominated front. Every expected front
// is worked out by hand in the comment above it, from the listed points.
#include <catch2/catch.hpp>

#include <limits>
#include <stdexcept>
#include <vector>

#include "optimizer/pareto.h"

using namespace sadfor::opt;

namespace {

using Points = std::vector<std::vector<double>>;
using Indices = std::vector<std::size_t>;

const Sense kMin = Sense::Minimize;
const Sense kMax = Sense::Maximize;
const double kNaN = std::numeric_limits<double>::quiet_NaN();

}  // namespace

TEST_CASE("senses print as min and max", "[pareto]") {
  CHECK(std::string(to_string(kMin)) == "min");
  CHECK(std::string(to_string(kMax)) == "max");
  CHECK(Objective{}.sense == kMin);
}

TEST_CASE("dominance follows the senses and needs one strict improvement", "[pareto]") {
  const std::vector<Sense> mm{kMin, kMin};
  CHECK(dominates({1, 2}, {2, 3}, mm));
  CHECK_FALSE(dominates({2, 3}, {1, 2}, mm));
  // Better in one, worse in the other: incomparable both ways.
  CHECK_FALSE(dominates({1, 3}, {2, 2}, mm));
  CHECK_FALSE(dominates({2, 2}, {1, 3}, mm));
  // A point does not dominate itself.
  CHECK_FALSE(dominates({1, 2}, {1, 2}, mm));

  const std::vector<Sense> mx{kMin, kMax};
  CHECK(dominates({1, 3}, {2, 2}, mx));
  CHECK_FALSE(dominates({1, 2}, {2, 3}, mx));
  CHECK(dominates({5, 7}, {3, 2}, {kMax, kMax}));
}

TEST_CASE("a tie in one objective still dominates (weak dominance)", "[pareto]") {
  const std::vector<Sense> mm{kMin, kMin};
  CHECK(dominates({1, 2}, {1, 3}, mm));
  CHECK_FALSE(dominates({1, 3}, {1, 2}, mm));
  // (1,2) ties (1,3) in the first objective and beats it in the second; it beats (2,2) in the
  // first and ties it in the second: it alone is left.
  CHECK(non_dominated({{1, 3}, {1, 2}, {2, 2}}, mm) == Indices{1});
}

TEST_CASE("one point is its own front, no points give an empty front", "[pareto]") {
  CHECK(non_dominated({{3, 4}}, {kMin, kMin}) == Indices{0});
  CHECK(non_dominated({}, {kMin, kMin}).empty());
}

TEST_CASE("two minimized objectives", "[pareto]") {
  // 2 = (3,4) is beaten by 1 = (2,3) in both; 4 = (5,5) by every other point; 5 = (2,6) by
  // 0 = (1,5) in both. 0, 1, 3 trade one objective for the other.
  const Points p{{1, 5}, {2, 3}, {3, 4}, {4, 1}, {5, 5}, {2, 6}};
  CHECK(non_dominated(p, {kMin, kMin}) == Indices{0, 1, 3});
}

TEST_CASE("mixed senses: minimize the first, maximize the second", "[pareto]") {
  // (cost, efficiency). 2 = (2,0.4) loses to 1 = (2,0.5) on efficiency at equal cost;
  // 3 = (3,0.5) loses to 1 on cost at equal efficiency. 5, 0, 1, 4 rise in both cost and efficiency.
  const Points p{{1, 0.2}, {2, 0.5}, {2, 0.4}, {3, 0.5}, {4, 0.9}, {0.5, 0.1}};
  CHECK(non_dominated(p, {kMin, kMax}) == Indices{0, 1, 4, 5});
  // The senses matter: with both minimized, 5 = (0.5,0.1) is lowest in both and beats all the
  // others; with both maximized 4 = (4,0.9) is.
  CHECK(non_dominated(p, {kMin, kMin}) == Indices{5});
  CHECK(non_dominated(p, {kMax, kMax}) == Indices{4});
}

TEST_CASE("exact duplicates keep their first occurrence only", "[pareto]") {
  const std::vector<Sense> mm{kMin, kMin};
  CHECK(non_dominated({{1, 2}, {2, 1}, {1, 2}, {2, 1}, {0, 5}}, mm) == Indices{0, 1, 4});
  // A dominated point stays dominated however often it occurs.
  CHECK(non_dominated({{3, 3}, {1, 1}, {3, 3}}, mm) == Indices{1});
  // All equal: one survivor.
  CHECK(non_dominated({{7, 7}, {7, 7}, {7, 7}}, mm) == Indices{0});
}

TEST_CASE("three objectives worked by hand", "[pareto]") {
  // Senses (min, min, max).
  //  0 (1,1,1): beaten by 1 (equal, equal, 2 > 1).
  //  1 (1,1,2): a dominator needs first <= 1, second <= 1, third >= 2; only 0 meets the first
  //             two and it has third 1. Kept.
  //  2 (0,3,0): beaten by 5 (equal, equal, 1 > 0).
  //  3 (2,0,0): only 3 itself has second <= 0. Kept.
  //  4 (2,2,2): beaten by 1 (1 < 2, 1 < 2, equal).
  //  5 (0,3,1): first <= 0 leaves 2, whose third 0 < 1. Kept.
  //  6 (3,3,3): no other point has third >= 3. Kept.
  const Points p{{1, 1, 1}, {1, 1, 2}, {0, 3, 0}, {2, 0, 0}, {2, 2, 2}, {0, 3, 1}, {3, 3, 3}};
  const std::vector<Sense> s{kMin, kMin, kMax};
  const Indices front = non_dominated(p, s);
  CHECK(front == Indices{1, 3, 5, 6});
  // By first objective: 5 (0), 1 (1), 3 (2), 6 (3).
  CHECK(sort_front(p, front) == Indices{5, 1, 3, 6});
}

TEST_CASE("points with NaN are never on the front and knock nothing off it", "[pareto]") {
  const std::vector<Sense> mm{kMin, kMin};
  CHECK_FALSE(dominates({kNaN, 0}, {1, 1}, mm));
  CHECK_FALSE(dominates({1, 1}, {kNaN, 2}, mm));
  CHECK_FALSE(dominates({0, 0}, {1, kNaN}, mm));
  // (NaN,0) would beat (1,1) if NaN passed as small; (2,NaN) is incomparable to everything.
  CHECK(non_dominated({{kNaN, 0}, {1, 1}, {2, kNaN}, {0, 5}}, mm) == Indices{1, 3});
  CHECK(non_dominated({{kNaN, kNaN}}, mm).empty());
}

TEST_CASE("infinite values are ordinary extremes", "[pareto]") {
  const double inf = std::numeric_limits<double>::infinity();
  CHECK(non_dominated({{-inf, 1}, {0, 1}, {1, 0}}, {kMin, kMin}) == Indices{0, 2});
}

TEST_CASE("sort_front orders by value, then the next objective, then index", "[pareto]") {
  const Points p{{1, 2}, {1, 1}, {0, 9}, {1, 1}};
  // (0,9) first; (1,1) twice, indices 1 then 3; then (1,2).
  CHECK(sort_front(p, {0, 1, 2, 3}) == Indices{2, 1, 3, 0});
  CHECK(sort_front(p, {3, 0, 2, 1}) == Indices{2, 1, 3, 0});
  CHECK(sort_front(p, {}).empty());
  // The order is by value alone: negative before positive, no senses involved.
  CHECK(sort_front({{3, 0}, {-1, 0}, {2, 0}}, {0, 1, 2}) == Indices{1, 2, 0});
  CHECK_THROWS_AS(sort_front(p, {0, 4}), std::out_of_range);
  CHECK_THROWS_AS(sort_front({{1, kNaN}}, {0}), std::invalid_argument);
}

TEST_CASE("size mismatches and missing objectives throw", "[pareto]") {
  const std::vector<Sense> mm{kMin, kMin};
  CHECK_THROWS_AS(dominates({1, 2}, {1}, mm), std::invalid_argument);
  CHECK_THROWS_AS(dominates({1}, {1, 2}, mm), std::invalid_argument);
  CHECK_THROWS_AS(dominates({1, 2, 3}, {1, 2, 3}, mm), std::invalid_argument);
  CHECK_THROWS_AS(dominates({}, {}, {}), std::invalid_argument);
  CHECK_THROWS_AS(non_dominated({{1, 2}, {1, 2, 3}}, mm), std::invalid_argument);
  CHECK_THROWS_AS(non_dominated({{1, 2}}, {kMin}), std::invalid_argument);
  CHECK_THROWS_AS(non_dominated({{}}, {}), std::invalid_argument);
}
