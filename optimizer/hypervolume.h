// The hypervolume of a front: the measure (area in 2-D, volume in 3-D) of the objective space that
// the front's points dominate and that dominates a reference point, all objectives minimised. A
// larger hypervolume is a better front for one reference point; it is the measure used to compare
// the sampled front with NSGA-II's (docs/studies.md §6). Computed exactly by pagmo's hypervolume.
#pragma once

#include <vector>

namespace sadfor::opt {

/// Hypervolume of points (each of the reference's size, every objective minimised) with respect to
/// reference. Points that do not strictly dominate the reference in every objective add nothing
/// and are left out (pagmo refuses them); no point left gives 0. Throws std::invalid_argument for a
/// size mismatch, an empty reference or a non-finite value.
double hypervolume(const std::vector<std::vector<double>>& points, const std::vector<double>& reference);

}  // namespace sadfor::opt
