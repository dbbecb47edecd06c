#include "uq/sobol_indices.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

#include "optimizer/sampling.h"
#include "uq/sample_design.h"
#include "uq/statistics.h"

namespace sadfor::uq {
namespace {

struct Estimate {
  std::vector<double> first, total;
};

// (U12) Jansen's estimators on the rows `rows` (a bootstrap resample, or 0..N-1).
Estimate estimate(const SaltelliDesign& d, const std::vector<double>& f, const std::vector<std::size_t>& rows) {
  const std::size_t n = d.n, m = rows.size();
  double sum = 0.0;
  for (std::size_t r : rows) sum += f[r] + f[n + r];
  const double mean = sum / static_cast<double>(2 * m);
  // Population variance of the 2m values of f(A) and f(B) (two passes).
  double var = 0.0;
  for (std::size_t r : rows) {
    const double a = f[r] - mean, b = f[n + r] - mean;
    var += a * a + b * b;
  }
  var /= static_cast<double>(2 * m);
  Estimate e;
  e.first.resize(d.k);
  e.total.resize(d.k);
  for (std::size_t i = 0; i < d.k; ++i) {
    const std::size_t off = (2 + i) * n;
    double s_first = 0.0, s_total = 0.0;
    for (std::size_t r : rows) {
      const double ab = f[off + r];
      s_first += (f[n + r] - ab) * (f[n + r] - ab);  // f(B) and f(AB_i) share only x_i
      s_total += (f[r] - ab) * (f[r] - ab);          // f(A) and f(AB_i) share all but x_i
    }
    e.first[i] = var > 0.0 ? 1.0 - s_first / (2.0 * static_cast<double>(m) * var) : 0.0;
    e.total[i] = var > 0.0 ? s_total / (2.0 * static_cast<double>(m) * var) : 0.0;
  }
  return e;
}

}  // namespace

SaltelliDesign saltelli_design(std::size_t n, std::size_t k, std::uint64_t seed) {
  if (n == 0 || k == 0) throw std::invalid_argument("saltelli_design: n and k must be >= 1");
  if (2 * k > opt::sobol_max_dims)
    throw std::invalid_argument("saltelli_design: 2k = " + std::to_string(2 * k) + " exceeds the Sobol dimensions (" +
                                std::to_string(opt::sobol_max_dims) + ")");
  const auto base = opt::sobol(n, 2 * k, 0, replicate_seed(seed, 0));
  SaltelliDesign d;
  d.n = n;
  d.k = k;
  d.points.reserve(n * (k + 2));
  for (std::size_t r = 0; r < n; ++r) d.points.emplace_back(base[r].begin(), base[r].begin() + static_cast<long>(k));
  for (std::size_t r = 0; r < n; ++r) d.points.emplace_back(base[r].begin() + static_cast<long>(k), base[r].end());
  for (std::size_t i = 0; i < k; ++i)
    for (std::size_t r = 0; r < n; ++r) {
      std::vector<double> p(base[r].begin(), base[r].begin() + static_cast<long>(k));
      p[i] = base[r][k + i];
      d.points.push_back(std::move(p));
    }
  return d;
}

std::vector<SobolIndex> sobol_indices(const SaltelliDesign& design, const std::vector<double>& f,
                                      const SobolIndicesOptions& options) {
  const std::size_t n = design.n, k = design.k;
  if (n < 2 || k == 0 || f.size() != n * (k + 2) || design.points.size() != f.size())
    throw std::invalid_argument("sobol_indices: " + std::to_string(f.size()) + " values for a design of " +
                                std::to_string(design.points.size()) + " points (N = " + std::to_string(n) +
                                ", k = " + std::to_string(k) + ", N >= 2)");
  for (std::size_t j = 0; j < f.size(); ++j)
    if (!std::isfinite(f[j])) throw std::invalid_argument("sobol_indices: value " + std::to_string(j) + " is not finite");
  if (!(options.confidence > 0.0 && options.confidence < 1.0))
    throw std::invalid_argument("sobol_indices: confidence must lie in (0, 1)");
  std::vector<std::size_t> rows(n);
  for (std::size_t r = 0; r < n; ++r) rows[r] = r;
  const Estimate point = estimate(design, f, rows);
  {
    double lo = f[0], hi = f[0];
    for (std::size_t r = 0; r < 2 * n; ++r) {
      lo = std::min(lo, f[r]);
      hi = std::max(hi, f[r]);
    }
    if (!(hi > lo)) throw std::invalid_argument("sobol_indices: the output does not vary over A and B (zero variance)");
  }
  std::vector<SobolIndex> out(k);
  for (std::size_t i = 0; i < k; ++i) {
    out[i].first = point.first[i];
    out[i].total = point.total[i];
    out[i].first_ci95 = {point.first[i], point.first[i]};
    out[i].total_ci95 = {point.total[i], point.total[i]};
  }
  if (options.bootstrap == 0) return out;
  // (U13) Bootstrap over the N rows (each row carries its A, B and AB_i values together), percentile
  // intervals.
  std::mt19937_64 rng(options.seed);
  std::vector<std::vector<double>> first(k), total(k);
  for (std::size_t i = 0; i < k; ++i) {
    first[i].reserve(options.bootstrap);
    total[i].reserve(options.bootstrap);
  }
  for (std::size_t b = 0; b < options.bootstrap; ++b) {
    for (std::size_t r = 0; r < n; ++r) {
      const double u = static_cast<double>(rng() >> 11) * 0x1p-53;
      rows[r] = std::min(n - 1, static_cast<std::size_t>(u * static_cast<double>(n)));
    }
    const Estimate e = estimate(design, f, rows);
    for (std::size_t i = 0; i < k; ++i) {
      first[i].push_back(e.first[i]);
      total[i].push_back(e.total[i]);
    }
  }
  const double alpha = 1.0 - options.confidence;
  for (std::size_t i = 0; i < k; ++i) {
    std::sort(first[i].begin(), first[i].end());
    std::sort(total[i].begin(), total[i].end());
    out[i].first_ci95 = {quantile_sorted(first[i], alpha / 2.0), quantile_sorted(first[i], 1.0 - alpha / 2.0)};
    out[i].total_ci95 = {quantile_sorted(total[i], alpha / 2.0), quantile_sorted(total[i], 1.0 - alpha / 2.0)};
  }
  return out;
}

}  // namespace sadfor::uq
