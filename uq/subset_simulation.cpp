#include "uq/subset_simulation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <sstream>
#include <stdexcept>

#include "uq/distribution.h"

namespace sadfor::uq {
namespace {

std::string format(double v) {
  std::ostringstream out;
  out.precision(17);
  out << v;
  return out.str();
}

// Portable random numbers: raw mt19937_64 outputs only (the standard fixes that sequence; its
// distributions are implementation-defined). Uniforms are (k + 1/2) 2^-53, normals their Phi^-1.
struct Stream {
  std::mt19937_64 rng;
  double uniform() { return (static_cast<double>(rng() >> 11) + 0.5) * 0x1p-53; }
  double normal() { return standard_normal_quantile(uniform()); }
};

std::vector<double> evaluate(const BatchLimitState& g, const std::vector<std::vector<double>>& z) {
  std::vector<double> out = g(z);
  if (out.size() != z.size())
    throw std::runtime_error("subset_simulation: the limit state returned " + std::to_string(out.size()) +
                             " values for a batch of " + std::to_string(z.size()));
  for (double v : out)
    if (std::isnan(v) || v == std::numeric_limits<double>::infinity())
      throw std::runtime_error("subset_simulation: the limit state returned " + format(v) +
                               " (only finite values and -inf are allowed)");
  return out;
}

// (U10) Au & Beck (2001), eq. (29): the correlation factor of the indicator I{g <= b} along the chains.
// chains[j][k] is g of state k of chain j; p the level's conditional probability estimate.
double chain_correlation_factor(const std::vector<std::vector<double>>& chains, double b, double p) {
  const std::size_t nc = chains.size(), ns = chains.front().size(), n = nc * ns;
  const double r0 = p * (1.0 - p);
  if (!(r0 > 0.0)) return 0.0;
  double gamma = 0.0;
  for (std::size_t lag = 1; lag < ns; ++lag) {
    double sum = 0.0;
    for (const auto& chain : chains)
      for (std::size_t k = 0; k + lag < ns; ++k) sum += (chain[k] <= b && chain[k + lag] <= b) ? 1.0 : 0.0;
    const double r = sum / static_cast<double>(n - lag * nc) - p * p;
    gamma += 2.0 * (1.0 - static_cast<double>(lag * nc) / static_cast<double>(n)) * (r / r0);
  }
  // The sample estimate of gamma can fall below 0 (down to -1 and beyond with few, short chains),
  // which would report the level more precise than independent sampling, or a negative variance.
  // A chain started in its stationary law is not counted as better than independent draws.
  return std::max(0.0, gamma);
}

}  // namespace

std::optional<std::string> SubsetOptions::validate() const {
  if (samples_per_level < 10)
    return "samples_per_level: " + std::to_string(samples_per_level) + ": must be >= 10";
  if (samples_per_level > 10'000'000)
    return "samples_per_level: " + std::to_string(samples_per_level) + ": must be <= 1e7";
  if (!(p0 > 0.0 && p0 <= 0.5)) return "p0: " + format(p0) + ": must lie in (0, 0.5]";
  const double nc = p0 * static_cast<double>(samples_per_level);
  const double ns = 1.0 / p0;
  if (std::abs(nc - std::round(nc)) > 1e-9 || std::abs(ns - std::round(ns)) > 1e-9 || std::round(nc) < 1.0)
    return "p0: " + format(p0) + ": p0 * samples_per_level (" + format(nc) + ") and 1/p0 (" + format(ns) +
           ") must be whole numbers";
  if (max_levels < 1 || max_levels > 100) return "max_levels: " + std::to_string(max_levels) + ": must lie in [1, 100]";
  if (!(std::isfinite(proposal_std) && proposal_std > 0.0 && proposal_std <= 10.0))
    return "proposal_std: " + format(proposal_std) + ": must lie in (0, 10]";
  return std::nullopt;
}

SubsetResult subset_simulation(std::size_t dim, const BatchLimitState& g, const SubsetOptions& options) {
  if (auto err = options.validate()) throw std::invalid_argument(*err);
  if (dim == 0) throw std::invalid_argument("subset_simulation: dimension 0");
  const std::size_t n = options.samples_per_level;
  const std::size_t nc = static_cast<std::size_t>(std::llround(options.p0 * static_cast<double>(n)));
  const std::size_t ns = static_cast<std::size_t>(std::llround(1.0 / options.p0));
  Stream stream{std::mt19937_64(options.seed)};
  SubsetResult result;

  // Level 0: crude Monte Carlo. The level's samples are kept as chains of length 1 so that every
  // level is handled alike below.
  std::vector<std::vector<double>> z(n, std::vector<double>(dim));
  for (auto& p : z)
    for (double& c : p) c = stream.normal();
  std::vector<double> gz = evaluate(g, z);
  for (std::size_t i = 0; i < n; ++i) {
    result.z.push_back(z[i]);
    result.g.push_back(gz[i]);
    result.level_of.push_back(0);
  }
  std::vector<std::vector<double>> chain_g(n, std::vector<double>(1));
  for (std::size_t i = 0; i < n; ++i) chain_g[i][0] = gz[i];
  double acceptance = 0.0;
  double product = 1.0;  // p0^m of the levels passed
  double cov2 = 0.0;

  for (std::size_t level = 0;; ++level) {
    // (U8) The next threshold: the midpoint between the nc-th and (nc+1)-th smallest g (the p0-quantile).
    std::vector<std::size_t> order(n);
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return gz[a] < gz[b]; });
    const double ga = gz[order[nc - 1]], gb = gz[order[nc]];
    const double b = (ga == gb || std::isinf(ga)) ? ga : 0.5 * (ga + gb);
    const bool last = b <= 0.0;
    const double threshold = last ? 0.0 : b;
    std::size_t below = 0;
    for (double v : gz) below += v <= threshold ? 1 : 0;
    // The conditional probability of this level: exactly p0 for an intermediate level (by the choice
    // of b), the observed fraction for the last.
    const double p = last ? static_cast<double>(below) / static_cast<double>(n) : options.p0;
    SubsetLevel info;
    info.threshold = threshold;
    info.conditional_probability = p;
    info.gamma = level == 0 ? 0.0 : chain_correlation_factor(chain_g, threshold, p);
    info.acceptance_rate = acceptance;
    // (U10) Au & Beck (2001), eq. (28): delta^2 = (1 - P) / (P N) (1 + gamma); a last level without a
    // single failure has no c.o.v. (the estimate is 0).
    info.cov = p > 0.0 ? std::sqrt((1.0 - p) / (p * static_cast<double>(n)) * (1.0 + info.gamma))
                       : std::numeric_limits<double>::infinity();
    result.levels.push_back(info);
    cov2 += info.cov * info.cov;
    if (last) {
      result.probability = product * p;
      result.reached_failure_domain = true;
      break;
    }
    product *= options.p0;
    if (level + 1 > options.max_levels) {
      // (U11) Out of levels before reaching g <= 0: the probability of the last intermediate domain bounds
      // P(F) from above, which is what is reported (conservative).
      result.probability = product;
      result.reached_failure_domain = false;
      break;
    }

    // Seeds: the nc samples with the smallest g, all in F_{level+1} = {g <= b}. Each grows a chain of
    // ns states by the modified Metropolis algorithm, all chains advancing one step per batch.
    std::vector<std::vector<double>> state(nc);
    std::vector<double> state_g(nc);
    for (std::size_t j = 0; j < nc; ++j) {
      state[j] = z[order[j]];
      state_g[j] = gz[order[j]];
    }
    chain_g.assign(nc, std::vector<double>());
    for (std::size_t j = 0; j < nc; ++j) chain_g[j].push_back(state_g[j]);
    std::vector<std::vector<std::vector<double>>> chain_states(nc);
    for (std::size_t j = 0; j < nc; ++j) chain_states[j].push_back(state[j]);
    std::size_t accepted = 0, proposed = 0;
    for (std::size_t step = 1; step < ns; ++step) {
      std::vector<std::vector<double>> candidates(nc);
      std::vector<bool> moved(nc, false);
      for (std::size_t j = 0; j < nc; ++j) {
        candidates[j] = state[j];
        for (std::size_t k = 0; k < dim; ++k) {
          // (U9) Component-wise proposal xi ~ N(z_k, s^2), accepted with min(1, phi(xi) / phi(z_k)):
          // the chain's stationary law is the standard normal restricted to F.
          const double xi = state[j][k] + options.proposal_std * stream.normal();
          const double ratio = std::exp(-0.5 * (xi * xi - state[j][k] * state[j][k]));
          if (stream.uniform() < ratio) {
            candidates[j][k] = xi;
            moved[j] = true;
          }
        }
      }
      std::vector<std::vector<double>> batch;
      std::vector<std::size_t> batch_chain;
      for (std::size_t j = 0; j < nc; ++j)
        if (moved[j]) {
          batch.push_back(candidates[j]);
          batch_chain.push_back(j);
        }
      const std::vector<double> gb_batch = batch.empty() ? std::vector<double>() : evaluate(g, batch);
      for (std::size_t m = 0; m < batch.size(); ++m) {
        result.z.push_back(batch[m]);
        result.g.push_back(gb_batch[m]);
        result.level_of.push_back(level + 1);
        const std::size_t j = batch_chain[m];
        ++proposed;
        if (gb_batch[m] <= b) {
          state[j] = batch[m];
          state_g[j] = gb_batch[m];
          ++accepted;
        }
      }
      for (std::size_t j = 0; j < nc; ++j) {
        chain_g[j].push_back(state_g[j]);
        chain_states[j].push_back(state[j]);
      }
    }
    acceptance = proposed > 0 ? static_cast<double>(accepted) / static_cast<double>(proposed) : 0.0;
    z.clear();
    gz.clear();
    for (std::size_t j = 0; j < nc; ++j)
      for (std::size_t k = 0; k < ns; ++k) {
        z.push_back(chain_states[j][k]);
        gz.push_back(chain_g[j][k]);
      }
  }
  result.evaluations = result.g.size();
  result.cov = std::sqrt(cov2);
  if (result.probability > 0.0 && std::isfinite(result.cov)) {
    // Lognormal interval: ln P taken normal with variance ln(1 + delta^2).
    const double s = std::sqrt(std::log1p(result.cov * result.cov));
    result.lower95 = result.probability * std::exp(-1.959963984540054 * s);
    result.upper95 = std::min(1.0, result.probability * std::exp(1.959963984540054 * s));
  } else {
    result.lower95 = 0.0;
    result.upper95 = result.probability > 0.0 ? 1.0 : product;
  }
  if (!result.reached_failure_domain) {
    result.lower95 = 0.0;
    result.upper95 = result.probability;
  }
  return result;
}

}  // namespace sadfor::uq
