#include "uq/corners.h"

#include <stdexcept>
#include <string>

namespace sadfor::uq {

std::vector<std::vector<double>> box_vertices(const std::vector<double>& lower, const std::vector<double>& upper,
                                              std::size_t max_points) {
  const std::size_t d = lower.size();
  if (d == 0 || upper.size() != d) throw std::invalid_argument("box_vertices: lower and upper must have the same, non-zero size");
  if (d >= 63 || (std::size_t{1} << d) > max_points)
    throw std::invalid_argument("box_vertices: 2^" + std::to_string(d) + " vertices exceed the limit of " +
                                std::to_string(max_points) + "; use one_at_a_time");
  const std::size_t count = std::size_t{1} << d;
  std::vector<std::vector<double>> points(count, std::vector<double>(d));
  for (std::size_t j = 0; j < count; ++j)
    for (std::size_t i = 0; i < d; ++i) points[j][i] = (j >> i) & 1U ? upper[i] : lower[i];
  return points;
}

std::vector<std::vector<double>> one_at_a_time(const std::vector<double>& centre, const std::vector<double>& lower,
                                               const std::vector<double>& upper) {
  const std::size_t d = centre.size();
  if (d == 0 || lower.size() != d || upper.size() != d)
    throw std::invalid_argument("one_at_a_time: centre, lower and upper must have the same, non-zero size");
  std::vector<std::vector<double>> points;
  points.reserve(2 * d + 1);
  points.push_back(centre);
  for (std::size_t i = 0; i < d; ++i) {
    points.push_back(centre);
    points.back()[i] = lower[i];
    points.push_back(centre);
    points.back()[i] = upper[i];
  }
  return points;
}

}  // namespace sadfor::uq
