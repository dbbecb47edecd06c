// Sine and cosine of one angle together, for the right-hand side and the guards (docs/model.md 11.1).
//
// The library's sincos is accurate for every argument, which costs it a general argument reduction
// and branches; the simulation's angles are wheel, rotor and contact angles of at most a few
// thousand radians. This version reduces by the nearest multiple k of pi/2 with pi/2 split in two
// (Cody & Waite; the first part has 33 significant bits, so k * part exactly for |k| < 2^20) and
// evaluates the two minimax polynomials of fdlibm's __kernel_sin / __kernel_cos (Sun
// Microsystems, 1993; error below one ulp on [-pi/4, pi/4]) on the reduced argument. Result within
// about one ulp of the exact values for |x| < 1e5 (tests/test_trig.cpp checks 2e-16 absolute against
// std::sin and std::cos); beyond that, or for a non-finite x, it falls back to std::sin/std::cos.
#pragma once

#include <cmath>

namespace sadfor {

struct SinCos {
  double s, c;
};

inline SinCos sincos(double x) {
  if (!(std::fabs(x) < 1e5)) return {std::sin(x), std::cos(x)};
  constexpr double kTwoOverPi = 6.36619772367581382433e-01;
  constexpr double kPio2Hi = 1.57079632673412561417e+00;  // first 33 bits of pi/2
  constexpr double kPio2Lo = 6.07710050650619224932e-11;  // pi/2 - kPio2Hi
  // Nearest integer by the 1.5 * 2^52 shift (round to nearest, no library call; |x 2/pi| < 2^51).
  constexpr double kShift = 6755399441055744.0;
  const double k = (x * kTwoOverPi + kShift) - kShift;
  const double r = (x - k * kPio2Hi) - k * kPio2Lo;  // |r| <= pi/4 (+ a few ulps)
  const double z = r * r;
  // fdlibm __kernel_sin (S1..S6) and __kernel_cos (C1..C6) with a zero tail.
  constexpr double S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03,
                   S3 = -1.98412698298579493134e-04, S4 = 2.75573137070700676789e-06,
                   S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
  constexpr double C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03,
                   C3 = 2.48015872894767294178e-05, C4 = -2.75573143513906633035e-07,
                   C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;
  const double sr = r + r * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))));
  // cos r = 1 - z/2 + z^2 P(z), summed as fdlibm does for |r| > 0.3 (w = 1 - hz carries the
  // rounding of 1 - z/2 exactly enough for one ulp).
  const double hz = 0.5 * z;
  const double w = 1.0 - hz;
  const double cr = w + (((1.0 - w) - hz) + z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6))))));
  switch (static_cast<long>(k) & 3) {
    case 0: return {sr, cr};
    case 1: return {cr, -sr};
    case 2: return {-sr, -cr};
    default: return {-cr, sr};
  }
}

}  // namespace sadfor
