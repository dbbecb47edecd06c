#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>

#include "uq/input_model.h"
#include "uq/sample_design.h"

using sadfor::uq::DistributionKind;
using sadfor::uq::DistributionSpec;
using sadfor::uq::InputModel;
using sadfor::uq::UncertainInput;

namespace {

UncertainInput normal_input(const std::string& key, double mean, double std) {
  UncertainInput in;
  in.key = key;
  in.distribution.kind = DistributionKind::Normal;
  in.distribution.mean = mean;
  in.distribution.std = std;
  return in;
}

UncertainInput uniform_input(const std::string& key) {
  UncertainInput in;
  in.key = key;
  in.distribution.kind = DistributionKind::Uniform;
  in.distribution.lower = 0.0;
  in.distribution.upper = 1.0;
  return in;
}

double pearson(const std::vector<std::vector<double>>& x, std::size_t i, std::size_t j) {
  double mi = 0, mj = 0;
  for (const auto& p : x) {
    mi += p[i];
    mj += p[j];
  }
  mi /= x.size();
  mj /= x.size();
  double sij = 0, sii = 0, sjj = 0;
  for (const auto& p : x) {
    sij += (p[i] - mi) * (p[j] - mj);
    sii += (p[i] - mi) * (p[i] - mi);
    sjj += (p[j] - mj) * (p[j] - mj);
  }
  return sij / std::sqrt(sii * sjj);
}

Eigen::MatrixXd example_correlation() {
  Eigen::MatrixXd r(3, 3);
  r << 1.0, 0.8, -0.3, 0.8, 1.0, 0.1, -0.3, 0.1, 1.0;
  return r;
}

}  // namespace

TEST_CASE("the Gaussian copula reproduces its correlation matrix on normal marginals", "[input_model]") {
  const InputModel model({normal_input("a", 1.0, 2.0), normal_input("b", -3.0, 0.5), normal_input("c", 0.0, 1.0)},
                         example_correlation());
  REQUIRE(model.correlated());
  const auto u = sadfor::uq::unit_sample(sadfor::uq::SamplingMethod::MonteCarlo, 40000, 3, 7, 0);
  std::vector<std::vector<double>> x;
  for (const auto& p : u) x.push_back(model.from_unit(p));
  // The standard error of a sample correlation is about (1 - rho^2) / sqrt(n) <= 0.005.
  CHECK(pearson(x, 0, 1) == Approx(0.8).margin(0.015));
  CHECK(pearson(x, 0, 2) == Approx(-0.3).margin(0.015));
  CHECK(pearson(x, 1, 2) == Approx(0.1).margin(0.015));
}

TEST_CASE("with uniform marginals the copula gives Spearman's rho = (6/pi) asin(rho/2)", "[input_model]") {
  const InputModel model({uniform_input("a"), uniform_input("b"), uniform_input("c")}, example_correlation());
  const auto u = sadfor::uq::unit_sample(sadfor::uq::SamplingMethod::MonteCarlo, 40000, 3, 11, 0);
  std::vector<std::vector<double>> x;
  for (const auto& p : u) x.push_back(model.from_unit(p));
  // Uniform marginals are their own ranks, so their Pearson correlation is Spearman's rho.
  auto spearman = [](double rho) { return 6.0 / std::numbers::pi * std::asin(rho / 2.0); };
  CHECK(pearson(x, 0, 1) == Approx(spearman(0.8)).margin(0.015));
  CHECK(pearson(x, 0, 2) == Approx(spearman(-0.3)).margin(0.015));
  CHECK(pearson(x, 1, 2) == Approx(spearman(0.1)).margin(0.015));
}

TEST_CASE("independent inputs map unit coordinates straight through each marginal's quantile", "[input_model]") {
  const InputModel model({normal_input("design.b_mm", 4.2, 0.01), uniform_input("model.mu")}, Eigen::MatrixXd());
  CHECK_FALSE(model.correlated());
  const std::vector<double> u{0.975, 0.25};
  const auto x = model.from_unit(u);
  CHECK(x[0] == Approx(4.2 + 0.01 * 1.959963984540054).epsilon(1e-14));
  CHECK(x[1] == 0.25);
  const std::vector<double> z{1.0, 0.0};
  const auto xz = model.from_standard_normal(z);
  CHECK(xz[0] == Approx(4.21).epsilon(1e-14));
  CHECK(xz[1] == Approx(0.5).epsilon(1e-14));
}

TEST_CASE("bad input models are refused with the entry and the rule", "[input_model]") {
  auto three = [] {
    return std::vector<UncertainInput>{normal_input("a", 0, 1), normal_input("b", 0, 1), normal_input("c", 0, 1)};
  };
  Eigen::MatrixXd r = example_correlation();
  Eigen::MatrixXd not_pd(3, 3);
  not_pd << 1.0, 0.9, 0.9, 0.9, 1.0, -0.9, 0.9, -0.9, 1.0;
  CHECK_THROWS_WITH(InputModel(three(), not_pd), Catch::Contains("must be positive definite"));
  Eigen::MatrixXd asym = r;
  asym(0, 1) = 0.5;
  CHECK_THROWS_WITH(InputModel(three(), asym), Catch::StartsWith("correlation[0][1]: 0.5: must equal correlation[1][0]"));
  Eigen::MatrixXd diag = r;
  diag(2, 2) = 2.0;
  CHECK_THROWS_WITH(InputModel(three(), diag), Catch::StartsWith("correlation[2][2]: 2: the diagonal must be 1"));
  Eigen::MatrixXd one = r;
  one(0, 1) = one(1, 0) = 1.0;
  CHECK_THROWS_WITH(InputModel(three(), one), Catch::StartsWith("correlation[0][1]: 1: must lie in (-1, 1)"));
  CHECK_THROWS_WITH(InputModel(three(), Eigen::MatrixXd::Identity(2, 2)), Catch::StartsWith("correlation: 2x2: must be 3x3"));
  auto dup = three();
  dup[2].key = "a";
  CHECK_THROWS_WITH(InputModel(dup, Eigen::MatrixXd()), "a: given twice: each input may appear once");
  auto bad = three();
  bad[1].distribution.std = 0.0;
  CHECK_THROWS_WITH(InputModel(bad, Eigen::MatrixXd()), "b: std: 0: must be finite and > 0");
  CHECK_THROWS(InputModel({}, Eigen::MatrixXd()));
}
