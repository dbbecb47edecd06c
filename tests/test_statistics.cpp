#include <catch2/catch.hpp>

#include <cmath>

#include "uq/statistics.h"

using sadfor::uq::clopper_pearson;

namespace {

// Binomial tail sums by direct summation of the pmf (log-gamma), independent of the beta
// function route the implementation takes.
double pmf(std::size_t k, std::size_t n, double p) {
  const double lc = std::lgamma(n + 1.0) - std::lgamma(k + 1.0) - std::lgamma(n - k + 1.0);
  return std::exp(lc + k * std::log(p) + (n - k) * std::log1p(-p));
}
double at_least(std::size_t k, std::size_t n, double p) {
  double s = 0;
  for (std::size_t i = k; i <= n; ++i) s += pmf(i, n, p);
  return s;
}
double at_most(std::size_t k, std::size_t n, double p) {
  double s = 0;
  for (std::size_t i = 0; i <= k; ++i) s += pmf(i, n, p);
  return s;
}

}  // namespace

TEST_CASE("Clopper-Pearson bounds satisfy their defining tail equations", "[statistics]") {
  for (auto [k, n] : std::vector<std::pair<std::size_t, std::size_t>>{{1, 10}, {3, 50}, {17, 200}, {250, 4096}, {9, 10}}) {
    INFO("k " << k << " n " << n);
    const auto ci = clopper_pearson(k, n);
    CHECK(ci.estimate == Approx(double(k) / n));
    CHECK(at_least(k, n, ci.lower) == Approx(0.025).epsilon(1e-8));
    CHECK(at_most(k, n, ci.upper) == Approx(0.025).epsilon(1e-8));
    CHECK(ci.lower < ci.estimate);
    CHECK(ci.upper > ci.estimate);
  }
}

TEST_CASE("Clopper-Pearson at the edges: no failures and all failures", "[statistics]") {
  // k = 0: P(X = 0 | p) = (1 - p)^n = alpha/2 gives p_U = 1 - 0.025^(1/n).
  const auto none = clopper_pearson(0, 10);
  CHECK(none.lower == 0.0);
  CHECK(none.upper == Approx(1.0 - std::pow(0.025, 0.1)).epsilon(1e-12));
  const auto zero4096 = clopper_pearson(0, 4096);
  CHECK(zero4096.upper == Approx(1.0 - std::pow(0.025, 1.0 / 4096)).epsilon(1e-10));
  const auto all = clopper_pearson(10, 10);
  CHECK(all.upper == 1.0);
  CHECK(all.lower == Approx(std::pow(0.025, 0.1)).epsilon(1e-12));
  const auto ninety = clopper_pearson(0, 10, 0.9);
  CHECK(ninety.upper == Approx(1.0 - std::pow(0.05, 0.1)).epsilon(1e-12));
  CHECK_THROWS(clopper_pearson(3, 2));
  CHECK_THROWS(clopper_pearson(0, 0));
}

TEST_CASE("type-7 quantiles, mean and sample standard deviation on hand-computed data", "[statistics]") {
  const std::vector<double> v{1.0, 2.0, 3.0, 4.0};
  CHECK(sadfor::uq::quantile_sorted(v, 0.5) == 2.5);
  CHECK(sadfor::uq::quantile_sorted(v, 0.25) == 1.75);
  CHECK(sadfor::uq::quantile_sorted(v, 0.0) == 1.0);
  CHECK(sadfor::uq::quantile_sorted(v, 1.0) == 4.0);
  CHECK(sadfor::uq::quantile_sorted({5.0}, 0.99) == 5.0);
  CHECK(sadfor::uq::mean(v) == 2.5);
  CHECK(sadfor::uq::stddev(v) == Approx(std::sqrt(5.0 / 3.0)));
  CHECK(sadfor::uq::stddev({1.0}) == 0.0);
  CHECK_THROWS(sadfor::uq::quantile_sorted({}, 0.5));
}
