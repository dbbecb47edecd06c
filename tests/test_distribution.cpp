#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>

#include "uq/distribution.h"

using sadfor::uq::Distribution;
using sadfor::uq::DistributionKind;
using sadfor::uq::DistributionSpec;

namespace {

DistributionSpec spec(DistributionKind kind) {
  DistributionSpec s;
  s.kind = kind;
  return s;
}

// Mean and standard deviation by the midpoint rule over the quantile function, E g(X) =
// integral_0^1 g(F^-1(u)) du: an independent check of the closed-form moments.
std::pair<double, double> moments_by_quantile(const Distribution& d, int n = 200000) {
  double m = 0.0, m2 = 0.0;
  for (int i = 0; i < n; ++i) {
    const double x = d.quantile((i + 0.5) / n);
    m += x;
    m2 += x * x;
  }
  m /= n;
  m2 /= n;
  return {m, std::sqrt(m2 - m * m)};
}

}  // namespace

TEST_CASE("standard normal CDF and quantile match tabulated values and invert each other", "[distribution]") {
  using sadfor::uq::standard_normal_cdf;
  using sadfor::uq::standard_normal_quantile;
  CHECK(standard_normal_quantile(0.975) == Approx(1.959963984540054).epsilon(1e-14));
  CHECK(standard_normal_quantile(0.025) == Approx(-1.959963984540054).epsilon(1e-14));
  CHECK(standard_normal_cdf(-3.5) == Approx(2.3262907903552504e-4).epsilon(1e-12));
  for (double p : {1e-12, 1e-6, 0.01, 0.3, 0.5, 0.7, 0.99, 1 - 1e-9}) {
    CHECK(standard_normal_cdf(standard_normal_quantile(p)) == Approx(p).epsilon(1e-11));
  }
  // u = 0 and u = 1 are clamped, not infinite.
  CHECK(std::isfinite(standard_normal_quantile(0.0)));
  CHECK(std::isfinite(standard_normal_quantile(1.0)));
  CHECK(standard_normal_quantile(0.0) < -8.0);
  CHECK(standard_normal_quantile(1.0) > 8.0);
}

TEST_CASE("every continuous family: cdf(quantile(u)) = u and moments equal the quantile integral", "[distribution]") {
  std::vector<DistributionSpec> specs;
  DistributionSpec u = spec(DistributionKind::Uniform);
  u.lower = 0.05;
  u.upper = 0.15;
  specs.push_back(u);
  DistributionSpec n = spec(DistributionKind::Normal);
  n.mean = 4.2;
  n.std = 0.01 / 3;
  specs.push_back(n);
  DistributionSpec t = spec(DistributionKind::TruncatedNormal);
  t.mean = 1.0;
  t.std = 2.0;
  t.lower = 0.0;
  t.upper = 3.0;
  specs.push_back(t);
  DistributionSpec tr = t;  // the interval above the mean: sampled through its mirror image
  tr.lower = 4.0;
  tr.upper = 9.0;
  specs.push_back(tr);
  DistributionSpec ln = spec(DistributionKind::Lognormal);
  ln.mean = 2.0;
  ln.std = 0.5;
  specs.push_back(ln);
  DistributionSpec tri = spec(DistributionKind::Triangular);
  tri.lower = 0.0;
  tri.mode = 0.1;
  tri.upper = 0.4;
  specs.push_back(tri);
  for (const DistributionSpec& s : specs) {
    INFO(to_string(s.kind) << " lower " << s.lower << " upper " << s.upper);
    const Distribution d(s);
    for (double p : {0.001, 0.1, 0.37, 0.5, 0.8, 0.999}) {
      const double x = d.quantile(p);
      CHECK(d.cdf(x) == Approx(p).epsilon(1e-9));
      CHECK(x >= d.support_lower());
      CHECK(x <= d.support_upper());
    }
    CHECK(d.quantile(0.2) < d.quantile(0.6));
    const auto [m, sd] = moments_by_quantile(d);
    CHECK(d.mean() == Approx(m).epsilon(1e-5).margin(1e-9));
    CHECK(d.stddev() == Approx(sd).epsilon(1e-3));
  }
}

TEST_CASE("lognormal mean and std are those of the variable, not of its logarithm", "[distribution]") {
  DistributionSpec s = spec(DistributionKind::Lognormal);
  s.mean = 0.1;
  s.std = 0.03;
  const Distribution d(s);
  const auto [m, sd] = moments_by_quantile(d, 400000);
  CHECK(m == Approx(0.1).epsilon(1e-4));
  CHECK(sd == Approx(0.03).epsilon(2e-3));
  // The median is exp(mu) = mean / sqrt(1 + cv^2).
  CHECK(d.quantile(0.5) == Approx(0.1 / std::sqrt(1.0 + 0.09)).epsilon(1e-12));
}

TEST_CASE("truncated normal mirrors: the interval above the mean equals the reflected one below", "[distribution]") {
  DistributionSpec above = spec(DistributionKind::TruncatedNormal);
  above.mean = 0.0;
  above.std = 1.0;
  above.lower = 5.0;
  above.upper = 7.0;
  DistributionSpec below = above;
  below.lower = -7.0;
  below.upper = -5.0;
  const Distribution a(above), b(below);
  for (double p : {0.01, 0.5, 0.99}) CHECK(a.quantile(p) == Approx(-b.quantile(1.0 - p)).epsilon(1e-9));
  // Far in the tail the naive CDF difference would have cancelled to a few digits.
  CHECK(a.quantile(0.5) > 5.0);
  CHECK(a.quantile(0.5) < 5.3);
}

TEST_CASE("discrete distribution: weights normalised, quantile is the smallest value reaching u", "[distribution]") {
  DistributionSpec s = spec(DistributionKind::Discrete);
  s.values = {0.0, 0.3, 0.5};
  s.weights = {1.0, 2.0, 1.0};
  const Distribution d(s);
  CHECK(d.quantile(0.1) == 0.0);
  CHECK(d.quantile(0.25) == 0.0);
  CHECK(d.quantile(0.26) == 0.3);
  CHECK(d.quantile(0.75) == 0.3);
  CHECK(d.quantile(0.76) == 0.5);
  CHECK(d.cdf(0.3) == Approx(0.75));
  CHECK(d.cdf(-1.0) == 0.0);
  CHECK(d.mean() == Approx(0.275));
  CHECK(d.stddev() == Approx(std::sqrt(0.25 * 0.275 * 0.275 + 0.5 * 0.025 * 0.025 + 0.25 * 0.225 * 0.225)));
}

TEST_CASE("validate names the field, the value and the rule", "[distribution]") {
  DistributionSpec n = spec(DistributionKind::Normal);
  n.std = -1.0;
  REQUIRE(n.validate());
  CHECK(*n.validate() == "std: -1: must be finite and > 0");
  CHECK_THROWS_WITH(Distribution(n), "std: -1: must be finite and > 0");
  n.std = 0.0;
  CHECK(n.validate());
  DistributionSpec u = spec(DistributionKind::Uniform);
  u.lower = 2.0;
  u.upper = 1.0;
  CHECK(u.validate()->rfind("upper: 1: must be > lower", 0) == 0);
  DistributionSpec t = spec(DistributionKind::TruncatedNormal);
  t.lower = 40.0;
  t.upper = 41.0;
  CHECK(t.validate()->find("less than 1e-12") != std::string::npos);
  DistributionSpec tri = spec(DistributionKind::Triangular);
  tri.lower = 0.0;
  tri.upper = 1.0;
  tri.mode = 2.0;
  CHECK(tri.validate()->rfind("mode: 2:", 0) == 0);
  DistributionSpec ln = spec(DistributionKind::Lognormal);
  ln.mean = 0.0;
  CHECK(ln.validate()->rfind("mean: 0:", 0) == 0);
  DistributionSpec d = spec(DistributionKind::Discrete);
  CHECK(d.validate());
  d.values = {1.0, 1.0};
  d.weights = {1.0, 1.0};
  CHECK(d.validate()->rfind("values[1]: 1: values must be strictly increasing", 0) == 0);
  d.values = {1.0, 2.0};
  d.weights = {1.0};
  CHECK(d.validate()->rfind("weights: 1:", 0) == 0);
  d.weights = {0.0, 0.0};
  CHECK(d.validate()->rfind("weights: 0: must have a positive", 0) == 0);
  d.weights = {1.0, -1.0};
  CHECK(d.validate()->rfind("weights[1]: -1:", 0) == 0);
}

TEST_CASE("distribution names parse and print", "[distribution]") {
  using sadfor::uq::parse_distribution_kind;
  for (auto k : {DistributionKind::Uniform, DistributionKind::Normal, DistributionKind::TruncatedNormal,
                 DistributionKind::Lognormal, DistributionKind::Triangular, DistributionKind::Discrete}) {
    CHECK(parse_distribution_kind(to_string(k)) == k);
  }
  CHECK_FALSE(parse_distribution_kind("gaussian"));
}
