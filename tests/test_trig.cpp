// Tests of core/trig.h: sadfor::sincos against the library's std::sin and std::cos.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <random>

#include "core/trig.h"

using namespace sadfor;

TEST_CASE("sincos agrees with std::sin and std::cos to 2e-16 over the simulation's range") {
  std::mt19937_64 rng(12);
  double worst = 0;
  auto check = [&](double x) {
    const SinCos r = sincos(x);
    const double es = std::abs(r.s - std::sin(x)), ec = std::abs(r.c - std::cos(x));
    worst = std::max(worst, std::max(es, ec));
    // Well inside one ulp of 1 (2.2e-16); near a zero the error is relative to the argument's ulp.
    REQUIRE(es <= 2e-16);
    REQUIRE(ec <= 2e-16);
  };
  for (double range : {1.0, 10.0, 300.0, 1e4, 9.9e4}) {
    std::uniform_real_distribution<double> u(-range, range);
    for (int i = 0; i < 20000; ++i) check(u(rng));
  }
  // Quadrant boundaries, where the reduction changes k, and tiny arguments.
  const double pio2 = std::acos(-1.0) / 2;
  for (int k = -400; k <= 400; ++k) {
    const double x = k * pio2;
    check(x);
    check(std::nextafter(x, 1e9));
    check(std::nextafter(x, -1e9));
  }
  for (double x : {0.0, -0.0, 1e-300, 1e-8, -1e-8, 0.3, 0.785398163397448, -0.785398163397448}) check(x);
  INFO("worst absolute error " << worst);
  CHECK(worst <= 2e-16);
}

TEST_CASE("sincos: the identity sin^2 + cos^2 = 1 and odd/even symmetry") {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-500.0, 500.0);
  for (int i = 0; i < 10000; ++i) {
    const double x = u(rng);
    const SinCos a = sincos(x), b = sincos(-x);
    REQUIRE(std::abs(a.s * a.s + a.c * a.c - 1.0) <= 4e-16);
    REQUIRE(std::abs(a.s + b.s) <= 2e-16);
    REQUIRE(std::abs(a.c - b.c) <= 2e-16);
  }
}

TEST_CASE("sincos falls back to the library outside |x| < 1e5 and for non-finite x") {
  for (double x : {1e5, -2e6, 1e300}) {
    const SinCos r = sincos(x);
    CHECK(r.s == std::sin(x));
    CHECK(r.c == std::cos(x));
  }
  CHECK(std::isnan(sincos(std::numeric_limits<double>::infinity()).s));
  CHECK(std::isnan(sincos(std::numeric_limits<double>::quiet_NaN()).c));
}
