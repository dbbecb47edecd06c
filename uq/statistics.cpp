#include "uq/statistics.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include <boost/math/special_functions/beta.hpp>

namespace sadfor::uq {

Interval clopper_pearson(std::size_t failures, std::size_t n, double confidence) {
  if (n == 0) throw std::invalid_argument("clopper_pearson: n must be >= 1");
  if (failures > n)
    throw std::invalid_argument("clopper_pearson: failures (" + std::to_string(failures) + ") exceed n (" +
                                std::to_string(n) + ")");
  if (!(confidence > 0.0 && confidence < 1.0)) throw std::invalid_argument("clopper_pearson: confidence must lie in (0, 1)");
  const double alpha = 1.0 - confidence;
  const double k = static_cast<double>(failures), nn = static_cast<double>(n);
  Interval out;
  out.estimate = k / nn;
  // (U7) P(X >= k | p) = I_p(k, n - k + 1) and P(X <= k | p) = 1 - I_p(k + 1, n - k): the bounds are the
  // p at which these equal alpha/2, i.e. quantiles of the corresponding beta distributions.
  out.lower = failures == 0 ? 0.0 : boost::math::ibeta_inv(k, nn - k + 1.0, alpha / 2.0);
  out.upper = failures == n ? 1.0 : boost::math::ibeta_inv(k + 1.0, nn - k, 1.0 - alpha / 2.0);
  return out;
}

double quantile_sorted(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) throw std::invalid_argument("quantile_sorted: no values");
  if (!(p >= 0.0 && p <= 1.0)) throw std::invalid_argument("quantile_sorted: p must lie in [0, 1]");
  // (U6) Hyndman-Fan type 7.
  const double h = static_cast<double>(sorted.size() - 1) * p;
  const std::size_t lo = static_cast<std::size_t>(std::floor(h));
  if (lo + 1 >= sorted.size()) return sorted.back();
  return sorted[lo] + (h - static_cast<double>(lo)) * (sorted[lo + 1] - sorted[lo]);
}

double mean(const std::vector<double>& values) {
  if (values.empty()) return 0.0;
  double s = 0.0;
  for (double v : values) s += v;
  return s / static_cast<double>(values.size());
}

double stddev(const std::vector<double>& values) {
  if (values.size() < 2) return 0.0;
  const double m = mean(values);
  double s = 0.0;
  for (double v : values) s += (v - m) * (v - m);
  return std::sqrt(s / static_cast<double>(values.size() - 1));
}

}  // namespace sadfor::uq
