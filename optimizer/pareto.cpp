#include "optimizer/pareto.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace sadfor::opt {

namespace {

bool has_nan(const std::vector<double>& p) {
  return std::any_of(p.begin(), p.end(), [](double v) { return std::isnan(v); });
}

// Sizes are checked by the callers, once per call rather than once per pair.
bool dominates_unchecked(const std::vector<double>& a, const std::vector<double>& b, const std::vector<Sense>& senses) {
  bool strictly_better = false;
  for (std::size_t k = 0; k < senses.size(); ++k) {
    const bool minimize = senses[k] == Sense::Minimize;
    // Written as "no worse" rather than "not worse" so that a NaN on either side fails it.
    const bool no_worse = minimize ? a[k] <= b[k] : a[k] >= b[k];
    if (!no_worse) return false;
    if (minimize ? a[k] < b[k] : a[k] > b[k]) strictly_better = true;
  }
  return strictly_better;
}

}  // namespace

const char* to_string(Sense s) {
  return s == Sense::Minimize ? "min" : "max";
}

bool dominates(const std::vector<double>& a, const std::vector<double>& b, const std::vector<Sense>& senses) {
  if (senses.empty()) throw std::invalid_argument("dominates: no objectives");
  if (a.size() != senses.size() || b.size() != senses.size())
    throw std::invalid_argument("dominates: point sizes differ from the number of objectives");
  return dominates_unchecked(a, b, senses);
}

std::vector<std::size_t> non_dominated(const std::vector<std::vector<double>>& points, const std::vector<Sense>& senses) {
  if (senses.empty()) throw std::invalid_argument("non_dominated: no objectives");
  for (const auto& p : points)
    if (p.size() != senses.size())
      throw std::invalid_argument("non_dominated: point size differs from the number of objectives");

  std::vector<std::size_t> front;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (has_nan(points[i])) continue;
    bool keep = true;
    for (std::size_t j = 0; j < points.size() && keep; ++j) {
      if (j == i) continue;
      // An earlier equal point stands for this one; if that one is dominated, so is this.
      keep = !dominates_unchecked(points[j], points[i], senses) && !(j < i && points[j] == points[i]);
    }
    if (keep) front.push_back(i);
  }
  return front;
}

std::vector<std::size_t> sort_front(const std::vector<std::vector<double>>& points, std::vector<std::size_t> front) {
  for (std::size_t i : front) {
    if (i >= points.size()) throw std::out_of_range("sort_front: index beyond the points");
    if (has_nan(points[i])) throw std::invalid_argument("sort_front: point contains NaN");
  }
  // Without NaN, vector's lexicographic < is a strict weak order; the index makes it total.
  std::sort(front.begin(), front.end(), [&points](std::size_t a, std::size_t b) {
    if (points[a] < points[b]) return true;
    if (points[b] < points[a]) return false;
    return a < b;
  });
  return front;
}

}  // namespace sadfor::opt
