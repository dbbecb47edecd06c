#include "uq/input_model.h"

#include <cmath>
#include <cstdio>
#include <set>
#include <stdexcept>
#include <string>

namespace sadfor::uq {
namespace {

std::string index_name(std::size_t i, std::size_t j) {
  return "correlation[" + std::to_string(i) + "][" + std::to_string(j) + "]";
}

std::string format(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

}  // namespace

InputModel::InputModel(std::vector<UncertainInput> inputs, const Eigen::MatrixXd& correlation)
    : inputs_(std::move(inputs)) {
  if (inputs_.empty()) throw std::invalid_argument("inputs: []: at least one uncertain input is needed");
  std::set<std::string> seen;
  marginals_.reserve(inputs_.size());
  for (const UncertainInput& in : inputs_) {
    if (in.key.empty()) throw std::invalid_argument("key: \"\": must name a key of the simulate document");
    if (!seen.insert(in.key).second) throw std::invalid_argument(in.key + ": given twice: each input may appear once");
    if (auto err = in.distribution.validate()) throw std::invalid_argument(in.key + ": " + *err);
    marginals_.emplace_back(in.distribution);
  }
  const std::size_t d = inputs_.size();
  if (correlation.size() == 0) {
    correlation_ = Eigen::MatrixXd::Identity(static_cast<Eigen::Index>(d), static_cast<Eigen::Index>(d));
    cholesky_lower_ = correlation_;
    return;
  }
  if (correlation.rows() != static_cast<Eigen::Index>(d) || correlation.cols() != static_cast<Eigen::Index>(d))
    throw std::invalid_argument("correlation: " + std::to_string(correlation.rows()) + "x" +
                                std::to_string(correlation.cols()) + ": must be " + std::to_string(d) + "x" +
                                std::to_string(d) + " (one row and column per uncertain input)");
  for (std::size_t i = 0; i < d; ++i) {
    for (std::size_t j = 0; j < d; ++j) {
      const double r = correlation(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j));
      if (!std::isfinite(r)) throw std::invalid_argument(index_name(i, j) + ": " + format(r) + ": must be finite");
      if (i == j && r != 1.0) throw std::invalid_argument(index_name(i, j) + ": " + format(r) + ": the diagonal must be 1");
      if (i != j && !(r > -1.0 && r < 1.0))
        throw std::invalid_argument(index_name(i, j) + ": " + format(r) + ": must lie in (-1, 1)");
      const double rt = correlation(static_cast<Eigen::Index>(j), static_cast<Eigen::Index>(i));
      if (std::abs(r - rt) > 1e-12)
        throw std::invalid_argument(index_name(i, j) + ": " + format(r) + ": must equal " + index_name(j, i) + " (" +
                                    format(rt) + "): the matrix must be symmetric");
    }
  }
  // Cholesky by hand (R = L L^T), to report the first pivot that is not clearly positive: a
  // correlation matrix that is only semi-definite would make some inputs exact functions of
  // others, which a tolerance model does not mean.
  Eigen::MatrixXd l = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(d), static_cast<Eigen::Index>(d));
  for (Eigen::Index j = 0; j < static_cast<Eigen::Index>(d); ++j) {
    double pivot = correlation(j, j);
    for (Eigen::Index k = 0; k < j; ++k) pivot -= l(j, k) * l(j, k);
    if (!(pivot > 1e-10))
      throw std::invalid_argument("correlation: pivot " + std::to_string(j) + " of the Cholesky factorisation is " +
                                  format(pivot) + ": the matrix must be positive definite");
    l(j, j) = std::sqrt(pivot);
    for (Eigen::Index i = j + 1; i < static_cast<Eigen::Index>(d); ++i) {
      double v = correlation(i, j);
      for (Eigen::Index k = 0; k < j; ++k) v -= l(i, k) * l(j, k);
      l(i, j) = v / l(j, j);
    }
  }
  correlation_ = correlation;
  cholesky_lower_ = l;
  correlated_ = !correlation.isIdentity(0.0);
}

std::vector<double> InputModel::from_standard_normal(std::span<const double> z) const {
  const std::size_t d = dim();
  if (z.size() != d) throw std::invalid_argument("from_standard_normal: point of size " + std::to_string(z.size()) +
                                                 " for " + std::to_string(d) + " inputs");
  std::vector<double> x(d);
  for (std::size_t i = 0; i < d; ++i) {
    // (U5) z'_i = sum_k L_ik z_k (Gaussian copula), then x_i = F_i^-1(Phi(z'_i)).
    double zi = z[i];
    if (correlated_) {
      zi = 0.0;
      for (std::size_t k = 0; k <= i; ++k) zi += cholesky_lower_(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(k)) * z[k];
    }
    x[i] = marginals_[i].quantile(standard_normal_cdf(zi));
  }
  return x;
}

std::vector<double> InputModel::from_unit(std::span<const double> u) const {
  const std::size_t d = dim();
  if (u.size() != d) throw std::invalid_argument("from_unit: point of size " + std::to_string(u.size()) + " for " +
                                                 std::to_string(d) + " inputs");
  if (!correlated_) {
    // Without a copula the unit coordinate is the marginal's probability itself; skipping the
    // Phi^-1 / Phi round trip keeps a Latin hypercube's strata exact.
    std::vector<double> x(d);
    for (std::size_t i = 0; i < d; ++i) x[i] = marginals_[i].quantile(u[i]);
    return x;
  }
  std::vector<double> z(d);
  for (std::size_t i = 0; i < d; ++i) z[i] = standard_normal_quantile(u[i]);
  return from_standard_normal(z);
}

}  // namespace sadfor::uq
