// Pareto dominance and the non-dominated front of a finite set of objective vectors, for the
// trade-off tables of the design studies.
//
// A point is one std::vector<double> of objective values, one entry per objective, in the order of
// the `senses` vector that says whether each objective is minimized or maximized. Objective values
// carry whatever units their objectives have; only their order matters here.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace sadfor::opt {

/// Whether an objective improves downwards (Minimize) or upwards (Maximize).
enum class Sense { Minimize, Maximize };

/// "min" for Minimize, "max" for Maximize (the spelling of the study files and tables).
const char* to_string(Sense s);

/// A named objective of a study.
struct Objective {
  std::string name;
  Sense sense = Sense::Minimize;
};

/// True when a dominates b: a is no worse than b in every objective and strictly better in at least
/// one, "better" read per objective from `senses`. Any comparison involving NaN counts as "not no
/// worse", so a point containing NaN never dominates and is never dominated.
/// Throws std::invalid_argument if senses is empty or a, b and senses differ in size.
bool dominates(const std::vector<double>& a, const std::vector<double>& b, const std::vector<Sense>& senses);

/// Indices (ascending, i.e. input order) of the non-dominated points. Of exactly equal points
/// (every objective compares ==) only the first occurrence is kept, so the returned points are
/// mutually non-dominated and distinct. Points containing NaN are never on the front. Empty input
/// gives an empty front. O(n^2) in the number of points.
/// Throws std::invalid_argument if senses is empty or any point's size differs from senses.size().
std::vector<std::size_t> non_dominated(const std::vector<std::vector<double>>& points, const std::vector<Sense>& senses);

/// Returns `front` (indices into points) ordered for tabulation: by the first objective's value
/// ascending, ties broken by the next objectives in turn, then by index. The order is by value
/// regardless of sense.
/// Throws std::out_of_range for an index >= points.size() and std::invalid_argument if a referenced
/// point contains NaN (which has no place in an order, and never is on a front).
std::vector<std::size_t> sort_front(const std::vector<std::vector<double>>& points, std::vector<std::size_t> front);

}  // namespace sadfor::opt
