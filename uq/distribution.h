// Marginal distributions of the uncertain inputs of a reliability study: the six families a
// tolerance or material specification is written in, each with its quantile function (the
// inverse CDF), through which every sample of sadfor uq is drawn from standard-uniform or
// standard-normal coordinates. Boost.Math supplies the special functions; nothing here is random.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace sadfor::uq {

enum class DistributionKind { Uniform, Normal, TruncatedNormal, Lognormal, Triangular, Discrete };

/// "uniform", "normal", "truncated_normal", "lognormal", "triangular", "discrete".
const char* to_string(DistributionKind kind);
std::optional<DistributionKind> parse_distribution_kind(std::string_view name);

/// Parameters of one marginal, in the units of the input it describes. Which fields are used
/// depends on the kind:
/// - uniform: lower < upper.
/// - normal: mean, std > 0.
/// - truncated_normal: mean, std > 0 of the parent normal, cut to [lower, upper], lower < upper,
///   with a parent probability of at least 1e-12 inside (otherwise the truncation is meaningless).
/// - lognormal: mean > 0 and std > 0 of the variable itself (not of its logarithm).
/// - triangular: lower <= mode <= upper, lower < upper.
/// - discrete: values (finite, strictly increasing, at most 10000) with weights (finite, >= 0,
///   positive sum; normalised here), same length, at least one.
struct DistributionSpec {
  DistributionKind kind = DistributionKind::Normal;
  double mean = 0.0;
  double std = 1.0;
  double lower = 0.0;
  double upper = 1.0;
  double mode = 0.5;
  std::vector<double> values;
  std::vector<double> weights;

  /// Empty when valid; otherwise one line "field: value: rule" (e.g. "std: -1: must be > 0"),
  /// which the JSON layer prefixes with the key path.
  std::optional<std::string> validate() const;
};

/// A validated marginal with its constants precomputed. Immutable and thread-safe.
class Distribution {
 public:
  /// Throws std::invalid_argument with spec.validate()'s message if the spec is invalid.
  explicit Distribution(const DistributionSpec& spec);

  const DistributionSpec& spec() const { return spec_; }
  /// Inverse CDF at u. u is clamped into [2^-60, 1 - 2^-53] so that u = 0 (the origin of an
  /// unshifted Sobol sequence) gives a finite value. Discrete: the smallest value whose cumulative
  /// weight is >= u.
  double quantile(double u) const;
  /// P(X <= x).
  double cdf(double x) const;
  double mean() const;
  double stddev() const;
  /// Support bounds (-inf/+inf where unbounded).
  double support_lower() const;
  double support_upper() const;

 private:
  DistributionSpec spec_;
  double log_mu_ = 0.0;     // lognormal: parameters of ln X
  double log_sigma_ = 0.0;
  double cdf_lower_ = 0.0;  // truncated normal: parent CDF at the bounds
  double cdf_upper_ = 1.0;
  std::vector<double> cumulative_;  // discrete: normalised cumulative weights, last == 1
};

/// Standard normal CDF and quantile (Boost.Math); the quantile clamps p like Distribution::quantile.
double standard_normal_cdf(double z);
double standard_normal_quantile(double p);

}  // namespace sadfor::uq
