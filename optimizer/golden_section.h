// Golden-section search for the minimum of a unimodal function of one variable on a bracket. Used
// by the calibration of the paper's unknowns (commands/paper), where each evaluation is a table of
// simulations and no gradient is available.
#pragma once

#include <functional>

namespace sadfor::opt {

struct GoldenSectionFit {
  double x = 0;          ///< midpoint of the final bracket
  double objective = 0;  ///< f(x)
  int evaluations = 0;   ///< calls of f, the final one at x included
};

/// Shrinks [lo, hi] by the golden ratio per step until its width is at most tol, then evaluates f at
/// the midpoint. Requires lo < hi and tol > 0.
GoldenSectionFit golden_section(const std::function<double(double)>& f, double lo, double hi, double tol);

}  // namespace sadfor::opt
