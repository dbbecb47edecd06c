#include <catch2/catch.hpp>

#include "uq/corners.h"

TEST_CASE("box vertices: 2^d points, vertex j takes the upper bound where bit i of j is set", "[corners]") {
  const auto v = sadfor::uq::box_vertices({0.0, 10.0, 100.0}, {1.0, 11.0, 101.0});
  REQUIRE(v.size() == 8);
  CHECK(v[0] == std::vector<double>{0.0, 10.0, 100.0});
  CHECK(v[5] == std::vector<double>{1.0, 10.0, 101.0});
  CHECK(v[7] == std::vector<double>{1.0, 11.0, 101.0});
  CHECK_THROWS(sadfor::uq::box_vertices({0.0, 0.0}, {1.0}));
  CHECK_THROWS_WITH(sadfor::uq::box_vertices(std::vector<double>(17, 0.0), std::vector<double>(17, 1.0)),
                    Catch::Contains("use one_at_a_time"));
}

TEST_CASE("one at a time: the centre, then each coordinate at its lower and upper bound", "[corners]") {
  const auto p = sadfor::uq::one_at_a_time({0.5, 5.0}, {0.0, 4.0}, {1.0, 6.0});
  REQUIRE(p.size() == 5);
  CHECK(p[0] == std::vector<double>{0.5, 5.0});
  CHECK(p[1] == std::vector<double>{0.0, 5.0});
  CHECK(p[2] == std::vector<double>{1.0, 5.0});
  CHECK(p[3] == std::vector<double>{0.5, 4.0});
  CHECK(p[4] == std::vector<double>{0.5, 6.0});
}
