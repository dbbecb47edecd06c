// Tests of optimizer/sampling.{h,cpp}: grid order, linspace, the Latin hypercube's stratification
// and reproducibility, and the Sobol sequence against its first points worked out by hand from the
// Joe-Kuo direction numbers, its dyadic balance and the digital shift.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <vector>

#include "optimizer/sampling.h"

using namespace sadfor::opt;

namespace {

using Sample = std::vector<std::vector<double>>;
using Tuples = std::vector<std::vector<std::size_t>>;

/// Stratum k with k/n <= u < (k+1)/n, both bounds computed in double as the header states; the
/// floor only gives the first guess, the loops settle rounding at the bounds.
std::size_t stratum_of(double u, std::size_t n) {
  const double dn = static_cast<double>(n);
  auto k = static_cast<std::size_t>(std::floor(u * dn));
  while (k > 0 && static_cast<double>(k) / dn > u) --k;
  while (static_cast<double>(k + 1) / dn <= u) ++k;
  return k;
}

/// Every coordinate lies in [0,1) and, in every dimension, each of the `bins` equal intervals
/// [j/bins, (j+1)/bins) holds exactly one point.
void check_one_per_interval(const Sample& s, std::size_t dims, std::size_t bins) {
  REQUIRE(s.size() == bins);
  for (std::size_t d = 0; d < dims; ++d) {
    std::vector<int> hits(bins, 0);
    for (const auto& p : s) {
      REQUIRE(p.size() == dims);
      REQUIRE(p[d] >= 0.0);
      REQUIRE(p[d] < 1.0);
      ++hits[stratum_of(p[d], bins)];
    }
    for (std::size_t j = 0; j < bins; ++j) {
      INFO("dimension " << d << ", interval " << j);
      CHECK(hits[j] == 1);
    }
  }
}

/// A coordinate in [0,1) that is a multiple of 2^-53 as its 53-bit integer numerator.
std::uint64_t bits53(double u) {
  return static_cast<std::uint64_t>(u * 0x1.0p53);
}

}  // namespace

TEST_CASE("grid indices run row-major, first dimension slowest", "[sampling][grid]") {
  CHECK(grid_indices({2, 3}) == Tuples{{0, 0}, {0, 1}, {0, 2}, {1, 0}, {1, 1}, {1, 2}});
  CHECK(grid_indices({3}) == Tuples{{0}, {1}, {2}});
  CHECK(grid_indices({1}) == Tuples{{0}});
  CHECK(grid_indices({2, 1, 2}) == Tuples{{0, 0, 0}, {0, 0, 1}, {1, 0, 0}, {1, 0, 1}});
  CHECK(grid_indices({10, 10}, 100).size() == 100);
}

TEST_CASE("grid indices reject empty, zero-level and oversized grids", "[sampling][grid]") {
  CHECK_THROWS_AS(grid_indices({}), std::invalid_argument);
  CHECK_THROWS_AS(grid_indices({2, 0}), std::invalid_argument);
  CHECK_THROWS_AS(grid_indices({10, 10}, 99), std::invalid_argument);
  // The product would overflow std::size_t; the check must catch it before allocating.
  const std::size_t huge = std::numeric_limits<std::size_t>::max();
  CHECK_THROWS_AS(grid_indices({huge, 2}, huge), std::invalid_argument);
}

TEST_CASE("linspace hits both endpoints and spaces evenly", "[sampling][linspace]") {
  CHECK(linspace(0.0, 1.0, 5) == std::vector<double>{0.0, 0.25, 0.5, 0.75, 1.0});
  CHECK(linspace(3.0, 7.0, 1) == std::vector<double>{3.0});
  CHECK(linspace(3.0, 7.0, 0).empty());

  // 0.1 and 0.7 are not dyadic: the endpoints must still come back as the very same doubles.
  const std::vector<double> v = linspace(0.1, 0.7, 7);
  REQUIRE(v.size() == 7);
  CHECK(v.front() == 0.1);
  CHECK(v.back() == 0.7);
  for (std::size_t i = 1; i < v.size(); ++i) CHECK(v[i] - v[i - 1] == Approx(0.1).margin(1e-15));

  const std::vector<double> down = linspace(2.0, -1.0, 4);
  REQUIRE(down.size() == 4);
  CHECK(down[0] == 2.0);
  CHECK(down[1] == Approx(1.0).margin(1e-15));
  CHECK(down[2] == Approx(0.0).margin(1e-15));
  CHECK(down[3] == -1.0);
}

TEST_CASE("scale maps the unit interval onto [lo, hi]", "[sampling][scale]") {
  CHECK(scale(0.0, 2.0, 5.0) == 2.0);
  CHECK(scale(1.0, 2.0, 5.0) == 5.0);
  CHECK(scale(0.5, 2.0, 5.0) == 3.5);
  CHECK(scale(0.25, -4.0, 4.0) == -2.0);
  CHECK(scale(0.25, 4.0, -4.0) == 2.0);
  CHECK(scale(1.0, 0.1, 0.7) == 0.7);
}

TEST_CASE("Latin hypercube puts one point in each stratum of every dimension", "[sampling][lhs]") {
  check_one_per_interval(latin_hypercube(10, 3, 42), 3, 10);
  check_one_per_interval(latin_hypercube(1000, 5, 7), 5, 1000);
  check_one_per_interval(latin_hypercube(1, 4, 1), 4, 1);
}

TEST_CASE("Latin hypercube is reproducible and seed dependent", "[sampling][lhs]") {
  const Sample a = latin_hypercube(50, 4, 123);
  CHECK(a == latin_hypercube(50, 4, 123));
  CHECK(a != latin_hypercube(50, 4, 124));
  // The strata are permuted per dimension, not shared between them.
  std::size_t same = 0;
  for (const auto& p : a) same += stratum_of(p[0], 50) == stratum_of(p[1], 50);
  CHECK(same < 50);
}

TEST_CASE("Latin hypercube is pinned to raw mt19937_64 output", "[sampling][lhs]") {
  // With n = 1 there is no permutation draw and the only coordinate is the first engine output
  // as a 53-bit fraction. The first output of std::mt19937_64 seeded with 5489 (its default seed)
  // is 14514284786278117030, whose top 53 bits are 7087053118299861. A change to a standard
  // distribution or another engine would move this value.
  CHECK(latin_hypercube(1, 1, 5489)[0][0] == 7087053118299861.0 * 0x1.0p-53);
}

TEST_CASE("Latin hypercube arguments", "[sampling][lhs]") {
  CHECK(latin_hypercube(0, 3, 1).empty());
  CHECK_THROWS_AS(latin_hypercube(5, 0, 1), std::invalid_argument);
  CHECK_THROWS_AS(latin_hypercube(0, 0, 1), std::invalid_argument);
}

// Hand derivation. Dimension 1 has direction numbers v_k = 2^-k. Dimension 2 (Joe-Kuo: degree
// s = 1, a = 0, m_1 = 1, polynomial x + 1) has m_k = 2 m_{k-1} xor m_{k-1}: m = 1, 3, 5, 15, so
// v = 1/2, 3/4, 5/8, 15/16. Dimension 3 (s = 2, a = 1, m = 1, 3, polynomial x^2 + x + 1) has
// m_3 = 2 m_2 xor 4 m_1 xor m_1 = 3, so v = 1/2, 3/4, 3/8. Point i is the xor of the v_k over the set
// bits k of its Gray code i xor (i >> 1) = 0, 1, 3, 2, 6, 7, 5, 4 for i = 0..7.
// These agree with the 2-D list in the boost/random/sobol.hpp documentation (after its origin).
TEST_CASE("plain Sobol reproduces the hand-derived first points", "[sampling][sobol]") {
  const Sample expected2{{0.0, 0.0},     {0.5, 0.5},     {0.75, 0.25},  {0.25, 0.75},
                         {0.375, 0.375}, {0.875, 0.875}, {0.625, 0.125}, {0.125, 0.625}};
  CHECK(sobol(8, 2, 0, 0) == expected2);

  const Sample expected3{{0.0, 0.0, 0.0},       {0.5, 0.5, 0.5},       {0.75, 0.25, 0.25},
                         {0.25, 0.75, 0.75},    {0.375, 0.375, 0.625}, {0.875, 0.875, 0.125},
                         {0.625, 0.125, 0.875}, {0.125, 0.625, 0.375}};
  CHECK(sobol(8, 3, 0, 0) == expected3);

  // skip counts points of the same sequence, the origin being point 0.
  CHECK(sobol(1, 2, 1, 0) == Sample{{0.5, 0.5}});
  CHECK(sobol(3, 2, 4, 0) == Sample{{0.375, 0.375}, {0.875, 0.875}, {0.625, 0.125}});
  CHECK(sobol(1, 1, 0, 0) == Sample{{0.0}});
}

TEST_CASE("a skipped Sobol start equals the tail of the full sequence", "[sampling][sobol]") {
  const Sample full = sobol(1037, 4, 0, 0);
  const Sample tail = sobol(37, 4, 1000, 0);
  REQUIRE(tail.size() == 37);
  for (std::size_t i = 0; i < tail.size(); ++i) CHECK(tail[i] == full[1000 + i]);
}

TEST_CASE("2^k Sobol points put one point in each dyadic interval of length 2^-k", "[sampling][sobol]") {
  check_one_per_interval(sobol(64, 6, 0, 0), 6, 64);
  check_one_per_interval(sobol(1024, 3, 0, 0), 3, 1024);
  // Any block starting at a multiple of 2^k is balanced too.
  check_one_per_interval(sobol(64, 6, 128, 0), 6, 64);
  // The digital shift moves intervals onto intervals, so it keeps the balance.
  check_one_per_interval(sobol(64, 6, 0, 99), 6, 64);
  check_one_per_interval(sobol(1024, 3, 0, 12345), 3, 1024);
}

TEST_CASE("scrambled Sobol is a reproducible digital shift of the plain sequence", "[sampling][sobol]") {
  const Sample plain = sobol(32, 3, 0, 0);
  const Sample a = sobol(32, 3, 0, 2024);
  CHECK(a != plain);
  CHECK(a == sobol(32, 3, 0, 2024));
  CHECK(a != sobol(32, 3, 0, 2025));
  // The origin carries the bare shift, and every point is the plain point xor that same shift.
  for (std::size_t i = 0; i < a.size(); ++i) {
    for (std::size_t k = 0; k < 3; ++k) {
      REQUIRE(a[i][k] >= 0.0);
      REQUIRE(a[i][k] < 1.0);
      CHECK((bits53(a[i][k]) ^ bits53(a[0][k])) == bits53(plain[i][k]));
    }
  }
  // One mask per dimension: the dimensions are not shifted alike.
  CHECK(a[0][0] != a[0][1]);
}

TEST_CASE("Sobol arguments", "[sampling][sobol]") {
  CHECK(sobol(0, 2, 0, 0).empty());
  CHECK_THROWS_AS(sobol(4, 0, 0, 0), std::invalid_argument);
  CHECK_THROWS_AS(sobol(0, 0, 0, 0), std::invalid_argument);
  CHECK_THROWS_AS(sobol(4, sobol_max_dims + 1, 0, 0), std::invalid_argument);
  const Sample wide = sobol(2, sobol_max_dims, 0, 0);
  REQUIRE(wide.size() == 2);
  CHECK(wide[1] == std::vector<double>(sobol_max_dims, 0.5));
  const std::uint64_t top = std::numeric_limits<std::uint64_t>::max();
  CHECK_THROWS_AS(sobol(2, 1, top - 1, 0), std::invalid_argument);
  CHECK(sobol(1, 1, top - 1, 0).size() == 1);
}
