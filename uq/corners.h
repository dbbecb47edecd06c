// Deterministic tolerance stacks: the vertices of a tolerance box, or the one-at-a-time extremes,
// at which the worst case of a design is sought without any probability model.
#pragma once

#include <cstddef>
#include <vector>

namespace sadfor::uq {

/// Every vertex of the box [lower_i, upper_i], i < d: 2^d points, vertex j taking upper_i where
/// bit i of j is set. Throws std::invalid_argument if the sizes differ, d is 0, or 2^d > max_points.
std::vector<std::vector<double>> box_vertices(const std::vector<double>& lower, const std::vector<double>& upper,
                                              std::size_t max_points = 65536);

/// The centre point followed by, for each i, the centre with coordinate i at lower_i and then at
/// upper_i: 2d + 1 points. centre has size d.
std::vector<std::vector<double>> one_at_a_time(const std::vector<double>& centre, const std::vector<double>& lower,
                                               const std::vector<double>& upper);

}  // namespace sadfor::uq
