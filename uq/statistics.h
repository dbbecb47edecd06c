// Estimators over a finished sample: moments, empirical quantiles and the exact (Clopper-Pearson)
// binomial confidence interval of a failure probability.
#pragma once

#include <cstddef>
#include <vector>

namespace sadfor::uq {

struct Interval {
  double estimate = 0.0;
  double lower = 0.0;
  double upper = 0.0;
};

/// Clopper-Pearson interval of a binomial proportion with `failures` out of `n` trials (n >= 1,
/// failures <= n): lower = Beta^-1(alpha/2; k, n-k+1) (0 when k = 0), upper = Beta^-1(1-alpha/2;
/// k+1, n-k) (1 when k = n), alpha = 1 - confidence. These are the p at which P(X >= k | p) and
/// P(X <= k | p) equal alpha/2. estimate = k/n. Throws std::invalid_argument on bad arguments.
Interval clopper_pearson(std::size_t failures, std::size_t n, double confidence = 0.95);

/// Empirical quantile of sorted values (ascending, non-empty), linear interpolation between order
/// statistics (Hyndman-Fan type 7, the default of R and NumPy): h = (n-1)p, x_floor(h) +
/// (h - floor(h))(x_floor(h)+1 - x_floor(h)). p in [0,1]. Throws std::invalid_argument if empty.
double quantile_sorted(const std::vector<double>& sorted, double p);

double mean(const std::vector<double>& values);
/// Sample standard deviation (n - 1 denominator); 0 for fewer than two values.
double stddev(const std::vector<double>& values);

}  // namespace sadfor::uq
