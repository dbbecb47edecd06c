// Variance-based sensitivity: first-order and total Sobol indices from a Saltelli design with
// Jansen's estimators, and bootstrap confidence intervals. With A and B two independent N x k
// samples and AB_i equal to A with column i taken from B:
//   V    = variance of f over the 2N points of A and B,
//   S_i  = 1 - mean((f(B) - f(AB_i))^2) / (2 V)       (Jansen, first order),
//   ST_i = mean((f(A) - f(AB_i))^2) / (2 V)            (Jansen, total).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace sadfor::uq {

/// points: N (k + 2) unit-cube points of dimension k, in the order A (rows 0..N-1), B (N..2N-1),
/// AB_0 (2N..3N-1), ..., AB_{k-1}. A and B are the two halves of a digitally shifted 2k-dimensional
/// Sobol sequence (the first k and the last k coordinates).
struct SaltelliDesign {
  std::size_t n = 0;
  std::size_t k = 0;
  std::vector<std::vector<double>> points;
};

/// Throws std::invalid_argument if n or k is 0 or 2k exceeds opt::sobol_max_dims.
SaltelliDesign saltelli_design(std::size_t n, std::size_t k, std::uint64_t seed);

struct SobolIndex {
  double first = 0.0;
  double total = 0.0;
  std::array<double, 2> first_ci95{};  ///< bootstrap percentile interval
  std::array<double, 2> total_ci95{};
};

struct SobolIndicesOptions {
  std::size_t bootstrap = 1000;  ///< resamples of the N rows, >= 0 (0: intervals equal the estimate)
  double confidence = 0.95;
  std::uint64_t seed = 1;
};

/// f: one finite value per design point, in design order. Throws std::invalid_argument on a size
/// mismatch, a non-finite value, or zero variance (the output does not vary: indices undefined).
std::vector<SobolIndex> sobol_indices(const SaltelliDesign& design, const std::vector<double>& f,
                                      const SobolIndicesOptions& options);

}  // namespace sadfor::uq
