#include "optimizer/golden_section.h"

#include <cmath>

namespace sadfor::opt {

GoldenSectionFit golden_section(const std::function<double(double)>& f, double lo, double hi, double tol) {
  const double gr = (std::sqrt(5.0) - 1.0) / 2.0;
  double a = lo, b = hi, x1 = b - gr * (b - a), x2 = a + gr * (b - a);
  double f1 = f(x1), f2 = f(x2);
  int n = 2;
  while (b - a > tol) {
    if (f1 < f2) {
      b = x2;
      x2 = x1;
      f2 = f1;
      x1 = b - gr * (b - a);
      f1 = f(x1);
    } else {
      a = x1;
      x1 = x2;
      f1 = f2;
      x2 = a + gr * (b - a);
      f2 = f(x2);
    }
    ++n;
  }
  GoldenSectionFit fit;
  fit.x = 0.5 * (a + b);
  fit.objective = f(fit.x);
  fit.evaluations = n + 1;
  return fit;
}

}  // namespace sadfor::opt
