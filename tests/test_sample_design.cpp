#include <catch2/catch.hpp>

#include <algorithm>

#include "uq/sample_design.h"

using sadfor::uq::SamplingMethod;
using sadfor::uq::unit_sample;

TEST_CASE("unit samples are seeded, replicates are independent randomisations", "[sample_design]") {
  for (SamplingMethod m : {SamplingMethod::MonteCarlo, SamplingMethod::LatinHypercube, SamplingMethod::Sobol}) {
    INFO(to_string(m));
    const auto a = unit_sample(m, 64, 5, 42, 0);
    const auto again = unit_sample(m, 64, 5, 42, 0);
    const auto other = unit_sample(m, 64, 5, 42, 1);
    const auto seed2 = unit_sample(m, 64, 5, 43, 0);
    REQUIRE(a.size() == 64);
    CHECK(a == again);
    CHECK(a != other);
    CHECK(a != seed2);
    for (const auto& p : a) {
      REQUIRE(p.size() == 5);
      for (double c : p) {
        CHECK(c >= 0.0);
        CHECK(c < 1.0);
      }
    }
  }
}

TEST_CASE("Latin hypercube replicates keep one point per stratum - Sobol replicates keep the net property",
          "[sample_design]") {
  const auto lhs = unit_sample(SamplingMethod::LatinHypercube, 50, 3, 5, 2);
  for (std::size_t k = 0; k < 3; ++k) {
    std::vector<int> count(50, 0);
    for (const auto& p : lhs) ++count[static_cast<std::size_t>(p[k] * 50)];
    CHECK(std::all_of(count.begin(), count.end(), [](int c) { return c == 1; }));
  }
  const auto sob = unit_sample(SamplingMethod::Sobol, 64, 2, 5, 3);
  for (std::size_t k = 0; k < 2; ++k) {
    std::vector<int> count(64, 0);
    for (const auto& p : sob) ++count[static_cast<std::size_t>(p[k] * 64)];
    CHECK(std::all_of(count.begin(), count.end(), [](int c) { return c == 1; }));
  }
}

TEST_CASE("Monte Carlo points are uniform: the mean of 1e5 coordinates is 1/2 within 4 standard errors",
          "[sample_design]") {
  const auto pts = unit_sample(SamplingMethod::MonteCarlo, 100000, 1, 9, 0);
  double m = 0;
  for (const auto& p : pts) m += p[0];
  m /= pts.size();
  CHECK(std::abs(m - 0.5) < 4.0 * std::sqrt(1.0 / 12.0 / 1e5));
}

TEST_CASE("replicate seeds differ for neighbouring seeds and replicates and are never 0", "[sample_design]") {
  using sadfor::uq::replicate_seed;
  CHECK(replicate_seed(1, 0) != replicate_seed(1, 1));
  CHECK(replicate_seed(1, 1) != replicate_seed(2, 0));
  CHECK(replicate_seed(0, 0) != 0);
  CHECK(sadfor::uq::parse_sampling_method("lhs") == SamplingMethod::LatinHypercube);
  CHECK(sadfor::uq::parse_sampling_method("sobol") == SamplingMethod::Sobol);
  CHECK(sadfor::uq::parse_sampling_method("monte_carlo") == SamplingMethod::MonteCarlo);
  CHECK_FALSE(sadfor::uq::parse_sampling_method("halton"));
  CHECK_THROWS(unit_sample(SamplingMethod::MonteCarlo, 3, 0, 1, 0));
}
