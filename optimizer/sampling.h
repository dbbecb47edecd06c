// Samplers of the unit cube [0,1)^dims for the design studies: full factorial grids, Latin
// hypercubes and (digitally shifted) Sobol sequences, plus the maps from unit coordinates to
// parameter ranges.
//
// A sample is a std::vector of points, each point a std::vector<double> with one coordinate per
// dimension. Every sampler is deterministic and portable: the random ones use only the raw outputs
// of std::mt19937_64, whose sequence the C++ standard fixes, never the standard distributions or
// std::shuffle, whose outputs are implementation-defined. The same arguments give bit-identical
// points on every conforming platform.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace sadfor::opt {

/// Highest Sobol dimension of the Joe-Kuo direction numbers shipped with Boost 1.74.
inline constexpr std::size_t sobol_max_dims = 3667;

/// Full factorial grid: levels[k] is the number of levels of dimension k (>= 1). Returns every index
/// tuple (i_0, ..., i_{d-1}), 0 <= i_k < levels[k], in row-major order: the first dimension varies
/// slowest, the last fastest.
/// Throws std::invalid_argument if levels is empty, a level count is 0, or the number of tuples
/// (the product of the level counts) exceeds max_points.
std::vector<std::vector<std::size_t>> grid_indices(const std::vector<std::size_t>& levels,
                                                   std::size_t max_points = 10'000'000);

/// `count` evenly spaced values from lo to hi inclusive; lo > hi gives a descending sequence.
/// count 1 gives {lo}, count 0 an empty vector. The first value is exactly lo and the last exactly
/// hi; interior values are lo + (hi - lo) * i / (count - 1) up to rounding.
std::vector<double> linspace(double lo, double hi, std::size_t count);

/// Latin hypercube of n points in [0,1)^dims: in every dimension the n strata [k/n, (k+1)/n)
/// (bounds as computed in double) hold exactly one point each, uniformly jittered inside its
/// stratum. The strata are assigned by an independent random permutation per dimension. Seeded;
/// the same (n, dims, seed) gives the same points on every platform.
/// n = 0 gives an empty sample. Throws std::invalid_argument if dims is 0.
std::vector<std::vector<double>> latin_hypercube(std::size_t n, std::size_t dims, std::uint64_t seed);

/// Points skip, skip + 1, ..., skip + n - 1 of the dims-dimensional Sobol sequence with the
/// Joe-Kuo direction numbers (boost::random::sobol), in the usual Gray-code order: point 0 is the
/// origin, then (0.5, ...), so skip = 0 includes the origin. Coordinates are the top 53 bits of
/// Boost's 64-bit integers, exact multiples of 2^-53 in [0,1).
/// scramble_seed == 0 gives the plain sequence. Any other value applies a random digital shift:
/// every coordinate of dimension k is XORed, as a 53-bit binary fraction, with one mask per
/// dimension drawn from std::mt19937_64(scramble_seed). The shift keeps the net structure (2^m
/// consecutive points from an index multiple of 2^m still put one point in each dyadic interval of
/// length 2^-m per dimension), while different seeds give different sets.
/// n = 0 gives an empty sample. Throws std::invalid_argument if dims is 0 or above sobol_max_dims,
/// or if skip + n exceeds 2^64 - 1.
std::vector<std::vector<double>> sobol(std::size_t n, std::size_t dims, std::uint64_t skip,
                                       std::uint64_t scramble_seed);

/// Maps a unit-cube coordinate u to [lo, hi]: lo + u (hi - lo), exactly lo at u = 0 and exactly hi
/// at u = 1 (std::lerp). lo > hi maps in the reverse direction.
double scale(double u, double lo, double hi);

}  // namespace sadfor::opt
