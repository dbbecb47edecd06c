#include "uq/sample_design.h"

#include <random>
#include <stdexcept>

#include "optimizer/sampling.h"

namespace sadfor::uq {

const char* to_string(SamplingMethod method) {
  switch (method) {
    case SamplingMethod::MonteCarlo: return "monte_carlo";
    case SamplingMethod::LatinHypercube: return "lhs";
    case SamplingMethod::Sobol: return "sobol";
  }
  return "unknown";
}

std::optional<SamplingMethod> parse_sampling_method(std::string_view name) {
  for (SamplingMethod m : {SamplingMethod::MonteCarlo, SamplingMethod::LatinHypercube, SamplingMethod::Sobol}) {
    if (name == to_string(m)) return m;
  }
  return std::nullopt;
}

// SplitMix64 finaliser (Steele, Lea & Flood 2014) of seed + (r + 1) * golden gamma: a bijection
// per replicate, so distinct (seed, replicate) pairs of one study never share a stream.
std::uint64_t replicate_seed(std::uint64_t seed, std::size_t replicate) {
  std::uint64_t z = seed + (static_cast<std::uint64_t>(replicate) + 1) * 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  z ^= z >> 31;
  // 0 means "unscrambled" to opt::sobol; a random shift must never be switched off by chance.
  return z == 0 ? 1 : z;
}

std::vector<std::vector<double>> unit_sample(SamplingMethod method, std::size_t n, std::size_t dim,
                                             std::uint64_t seed, std::size_t replicate) {
  if (dim == 0) throw std::invalid_argument("unit_sample: dimension 0");
  const std::uint64_t s = replicate_seed(seed, replicate);
  switch (method) {
    case SamplingMethod::MonteCarlo: {
      // Top 53 bits of raw mt19937_64 outputs, centred in their cell: (k + 1/2) 2^-53 in (0, 1).
      std::mt19937_64 rng(s);
      std::vector<std::vector<double>> points(n, std::vector<double>(dim));
      for (auto& p : points)
        for (double& c : p) c = (static_cast<double>(rng() >> 11) + 0.5) * 0x1p-53;
      return points;
    }
    case SamplingMethod::LatinHypercube: return opt::latin_hypercube(n, dim, s);
    case SamplingMethod::Sobol: return opt::sobol(n, dim, 0, s);
  }
  throw std::invalid_argument("unit_sample: unknown method");
}

}  // namespace sadfor::uq
