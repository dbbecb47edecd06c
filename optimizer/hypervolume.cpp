#include "optimizer/hypervolume.h"

#include <cmath>
#include <stdexcept>

#include "optimizer/pagmo_loader.h"

namespace sadfor::opt {

double hypervolume(const std::vector<std::vector<double>>& points, const std::vector<double>& reference) {
  if (reference.empty()) throw std::invalid_argument("hypervolume: empty reference point");
  for (double r : reference)
    if (!std::isfinite(r)) throw std::invalid_argument("hypervolume: the reference point must be finite");
  std::vector<std::vector<double>> inside;
  for (const auto& p : points) {
    if (p.size() != reference.size()) throw std::invalid_argument("hypervolume: a point's size differs from the reference's");
    bool dominates = true;
    for (std::size_t k = 0; k < p.size(); ++k) {
      if (!std::isfinite(p[k])) throw std::invalid_argument("hypervolume: a point has a non-finite objective");
      dominates = dominates && p[k] < reference[k];
    }
    if (dominates) inside.push_back(p);
  }
  if (inside.empty()) return 0.0;
  if (reference.size() == 1) {
    double best = inside.front()[0];
    for (const auto& p : inside) best = std::min(best, p[0]);
    return reference[0] - best;
  }
  return pagmo_api().hypervolume(inside, reference);
}

}  // namespace sadfor::opt
