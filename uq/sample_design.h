// Unit-cube sample designs for the sampling methods of sadfor uq: crude Monte Carlo, Latin
// hypercube and randomised (digitally shifted) Sobol points. Each replicate is an independent
// randomisation of the same design, so R replicates give R independent estimates and an error bar
// for the quasi-random ones. Deterministic and portable (raw std::mt19937_64 outputs only).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

namespace sadfor::uq {

enum class SamplingMethod { MonteCarlo, LatinHypercube, Sobol };

/// "monte_carlo", "lhs", "sobol".
const char* to_string(SamplingMethod method);
std::optional<SamplingMethod> parse_sampling_method(std::string_view name);

/// Seed of replicate r derived from the study seed (a SplitMix64 mix, so neighbouring seeds and
/// replicates give unrelated streams).
std::uint64_t replicate_seed(std::uint64_t seed, std::size_t replicate);

/// n points of [0,1)^dim (strictly inside (0,1) for monte_carlo and lhs; Sobol coordinates are
/// multiples of 2^-53 after the shift and can be 0 only with probability 2^-53 per coordinate,
/// which the quantile functions clamp). Throws std::invalid_argument if dim is 0 or, for Sobol,
/// above opt::sobol_max_dims.
std::vector<std::vector<double>> unit_sample(SamplingMethod method, std::size_t n, std::size_t dim,
                                             std::uint64_t seed, std::size_t replicate);

}  // namespace sadfor::uq
