#include "optimizer/sampling.h"

#include <boost/random/sobol.hpp>

#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>

namespace sadfor::opt {

static_assert(sobol_max_dims == boost::random::default_sobol_table::max_dimension,
              "the Sobol dimension limit in sampling.h must follow Boost's direction-number table");
static_assert(std::numeric_limits<boost::random::sobol::result_type>::digits == 64,
              "the 53-bit coordinates assume Boost's 64-bit Sobol integers");

namespace {

/// Top 53 bits of a 64-bit word as a binary fraction: exact in a double, in [0,1).
double unit_from_bits53(std::uint64_t bits53) {
  return static_cast<double>(bits53) * 0x1.0p-53;
}

/// Uniform integer in [0, bound), bound >= 1, without modulo bias: draws below 2^64 mod bound are
/// rejected so that the accepted range is a whole number of copies of [0, bound).
std::uint64_t bounded(std::mt19937_64& rng, std::uint64_t bound) {
  const std::uint64_t threshold = (std::uint64_t{0} - bound) % bound;
  for (;;) {
    const std::uint64_t x = rng();
    if (x >= threshold) return x % bound;
  }
}

/// Fisher-Yates from the back, with our own bounded draw so the permutation is portable.
void shuffle(std::vector<std::size_t>& v, std::mt19937_64& rng) {
  for (std::size_t i = v.size(); i > 1; --i) {
    const std::size_t j = static_cast<std::size_t>(bounded(rng, i));
    std::swap(v[i - 1], v[j]);
  }
}

}  // namespace

std::vector<std::vector<std::size_t>> grid_indices(const std::vector<std::size_t>& levels, std::size_t max_points) {
  if (levels.empty()) throw std::invalid_argument("grid_indices: no dimensions");
  std::size_t total = 1;
  for (std::size_t l : levels) {
    if (l == 0) throw std::invalid_argument("grid_indices: a dimension has 0 levels");
    // Division instead of multiplication so that the check itself cannot overflow.
    if (total > max_points / l) throw std::invalid_argument("grid_indices: more than max_points grid points");
    total *= l;
  }
  std::vector<std::vector<std::size_t>> out;
  out.reserve(total);
  std::vector<std::size_t> tuple(levels.size(), 0);
  for (std::size_t i = 0; i < total; ++i) {
    out.push_back(tuple);
    // Odometer step: the last dimension turns fastest, carries propagate to the front.
    for (std::size_t k = levels.size(); k-- > 0;) {
      if (++tuple[k] < levels[k]) break;
      tuple[k] = 0;
    }
  }
  return out;
}

std::vector<double> linspace(double lo, double hi, std::size_t count) {
  if (count == 0) return {};
  if (count == 1) return {lo};
  std::vector<double> out(count);
  const double last = static_cast<double>(count - 1);
  // std::lerp is exact at t = 0 and t = 1 and monotone in t, which the plain formula is not.
  for (std::size_t i = 0; i < count; ++i) out[i] = std::lerp(lo, hi, static_cast<double>(i) / last);
  return out;
}

std::vector<std::vector<double>> latin_hypercube(std::size_t n, std::size_t dims, std::uint64_t seed) {
  if (dims == 0) throw std::invalid_argument("latin_hypercube: dims must be >= 1");
  std::vector<std::vector<double>> out(n, std::vector<double>(dims));
  if (n == 0) return out;
  std::mt19937_64 rng(seed);
  const double dn = static_cast<double>(n);
  std::vector<std::size_t> stratum(n);
  for (std::size_t d = 0; d < dims; ++d) {
    std::iota(stratum.begin(), stratum.end(), std::size_t{0});
    shuffle(stratum, rng);
    for (std::size_t i = 0; i < n; ++i) {
      const double k = static_cast<double>(stratum[i]);
      const double upper = (k + 1.0) / dn;
      double u = (k + unit_from_bits53(rng() >> 11)) / dn;
      // k + jitter can round up to k + 1; pull such a point back inside its own stratum.
      if (u >= upper) u = std::nextafter(upper, 0.0);
      out[i][d] = u;
    }
  }
  return out;
}

std::vector<std::vector<double>> sobol(std::size_t n, std::size_t dims, std::uint64_t skip, std::uint64_t scramble_seed) {
  if (dims == 0 || dims > sobol_max_dims)
    throw std::invalid_argument("sobol: dims must be in 1.." + std::to_string(sobol_max_dims));
  if (static_cast<std::uint64_t>(n) > std::numeric_limits<std::uint64_t>::max() - skip)
    throw std::invalid_argument("sobol: skip + n beyond the 64-bit sequence");

  std::vector<std::uint64_t> mask(dims, 0);
  if (scramble_seed != 0) {
    std::mt19937_64 rng(scramble_seed);
    for (auto& m : mask) m = rng() >> 11;
  }

  std::vector<std::vector<double>> out;
  out.reserve(n);
  std::uint64_t index = skip;
  if (n > 0 && index == 0) {
    // Boost starts at point 1; the origin is all-zero bits, so only the shift remains.
    std::vector<double> origin(dims);
    for (std::size_t k = 0; k < dims; ++k) origin[k] = unit_from_bits53(mask[k]);
    out.push_back(std::move(origin));
    index = 1;
  }
  boost::random::sobol gen(dims);
  // seed(s) leaves the engine about to return point s + 1 of the sequence (origin = point 0).
  if (index > 1) gen.seed(index - 1);
  while (out.size() < n) {
    std::vector<double> p(dims);
    for (std::size_t k = 0; k < dims; ++k) p[k] = unit_from_bits53((gen() >> 11) ^ mask[k]);
    out.push_back(std::move(p));
  }
  return out;
}

double scale(double u, double lo, double hi) {
  return std::lerp(lo, hi, u);
}

}  // namespace sadfor::opt
