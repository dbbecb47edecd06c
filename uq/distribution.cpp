#include "uq/distribution.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include <boost/math/distributions/triangular.hpp>
#include <boost/math/special_functions/erf.hpp>

namespace sadfor::uq {
namespace {

// The probability range every quantile is evaluated on: u = 0 and u = 1 map to about -8.9 and
// +8.1 standard deviations instead of infinities.
constexpr double kMinProbability = 0x1p-60;
constexpr double kMaxProbability = 1.0 - 0x1p-53;

double clamp_probability(double u) {
  if (!(u >= kMinProbability)) return kMinProbability;  // also catches NaN
  return std::min(u, kMaxProbability);
}

std::string format(double v) {
  std::ostringstream out;
  out.precision(17);
  out << v;
  return out.str();
}

std::string rule(const std::string& field, double value, const std::string& text) {
  return field + ": " + format(value) + ": " + text;
}

}  // namespace

const char* to_string(DistributionKind kind) {
  switch (kind) {
    case DistributionKind::Uniform: return "uniform";
    case DistributionKind::Normal: return "normal";
    case DistributionKind::TruncatedNormal: return "truncated_normal";
    case DistributionKind::Lognormal: return "lognormal";
    case DistributionKind::Triangular: return "triangular";
    case DistributionKind::Discrete: return "discrete";
  }
  return "unknown";
}

std::optional<DistributionKind> parse_distribution_kind(std::string_view name) {
  for (DistributionKind k : {DistributionKind::Uniform, DistributionKind::Normal, DistributionKind::TruncatedNormal,
                             DistributionKind::Lognormal, DistributionKind::Triangular, DistributionKind::Discrete}) {
    if (name == to_string(k)) return k;
  }
  return std::nullopt;
}

// (U2) Phi(z) = erfc(-z / sqrt 2) / 2; erfc keeps the lower tail accurate far below -1.
double standard_normal_cdf(double z) { return 0.5 * boost::math::erfc(-z / std::sqrt(2.0)); }

// Phi^-1(p) = -sqrt 2 erfc^-1(2p), evaluated on the nearer tail so that the result is
// antisymmetric in p <-> 1 - p up to the rounding of 1 - p.
double standard_normal_quantile(double p) {
  p = clamp_probability(p);
  if (p <= 0.5) return -std::sqrt(2.0) * boost::math::erfc_inv(2.0 * p);
  return std::sqrt(2.0) * boost::math::erfc_inv(2.0 * (1.0 - p));
}

std::optional<std::string> DistributionSpec::validate() const {
  auto finite = [](double v) { return std::isfinite(v); };
  switch (kind) {
    case DistributionKind::Uniform:
      if (!finite(lower)) return rule("lower", lower, "must be finite");
      if (!finite(upper)) return rule("upper", upper, "must be finite");
      if (!(lower < upper)) return rule("upper", upper, "must be > lower (" + format(lower) + ")");
      return std::nullopt;
    case DistributionKind::Normal:
    case DistributionKind::TruncatedNormal: {
      if (!finite(mean)) return rule("mean", mean, "must be finite");
      if (!(finite(std) && std > 0.0)) return rule("std", std, "must be finite and > 0");
      if (kind == DistributionKind::Normal) return std::nullopt;
      if (!finite(lower)) return rule("lower", lower, "must be finite");
      if (!finite(upper)) return rule("upper", upper, "must be finite");
      if (!(lower < upper)) return rule("upper", upper, "must be > lower (" + format(lower) + ")");
      // The parent mass inside [lower, upper], computed on the tail nearer to the interval.
      const double zl = (lower - mean) / std, zu = (upper - mean) / std;
      const double mass = zl > 0.0 ? standard_normal_cdf(-zl) - standard_normal_cdf(-zu)
                                   : standard_normal_cdf(zu) - standard_normal_cdf(zl);
      if (!(mass >= 1e-12))
        return rule("lower", lower, "the interval [lower, upper] holds less than 1e-12 of the parent normal");
      return std::nullopt;
    }
    case DistributionKind::Lognormal:
      if (!(finite(mean) && mean > 0.0)) return rule("mean", mean, "must be finite and > 0");
      if (!(finite(std) && std > 0.0)) return rule("std", std, "must be finite and > 0");
      return std::nullopt;
    case DistributionKind::Triangular:
      if (!finite(lower)) return rule("lower", lower, "must be finite");
      if (!finite(upper)) return rule("upper", upper, "must be finite");
      if (!(lower < upper)) return rule("upper", upper, "must be > lower (" + format(lower) + ")");
      if (!(finite(mode) && mode >= lower && mode <= upper))
        return rule("mode", mode, "must lie in [lower, upper] = [" + format(lower) + ", " + format(upper) + "]");
      return std::nullopt;
    case DistributionKind::Discrete: {
      if (values.empty()) return std::string("values: []: must hold at least one value");
      if (values.size() > 10000) return rule("values", static_cast<double>(values.size()), "at most 10000 values");
      if (weights.size() != values.size())
        return rule("weights", static_cast<double>(weights.size()),
                    "must have as many entries as values (" + std::to_string(values.size()) + ")");
      double sum = 0.0;
      for (std::size_t i = 0; i < values.size(); ++i) {
        std::string at = "[";
        at += std::to_string(i);
        at += "]";
        if (!finite(values[i])) return rule("values" + at, values[i], "must be finite");
        if (i > 0 && !(values[i] > values[i - 1]))
          return rule("values" + at, values[i], "values must be strictly increasing");
        if (!(finite(weights[i]) && weights[i] >= 0.0)) return rule("weights" + at, weights[i], "must be finite and >= 0");
        sum += weights[i];
      }
      if (!(sum > 0.0 && std::isfinite(sum))) return rule("weights", sum, "must have a positive, finite sum");
      return std::nullopt;
    }
  }
  return std::string("kind: unknown distribution");
}

Distribution::Distribution(const DistributionSpec& spec) : spec_(spec) {
  if (auto err = spec_.validate()) throw std::invalid_argument(*err);
  switch (spec_.kind) {
    case DistributionKind::Lognormal: {
      // (U3) Moments of X = exp(Y), Y ~ N(mu, sigma^2): E X = exp(mu + sigma^2/2),
      // Var X = (exp(sigma^2) - 1) (E X)^2, solved for mu and sigma.
      const double r = spec_.std / spec_.mean;
      log_sigma_ = std::sqrt(std::log1p(r * r));
      log_mu_ = std::log(spec_.mean) - 0.5 * log_sigma_ * log_sigma_;
      break;
    }
    case DistributionKind::TruncatedNormal:
      cdf_lower_ = standard_normal_cdf((spec_.lower - spec_.mean) / spec_.std);
      cdf_upper_ = standard_normal_cdf((spec_.upper - spec_.mean) / spec_.std);
      break;
    case DistributionKind::Discrete: {
      double sum = 0.0;
      for (double w : spec_.weights) sum += w;
      cumulative_.resize(spec_.weights.size());
      double acc = 0.0;
      for (std::size_t i = 0; i < spec_.weights.size(); ++i) {
        acc += spec_.weights[i] / sum;
        cumulative_[i] = acc;
      }
      cumulative_.back() = 1.0;
      break;
    }
    default: break;
  }
}

double Distribution::quantile(double u) const {
  u = clamp_probability(u);
  const DistributionSpec& s = spec_;
  switch (s.kind) {
    case DistributionKind::Uniform: return std::lerp(s.lower, s.upper, u);
    case DistributionKind::Normal: return s.mean + s.std * standard_normal_quantile(u);
    case DistributionKind::TruncatedNormal: {
      // (U4) Inverse of the truncated CDF (Phi(z) - Phi(zl)) / (Phi(zu) - Phi(zl)). When the interval
      // lies above the mean, the mirror image is sampled instead, so that the CDF differences are
      // taken in the lower tail where Phi has full relative precision.
      const double zl = (s.lower - s.mean) / s.std, zu = (s.upper - s.mean) / s.std;
      double x;
      if (zl > 0.0) {
        const double fl = standard_normal_cdf(-zu), fu = standard_normal_cdf(-zl);
        x = s.mean - s.std * standard_normal_quantile(fu - u * (fu - fl));
      } else {
        x = s.mean + s.std * standard_normal_quantile(cdf_lower_ + u * (cdf_upper_ - cdf_lower_));
      }
      return std::clamp(x, s.lower, s.upper);
    }
    case DistributionKind::Lognormal: return std::exp(log_mu_ + log_sigma_ * standard_normal_quantile(u));
    case DistributionKind::Triangular:
      return boost::math::quantile(boost::math::triangular_distribution<double>(s.lower, s.mode, s.upper), u);
    case DistributionKind::Discrete: {
      const auto it = std::lower_bound(cumulative_.begin(), cumulative_.end(), u);
      const std::size_t i = std::min<std::size_t>(static_cast<std::size_t>(it - cumulative_.begin()), s.values.size() - 1);
      return s.values[i];
    }
  }
  return std::numeric_limits<double>::quiet_NaN();
}

double Distribution::cdf(double x) const {
  const DistributionSpec& s = spec_;
  switch (s.kind) {
    case DistributionKind::Uniform:
      if (x <= s.lower) return 0.0;
      if (x >= s.upper) return 1.0;
      return (x - s.lower) / (s.upper - s.lower);
    case DistributionKind::Normal: return standard_normal_cdf((x - s.mean) / s.std);
    case DistributionKind::TruncatedNormal:
      if (x <= s.lower) return 0.0;
      if (x >= s.upper) return 1.0;
      return (standard_normal_cdf((x - s.mean) / s.std) - cdf_lower_) / (cdf_upper_ - cdf_lower_);
    case DistributionKind::Lognormal:
      if (x <= 0.0) return 0.0;
      return standard_normal_cdf((std::log(x) - log_mu_) / log_sigma_);
    case DistributionKind::Triangular:
      if (x <= s.lower) return 0.0;
      if (x >= s.upper) return 1.0;
      return boost::math::cdf(boost::math::triangular_distribution<double>(s.lower, s.mode, s.upper), x);
    case DistributionKind::Discrete: {
      const auto it = std::upper_bound(s.values.begin(), s.values.end(), x);
      if (it == s.values.begin()) return 0.0;
      return cumulative_[static_cast<std::size_t>(it - s.values.begin()) - 1];
    }
  }
  return std::numeric_limits<double>::quiet_NaN();
}

double Distribution::mean() const {
  const DistributionSpec& s = spec_;
  switch (s.kind) {
    case DistributionKind::Uniform: return 0.5 * (s.lower + s.upper);
    case DistributionKind::Normal:
    case DistributionKind::Lognormal: return s.mean;
    case DistributionKind::TruncatedNormal: {
      // (U4) E X = mu + sigma (phi(zl) - phi(zu)) / Z, Z the parent mass inside.
      const double zl = (s.lower - s.mean) / s.std, zu = (s.upper - s.mean) / s.std;
      const double pdf_l = std::exp(-0.5 * zl * zl), pdf_u = std::exp(-0.5 * zu * zu);
      const double mass = zl > 0.0 ? standard_normal_cdf(-zl) - standard_normal_cdf(-zu) : cdf_upper_ - cdf_lower_;
      return s.mean + s.std * (pdf_l - pdf_u) / (std::sqrt(2.0 * std::numbers::pi) * mass);
    }
    case DistributionKind::Triangular: return (s.lower + s.mode + s.upper) / 3.0;
    case DistributionKind::Discrete: {
      double m = 0.0, prev = 0.0;
      for (std::size_t i = 0; i < s.values.size(); ++i) {
        m += (cumulative_[i] - prev) * s.values[i];
        prev = cumulative_[i];
      }
      return m;
    }
  }
  return std::numeric_limits<double>::quiet_NaN();
}

double Distribution::stddev() const {
  const DistributionSpec& s = spec_;
  switch (s.kind) {
    case DistributionKind::Uniform: return (s.upper - s.lower) / std::sqrt(12.0);
    case DistributionKind::Normal:
    case DistributionKind::Lognormal: return s.std;
    case DistributionKind::TruncatedNormal: {
      // (U4) Var X = sigma^2 [1 + (zl phi(zl) - zu phi(zu)) / Z - ((phi(zl) - phi(zu)) / Z)^2].
      const double zl = (s.lower - s.mean) / s.std, zu = (s.upper - s.mean) / s.std;
      const double c = 1.0 / std::sqrt(2.0 * std::numbers::pi);
      const double pl = c * std::exp(-0.5 * zl * zl), pu = c * std::exp(-0.5 * zu * zu);
      const double mass = zl > 0.0 ? standard_normal_cdf(-zl) - standard_normal_cdf(-zu) : cdf_upper_ - cdf_lower_;
      const double d = (pl - pu) / mass;
      return s.std * std::sqrt(std::max(0.0, 1.0 + (zl * pl - zu * pu) / mass - d * d));
    }
    case DistributionKind::Triangular: {
      const double a = s.lower, b = s.upper, c = s.mode;
      return std::sqrt((a * a + b * b + c * c - a * b - a * c - b * c) / 18.0);
    }
    case DistributionKind::Discrete: {
      const double m = mean();
      double v = 0.0, prev = 0.0;
      for (std::size_t i = 0; i < s.values.size(); ++i) {
        v += (cumulative_[i] - prev) * (s.values[i] - m) * (s.values[i] - m);
        prev = cumulative_[i];
      }
      return std::sqrt(v);
    }
  }
  return std::numeric_limits<double>::quiet_NaN();
}

double Distribution::support_lower() const {
  switch (spec_.kind) {
    case DistributionKind::Normal: return -std::numeric_limits<double>::infinity();
    case DistributionKind::Lognormal: return 0.0;
    case DistributionKind::Discrete: return spec_.values.front();
    default: return spec_.lower;
  }
}

double Distribution::support_upper() const {
  switch (spec_.kind) {
    case DistributionKind::Normal:
    case DistributionKind::Lognormal: return std::numeric_limits<double>::infinity();
    case DistributionKind::Discrete: return spec_.values.back();
    default: return spec_.upper;
  }
}

}  // namespace sadfor::uq
