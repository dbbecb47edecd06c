// Unit conversions used at the edges of the core (inputs are in mm, g, g*mm^2, deg, rpm).
#pragma once

#include <numbers>

namespace sadfor::units {

inline constexpr double pi = std::numbers::pi;
inline constexpr double mm = 1e-3;                ///< m per mm
inline constexpr double g = 1e-3;                 ///< kg per g
inline constexpr double g_mm2 = 1e-9;             ///< kg*m^2 per g*mm^2
inline constexpr double deg = pi / 180.0;         ///< rad per degree
inline constexpr double rpm = 2.0 * pi / 60.0;    ///< rad/s per rev/min

}  // namespace sadfor::units
