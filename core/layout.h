// Plate layout: where the four pivots sit relative to the spin axis, and the rotation senses.
// Plate frame: origin on the spin axis, z along the spin (the plate turns counter-clockwise at
// omega), rotor pivot O1 on +x. Each pivot follows from its distance to the spin axis and its
// centre distance to the previous pivot (paper Table 4), up to the mirror choices in TrainDesign.
#pragma once

#include <string>

#include <Eigen/Core>

#include "core/parameters.h"

namespace sadfor {

struct PlateLayout {
  Eigen::Vector2d O1, O2, O3, O4;  ///< rotor, gear 2, escape wheel, pallet pivots (m)
  int s_rotor = 1, s_gear2 = -1, s_wheel = 1;  ///< plate-frame sense of each body's forward rotation
  /// Escapement frame (escapement.h) axes in the plate frame: x from the pallet pivot to the wheel
  /// pivot; y chosen so that the wheel's forward rotation is counter-clockwise in that frame.
  Eigen::Vector2d ex, ey;
  /// Maps an escapement-frame vector to the plate frame.
  Eigen::Vector2d to_plate(double vx, double vy) const { return vx * ex + vy * ey; }
};

/// "" when the triangles of the layout close, else one line naming the offending key.
std::string check_layout(const TrainDesign& t, double a_mm);

PlateLayout make_layout(const TrainDesign& t, double a_mm);

}  // namespace sadfor
