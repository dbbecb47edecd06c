#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>

#include "uq/sobol_indices.h"

using sadfor::uq::saltelli_design;
using sadfor::uq::sobol_indices;

namespace {

// Ishigami function on [-pi, pi]^3 with a = 7, b = 0.1 and its analytic partial variances.
constexpr double a = 7.0, b = 0.1;
const double pi = std::numbers::pi;
double ishigami(const std::vector<double>& u) {
  const double x1 = -pi + 2 * pi * u[0], x2 = -pi + 2 * pi * u[1], x3 = -pi + 2 * pi * u[2];
  return std::sin(x1) + a * std::sin(x2) * std::sin(x2) + b * std::pow(x3, 4) * std::sin(x1);
}

}  // namespace

TEST_CASE("Ishigami (a = 7, b = 0.1): analytic indices lie within the bootstrap intervals", "[sobol_indices]") {
  const double pi4 = std::pow(pi, 4), pi8 = pi4 * pi4;
  const double v1 = 0.5 * std::pow(1.0 + b * pi4 / 5.0, 2);
  const double v2 = a * a / 8.0;
  const double v13 = 8.0 * b * b * pi8 / 225.0;
  const double v = v1 + v2 + v13;
  const double first[3] = {v1 / v, v2 / v, 0.0};
  const double total[3] = {(v1 + v13) / v, v2 / v, v13 / v};
  REQUIRE(first[0] == Approx(0.3139).epsilon(1e-3));
  REQUIRE(total[2] == Approx(0.2437).epsilon(1e-3));

  const auto design = saltelli_design(4096, 3, 17);
  REQUIRE(design.points.size() == 4096 * 5);
  std::vector<double> f;
  for (const auto& p : design.points) f.push_back(ishigami(p));
  sadfor::uq::SobolIndicesOptions opt;
  opt.bootstrap = 500;
  opt.seed = 3;
  const auto idx = sobol_indices(design, f, opt);
  for (int i = 0; i < 3; ++i) {
    INFO("x" << i + 1 << " first " << idx[i].first << " [" << idx[i].first_ci95[0] << ", " << idx[i].first_ci95[1]
              << "] total " << idx[i].total << " [" << idx[i].total_ci95[0] << ", " << idx[i].total_ci95[1] << "]");
    CHECK(first[i] >= idx[i].first_ci95[0]);
    CHECK(first[i] <= idx[i].first_ci95[1]);
    CHECK(total[i] >= idx[i].total_ci95[0]);
    CHECK(total[i] <= idx[i].total_ci95[1]);
    // The intervals are informative, not the whole of [0, 1].
    CHECK(idx[i].first_ci95[1] - idx[i].first_ci95[0] < 0.1);
    CHECK(idx[i].total_ci95[1] - idx[i].total_ci95[0] < 0.1);
  }
}

TEST_CASE("an additive linear function: first-order equals total equals c_i^2 / sum c^2", "[sobol_indices]") {
  const double c[3] = {1.0, 2.0, 0.5};
  const double sum2 = 1.0 + 4.0 + 0.25;
  const auto design = saltelli_design(2048, 3, 1);
  std::vector<double> f;
  for (const auto& p : design.points) f.push_back(c[0] * p[0] + c[1] * p[1] + c[2] * p[2]);
  const auto idx = sobol_indices(design, f, {});
  for (int i = 0; i < 3; ++i) {
    CHECK(idx[i].first == Approx(c[i] * c[i] / sum2).margin(0.01));
    CHECK(idx[i].total == Approx(c[i] * c[i] / sum2).margin(0.01));
  }
}

TEST_CASE("the Saltelli design: AB_i is A with column i from B", "[sobol_indices]") {
  const auto d = saltelli_design(8, 2, 4);
  REQUIRE(d.points.size() == 32);
  for (std::size_t r = 0; r < 8; ++r) {
    const auto& A = d.points[r];
    const auto& B = d.points[8 + r];
    const auto& AB0 = d.points[16 + r];
    const auto& AB1 = d.points[24 + r];
    CHECK(AB0 == std::vector<double>{B[0], A[1]});
    CHECK(AB1 == std::vector<double>{A[0], B[1]});
  }
}

TEST_CASE("sobol_indices refuses non-finite values, a size mismatch and a constant output", "[sobol_indices]") {
  const auto d = saltelli_design(16, 2, 4);
  std::vector<double> f(d.points.size(), 1.0);
  CHECK_THROWS_WITH(sobol_indices(d, f, {}), Catch::Contains("zero variance"));
  f[3] = std::nan("");
  CHECK_THROWS_WITH(sobol_indices(d, f, {}), Catch::Contains("not finite"));
  f.pop_back();
  CHECK_THROWS(sobol_indices(d, f, {}));
}
