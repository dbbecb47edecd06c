#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

#include <boost/math/distributions/chi_squared.hpp>

#include "uq/distribution.h"
#include "uq/subset_simulation.h"

using sadfor::uq::BatchLimitState;
using sadfor::uq::SubsetOptions;
using sadfor::uq::SubsetResult;
using sadfor::uq::subset_simulation;

namespace {

BatchLimitState pointwise(std::function<double(const std::vector<double>&)> g) {
  return [g](const std::vector<std::vector<double>>& z) {
    std::vector<double> out;
    out.reserve(z.size());
    for (const auto& p : z) out.push_back(g(p));
    return out;
  };
}

struct OverSeeds {
  double mean = 0.0;
  double sample_cov = 0.0;    // c.o.v. of the estimates across seeds
  double reported_cov = 0.0;  // mean of the c.o.v. each run reports
  double evaluations = 0.0;
};

OverSeeds over_seeds(std::size_t dim, const BatchLimitState& g, SubsetOptions opt, int seeds) {
  std::vector<double> p;
  OverSeeds s;
  for (int i = 0; i < seeds; ++i) {
    opt.seed = 1000 + i;
    const SubsetResult r = subset_simulation(dim, g, opt);
    REQUIRE(r.reached_failure_domain);
    p.push_back(r.probability);
    s.reported_cov += r.cov / seeds;
    s.evaluations += double(r.evaluations) / seeds;
  }
  for (double v : p) s.mean += v / seeds;
  double var = 0;
  for (double v : p) var += (v - s.mean) * (v - s.mean) / (seeds - 1);
  s.sample_cov = std::sqrt(var) / s.mean;
  return s;
}

}  // namespace

TEST_CASE("subset simulation: linear Gaussian limit state with beta = 3.5 in 10 dimensions", "[subset_simulation]") {
  // g = beta - sum(z) / sqrt(d): P(g <= 0) = Phi(-beta) = 2.326e-4 exactly.
  const double beta = 3.5, exact = sadfor::uq::standard_normal_cdf(-beta);
  const std::size_t d = 10;
  const auto g = pointwise([&](const std::vector<double>& z) {
    double s = 0;
    for (double v : z) s += v;
    return beta - s / std::sqrt(double(d));
  });
  SubsetOptions opt;
  opt.samples_per_level = 1000;
  const int seeds = 20;
  const OverSeeds s = over_seeds(d, g, opt, seeds);
  // Each estimate is within 2 c.o.v. of the truth on average: the mean over 20 seeds lies within 2
  // standard errors of the mean (the c.o.v. / sqrt 20); the estimator's O(1/N) bias is far smaller.
  CHECK(std::abs(s.mean - exact) < 2.0 * s.reported_cov / std::sqrt(double(seeds)) * exact);
  // The reported c.o.v. describes the scatter over seeds (within a factor of 2).
  CHECK(s.sample_cov < 2.0 * s.reported_cov);
  CHECK(s.sample_cov > 0.5 * s.reported_cov);
  // 4 levels: 1000 + 3 x 900 evaluations (levels end near p0^3 = 1e-3, then p ~ 0.23).
  CHECK(s.evaluations < 5000);
}

TEST_CASE("subset simulation: nonlinear limit state outside a sphere (chi-squared tail)", "[subset_simulation]") {
  // g = c - |z|^2 in 4 dimensions: P(g <= 0) = P(chi2_4 >= c), failure in every direction.
  const std::size_t d = 4;
  const double c = 20.0;
  const double exact = boost::math::cdf(boost::math::complement(boost::math::chi_squared_distribution<double>(d), c));
  REQUIRE(exact == Approx(4.994e-4).epsilon(1e-3));
  const auto g = pointwise([&](const std::vector<double>& z) {
    double s = 0;
    for (double v : z) s += v * v;
    return c - s;
  });
  SubsetOptions opt;
  opt.samples_per_level = 1000;
  const int seeds = 20;
  const OverSeeds s = over_seeds(d, g, opt, seeds);
  CHECK(std::abs(s.mean - exact) < 2.0 * s.reported_cov / std::sqrt(double(seeds)) * exact);
  CHECK(s.sample_cov < 2.0 * s.reported_cov);
}

TEST_CASE("subset simulation: definite failures at -inf, determinism, and the level bound", "[subset_simulation]") {
  // A run that does not arm is g = -inf: P = P(z_0 > 3) = Phi(-3) here, with g finite elsewhere.
  const auto g = pointwise([](const std::vector<double>& z) {
    return z[0] > 3.0 ? -std::numeric_limits<double>::infinity() : 3.0 - z[0];
  });
  SubsetOptions opt;
  opt.samples_per_level = 2000;
  opt.seed = 5;
  const SubsetResult a = subset_simulation(2, g, opt);
  const SubsetResult b = subset_simulation(2, g, opt);
  CHECK(a.probability == b.probability);
  CHECK(a.g == b.g);
  CHECK(a.probability == Approx(sadfor::uq::standard_normal_cdf(-3.0)).epsilon(3.0 * a.cov));
  CHECK(a.lower95 < a.probability);
  CHECK(a.upper95 > a.probability);
  CHECK(a.evaluations == a.g.size());
  CHECK(a.z.size() == a.g.size());

  // Out of levels before the failure domain: after level 0 and two MCMC levels the last threshold b_3
  // is still positive, so P(F) <= P(g <= b_3) = p0^3 is what is reported, flagged.
  const auto far = pointwise([](const std::vector<double>& z) { return 9.0 - z[0]; });
  opt.max_levels = 2;
  const SubsetResult bound = subset_simulation(1, far, opt);
  CHECK_FALSE(bound.reached_failure_domain);
  CHECK(bound.probability == Approx(0.001));
  CHECK(bound.upper95 == bound.probability);
  CHECK(bound.levels.size() == 3);
  // Each MCMC level evaluates at most N - p0 N candidates (a candidate no component of which moved
  // is not evaluated again).
  CHECK(bound.evaluations <= 2000 + 2 * 1800);
  CHECK(bound.evaluations > 2000 + 1800);
}

TEST_CASE("subset simulation with few, short chains keeps gamma >= 0 and a finite c.o.v.", "[subset_simulation]") {
  // N = 20, p0 = 0.1: two chains of ten states, where the sample estimate of gamma can fall below -1.
  const auto g = pointwise([](const std::vector<double>& z) { return 2.5 - z[0]; });
  for (std::uint64_t seed = 1; seed <= 30; ++seed) {
    SubsetOptions opt;
    opt.samples_per_level = 20;
    opt.seed = seed;
    const SubsetResult r = subset_simulation(1, g, opt);
    for (const auto& level : r.levels) CHECK(level.gamma >= 0.0);
    CHECK(std::isfinite(r.cov));
    CHECK(r.lower95 <= r.probability);
    CHECK(r.upper95 >= r.probability);
  }
}

TEST_CASE("subset options are validated - a NaN limit state is an error", "[subset_simulation]") {
  SubsetOptions opt;
  opt.p0 = 0.3;
  CHECK(opt.validate()->rfind("p0: 0.29999999999999999: p0 * samples_per_level", 0) == 0);
  opt.p0 = 0.7;
  CHECK(opt.validate()->rfind("p0: 0.69999999999999996: must lie in (0, 0.5]", 0) == 0);
  opt = SubsetOptions();
  opt.samples_per_level = 5;
  CHECK(opt.validate());
  opt = SubsetOptions();
  opt.proposal_std = 0.0;
  CHECK(opt.validate());
  opt = SubsetOptions();
  CHECK_FALSE(opt.validate());
  const auto nan = pointwise([](const std::vector<double>&) { return std::nan(""); });
  CHECK_THROWS(subset_simulation(1, nan, opt));
}
