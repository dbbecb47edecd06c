// Subset simulation (Au & Beck 2001) for small failure probabilities P(g(Z) <= 0), Z standard
// normal in d dimensions. Level 0 is crude Monte Carlo with N samples; each further level keeps the
// p0 N samples with the smallest g as seeds of Markov chains (modified Metropolis, component-wise
// proposals), which run in lockstep so that every MCMC step is one batch of evaluations that the
// caller may run in parallel. The estimate is p0^m P(F | F_m); its coefficient of variation is
// Au & Beck's, with the chain correlation factor gamma estimated from the chains.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace sadfor::uq {

struct SubsetOptions {
  std::size_t samples_per_level = 1000;  ///< N, >= 10; p0 N and 1/p0 must be whole numbers
  double p0 = 0.1;                       ///< conditional probability per level, in (0, 0.5]
  std::size_t max_levels = 20;           ///< levels after level 0, >= 1 (bounds the work)
  double proposal_std = 1.0;             ///< std of the component-wise Gaussian proposal, > 0
  std::uint64_t seed = 1;
  /// Empty when valid; otherwise "field: value: rule".
  std::optional<std::string> validate() const;
};

/// Evaluates the limit state at a batch of points of standard-normal space (each of size d) and
/// returns one g per point, in the same order. Failure is g <= 0. g may be -inf (a definite
/// failure, e.g. a run that did not arm) but not NaN. Called with batches of N (level 0) and of
/// p0 N points (one MCMC step of all chains); the result must not depend on how the caller
/// parallelises a batch.
using BatchLimitState = std::function<std::vector<double>(const std::vector<std::vector<double>>& z)>;

struct SubsetLevel {
  double threshold = 0.0;           ///< g-threshold b_i that defines F_i = {g <= b_i}; 0 at the last
  double conditional_probability = 0.0;
  double cov = 0.0;                 ///< c.o.v. of this level's conditional estimate
  double gamma = 0.0;               ///< chain correlation factor, clamped at 0 (0 at level 0)
  double acceptance_rate = 0.0;     ///< MCMC acceptance (0 at level 0)
};

struct SubsetResult {
  double probability = 0.0;
  double cov = 0.0;                 ///< sqrt(sum of the levels' c.o.v.^2): levels taken independent
  double lower95 = 0.0;             ///< lognormal interval p exp(-/+ 1.96 sqrt(ln(1 + cov^2)))
  double upper95 = 0.0;
  std::size_t evaluations = 0;
  bool reached_failure_domain = false;  ///< false: stopped at max_levels, probability is an upper bound
  std::vector<SubsetLevel> levels;
  /// Every evaluated point and its g, in evaluation order (for samples.csv).
  std::vector<std::vector<double>> z;
  std::vector<double> g;
  std::vector<std::size_t> level_of;  ///< level at which each point was evaluated
};

/// Throws std::invalid_argument if options are invalid or dim is 0, std::runtime_error if g returns a
/// wrong-sized batch or NaN. Deterministic for given (dim, g, options).
SubsetResult subset_simulation(std::size_t dim, const BatchLimitState& g, const SubsetOptions& options);

}  // namespace sadfor::uq
