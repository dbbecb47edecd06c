#include "core/layout.h"

#include <cmath>
#include <sstream>

#include "core/units.h"

namespace sadfor {

namespace {

/// Angle at the spin axis between two pivots at distances r1, r2 with centre distance d (law of cosines).
double apex_angle(double r1, double r2, double d) {
  return std::acos((r1 * r1 + r2 * r2 - d * d) / (2.0 * r1 * r2));
}

bool closes(double r1, double r2, double d) { return d > std::abs(r1 - r2) && d < r1 + r2; }

Eigen::Vector2d polar(double r, double ang) { return {r * std::cos(ang), r * std::sin(ang)}; }

}  // namespace

std::string check_layout(const TrainDesign& t, double a_mm) {
  std::ostringstream os;
  const double c12 = t.R_P1_mm + t.r_p2_mm, c23 = t.R_P2_mm + t.r_p3_mm;
  if (!closes(t.R1_mm, t.R2_mm, c12))
    os << "train.R2_mm: value " << t.R2_mm << ": the rotor/gear-2 centre distance " << c12
       << " mm cannot be closed with R1_mm=" << t.R1_mm;
  else if (!closes(t.R2_mm, t.R3_mm, c23))
    os << "train.R3_mm: value " << t.R3_mm << ": the gear-2/wheel centre distance " << c23
       << " mm cannot be closed with R2_mm=" << t.R2_mm;
  else if (!closes(t.R3_mm, t.R4_mm, a_mm))
    os << "train.R4_mm: value " << t.R4_mm << ": the wheel/pallet distance a=" << a_mm
       << " mm cannot be closed with R3_mm=" << t.R3_mm;
  return os.str();
}

PlateLayout make_layout(const TrainDesign& t, double a_mm) {
  using units::mm;
  PlateLayout L;
  const double g2 = apex_angle(t.R1_mm, t.R2_mm, t.R_P1_mm + t.r_p2_mm);
  const double g3 = g2 + (t.mirror_wheel ? -1.0 : 1.0) * apex_angle(t.R2_mm, t.R3_mm, t.R_P2_mm + t.r_p3_mm);
  const double g4 = g3 + (t.mirror_pallet ? -1.0 : 1.0) * apex_angle(t.R3_mm, t.R4_mm, a_mm);
  L.O1 = polar(t.R1_mm * mm, 0.0);
  L.O2 = polar(t.R2_mm * mm, g2);
  L.O3 = polar(t.R3_mm * mm, g3);
  L.O4 = polar(t.R4_mm * mm, g4);
  // External meshes reverse the sense twice: rotor and escape wheel turn the same way.
  L.s_rotor = t.rotor_sense;
  L.s_gear2 = -t.rotor_sense;
  L.s_wheel = t.rotor_sense;
  L.ex = (L.O3 - L.O4).normalized();
  const Eigen::Vector2d zx(-L.ex.y(), L.ex.x());  // z cross ex
  L.ey = static_cast<double>(L.s_wheel) * zx;
  return L;
}

}  // namespace sadfor
