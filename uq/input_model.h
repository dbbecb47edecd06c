// The joint model of the uncertain inputs: named marginals coupled by a Gaussian copula. Every
// sample of every method is a point z of independent standard normals (or a unit-cube point u,
// z = Phi^-1(u)); the copula correlates it, z' = L z with L the Cholesky factor of the correlation
// matrix R, and each input is x_i = F_i^-1(Phi(z'_i)). Subset simulation works in z directly.
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "uq/distribution.h"

namespace sadfor::uq {

struct UncertainInput {
  std::string key;  ///< dotted key of the simulate document it replaces, e.g. "design.b_mm"
  DistributionSpec distribution;
};

/// Immutable and thread-safe after construction.
class InputModel {
 public:
  /// correlation: empty (independent inputs) or a d x d matrix, symmetric (to 1e-12), unit
  /// diagonal, off-diagonal entries in (-1, 1), positive definite (Cholesky succeeds with a pivot
  /// > 1e-10). Throws std::invalid_argument with a one-line message naming the failing input key or
  /// the correlation entry "correlation[i][j]" and the rule; the JSON layer prefixes the key path.
  /// Keys must be unique and non-empty.
  InputModel(std::vector<UncertainInput> inputs, const Eigen::MatrixXd& correlation);

  std::size_t dim() const { return inputs_.size(); }
  const std::vector<UncertainInput>& inputs() const { return inputs_; }
  const Distribution& marginal(std::size_t i) const { return marginals_[i]; }
  bool correlated() const { return correlated_; }
  const Eigen::MatrixXd& correlation() const { return correlation_; }

  /// x from independent standard normals z (size dim()).
  std::vector<double> from_standard_normal(std::span<const double> z) const;
  /// x from a unit-cube point u (size dim()), through z = Phi^-1(u).
  std::vector<double> from_unit(std::span<const double> u) const;

 private:
  std::vector<UncertainInput> inputs_;
  std::vector<Distribution> marginals_;
  Eigen::MatrixXd correlation_;
  Eigen::MatrixXd cholesky_lower_;
  bool correlated_ = false;
};

}  // namespace sadfor::uq
