// Geometry of the pallet (verge) and the escape wheel: working surfaces, the coupled-motion
// constraint psi(phi) and its derivatives, gap functions for contact detection.
//
// Frame (docs/model.md section 2): pallet pivot O_P at the origin, wheel pivot O_S at (a, 0).
// A tooth tip at wheel angle phi sits at T = (a + b cos phi, b sin phi). The entrance arm tip is at
// c*(cos psi, sin psi), the exit arm tip at c*(cos(psi - lambda), sin(psi - lambda)). Each working
// surface is the straight line through its arm tip inclined at alpha to the arm, direction
// u = (cos theta, sin theta), theta = arm angle + alpha. All lengths in m, angles in rad.
#pragma once

#include <limits>

#include "core/parameters.h"

namespace sadfor {

/// The contact surfaces of the pallet. Each arm has its working face (the line through its arm tip
/// inclined at alpha to the arm) and its end face: the line through the same arm tip perpendicular
/// to the working face, which closes the arm's solid at the tip (docs/model.md 2.6). A tooth that
/// reaches an arm from beyond its tip strikes the end face.
enum class Surface { Entrance = 0, Exit = 1, EntranceEnd = 2, ExitEnd = 3 };
const char* to_string(Surface s);
/// A phrase for messages: "entrance working face", "end of the exit arm", ...
const char* describe(Surface s);
/// The arm a surface belongs to: its working face (Entrance or Exit).
constexpr Surface arm_of(Surface s) { return s == Surface::EntranceEnd ? Surface::Entrance : (s == Surface::ExitEnd ? Surface::Exit : s); }
/// The end face of an arm (of its working face or of itself).
constexpr Surface end_of(Surface s) { return arm_of(s) == Surface::Entrance ? Surface::EntranceEnd : Surface::ExitEnd; }
constexpr bool is_end_face(Surface s) { return s == Surface::EntranceEnd || s == Surface::ExitEnd; }

/// Pallet dimensions constructed from lambda and L' (docs/model.md section 2.3, fitted to Table 5).
struct PalletConstruction {
  double c_mm, alpha_en_deg, alpha_ex_deg;
};
PalletConstruction construct_pallet(double lambda_deg, double L_prime_mm);

/// Pallet dimensions of an input as simulated: the given ones, or the construction from lambda, L'
/// plus the design's deviations c_deviation_mm, alpha_en_deviation_deg, alpha_ex_deviation_deg
/// (docs/model.md (M9)).
struct ResolvedPallet {
  double c_mm, alpha_en_deg, alpha_ex_deg;
  bool constructed;
};
ResolvedPallet resolved_pallet(const EscapementDesign& d);
ResolvedPallet resolved_pallet(const SimulationInput& in);

/// Resolved escapement geometry in SI units.
struct EscapementGeometry {
  double a, b, c, lambda, alpha_en, alpha_ex;  ///< m, rad
  double pitch;                                ///< 2*pi/N, rad
  int n_teeth;
  int teeth_between;  ///< NT: as given, or tooth_pitches_between when the design leaves it 0
  double face_en, face_ex;                     ///< usable surface lengths from the arm tip, m
  double phi_start;                            ///< rad
  double sin_en, cos_en, sin_ex, cos_ex;       ///< sines and cosines of alpha_en, alpha_ex
  /// Sine and cosine of theta_exit - theta_entrance = alpha_ex - lambda - alpha_en, the angle between
  /// the two surface directions (the same at every psi).
  double sin_dth, cos_dth;

  // An end face is a surface line through the same arm tip at alpha' = alpha - 90 deg (direction
  // u' = -n of its working face, normal n' = u), docs/model.md 2.6: sin alpha' = -cos alpha,
  // cos alpha' = sin alpha.
  double sin_alpha(Surface s) const {
    switch (s) {
      case Surface::Entrance: return sin_en;
      case Surface::Exit: return sin_ex;
      case Surface::EntranceEnd: return -cos_en;
      case Surface::ExitEnd: return -cos_ex;
    }
    return 0;
  }
  double cos_alpha(Surface s) const {
    switch (s) {
      case Surface::Entrance: return cos_en;
      case Surface::Exit: return cos_ex;
      case Surface::EntranceEnd: return sin_en;
      case Surface::ExitEnd: return sin_ex;
    }
    return 0;
  }

  double alpha(Surface s) const {
    const double a = arm_of(s) == Surface::Entrance ? alpha_en : alpha_ex;
    return is_end_face(s) ? a - 0.5 * 3.14159265358979323846 : a;
  }
  /// Arm angle offset from psi: 0 for the entrance arm, -lambda for the exit arm.
  double arm_offset(Surface s) const { return arm_of(s) == Surface::Entrance ? 0.0 : -lambda; }
  /// Length of a surface from its arm tip: the working faces' usable lengths; an end face is a
  /// half-line, as the arm's solid is unbounded behind its working face (docs/model.md 2.6).
  double face_length(Surface s) const {
    if (is_end_face(s)) return std::numeric_limits<double>::infinity();
    return s == Surface::Entrance ? face_en : face_ex;
  }
  /// kappa: sign that turns the signed distance f into a gap (> 0 on the wheel's free side). An end
  /// face has its arm's kappa (docs/model.md 2.6).
  static double kappa(Surface s) { return arm_of(s) == Surface::Entrance ? -1.0 : 1.0; }
  /// sigma: the contact lies beyond the arm tip (+1, entrance) or inside it (-1, exit) along u; an
  /// end face runs along -u' at the entrance and +u' at the exit.
  static double sigma(Surface s) {
    switch (s) {
      case Surface::Entrance: return 1.0;
      case Surface::Exit: return -1.0;
      case Surface::EntranceEnd: return -1.0;
      case Surface::ExitEnd: return 1.0;
    }
    return 0;
  }
};

EscapementGeometry make_escapement(const EscapementDesign& d);

/// Everything about one tooth tip against one surface at (phi, psi).
struct SurfaceContact {
  double sin_theta, cos_theta;  ///< of the surface direction angle theta
  double f;       ///< signed distance of the tip from the surface line (eq. M4)
  double gap;     ///< kappa*f, > 0 when separated
  double g;       ///< position of the tip's foot along the surface from the arm tip (> 0 on the face)
  double A;       ///< moment arm of the normal about O_S: b cos(phi - theta) = df/dphi
  double D;       ///< moment arm of the normal about O_P: T.u = -df/dpsi
  double Bw;      ///< moment arm of the tangential force about O_S: b sin(phi - theta)
  double Cp;      ///< moment arm of the tangential force about O_P: c sin(alpha) - f
};
SurfaceContact surface_contact(const EscapementGeometry& g, Surface s, double phi_tip, double psi);

/// surface_contact with the sines and cosines of phi_tip and of the surface angle theta already
/// known (callers evaluating many teeth share them). Inline: a caller that needs only some of the
/// fields (the guards: gap and g for each candidate tooth) gets only those computed.
inline SurfaceContact surface_contact(const EscapementGeometry& G, Surface s, double st, double ct, double sp,
                                      double cp) {
  SurfaceContact k{};
  k.sin_theta = st;
  k.cos_theta = ct;
  const double s_pt = sp * ct - cp * st;  // sin(phi - theta)
  const double c_pt = cp * ct + sp * st;  // cos(phi - theta)
  const double ca = G.cos_alpha(s), sa = G.sin_alpha(s);
  // eq. (M4): f = n.T - n.P with n = (-sin theta, cos theta), P the arm tip.
  k.f = G.b * s_pt - G.a * st + G.c * sa;
  k.gap = EscapementGeometry::kappa(s) * k.f;
  k.A = G.b * c_pt;
  k.D = G.a * ct + G.b * c_pt;
  k.g = EscapementGeometry::sigma(s) * (k.D - G.c * ca);  // eq. (M6): D = c cos(alpha) + sigma*g
  k.Bw = G.b * s_pt;
  k.Cp = G.c * sa - k.f;
  return k;
}

/// Sine and cosine of the direction angle of the other working face from those of working face
/// `from` at the same pallet angle (angle addition with sin_dth, cos_dth).
inline void other_surface_direction(const EscapementGeometry& g, Surface from, double sin_from, double cos_from,
                                    double& sin_to, double& cos_to) {
  const double sd = from == Surface::Entrance ? g.sin_dth : -g.sin_dth;
  sin_to = sin_from * g.cos_dth + cos_from * sd;
  cos_to = cos_from * g.cos_dth - sin_from * sd;
}

/// Half the angle, seen from the wheel pivot, between the two crossings of the tip circle (radius b
/// about O_S) with the arm-tip circle (radius c about O_P): the crossings are at phi = pi -+ this
/// (law of cosines in the triangle O_P O_S T). NaN when the circles do not cross.
double tip_crossing_half_angle(const EscapementGeometry& g);
/// NT: the whole tooth pitches between the two crossings (the entrance and exit working regions),
/// floor(2 * tip_crossing_half_angle / pitch); 4 for the paper's design (71.8 deg = 4.39 pitches);
/// 0 when the circles do not cross.
int tooth_pitches_between(const EscapementGeometry& g);

/// The sector of tooth-tip angles (rad, escapement frame, as phi + j*pitch) in which a tooth is a
/// contact candidate of an arm: 95-185 deg for the entrance, 175-265 deg for the exit (docs/model.md
/// 9.2). The guards, the contact invariant and the start check all use it.
inline void candidate_sector(Surface arm, double& lo, double& hi) {
  constexpr double deg = 3.14159265358979323846 / 180.0;
  const double lo_deg = arm_of(arm) == Surface::Entrance ? 95.0 : 175.0;
  lo = lo_deg * deg;
  hi = (lo_deg + 90.0) * deg;
}

/// Penetration guard of a working face: max(gap, -g, g - face_length); negative iff the tip is
/// inside the region behind the working face (the arm's solid). Its parts are the working face
/// (0), the arm's end face (1) and the far-end line (2). Continuous, so its zero crossings can be
/// located by bracketing.
double penetration_guard(const EscapementGeometry& g, Surface s, double phi_tip, double psi,
                         int* active_component = nullptr);
/// The same from a contact already computed for surface s.
double penetration_guard(const EscapementGeometry& g, Surface s, const SurfaceContact& k,
                         int* active_component = nullptr);

/// Depth of a tooth tip inside the solid of the arm of surface s (m): the distance to the nearest
/// boundary of the region behind the working face, -penetration_guard, and 0 outside it.
double penetration_depth(const EscapementGeometry& g, Surface s, double phi_tip, double psi);

/// Second time derivative of the gap kappa*f of a tip against surface s in free motion (m/s^2),
/// from the rates and accelerations of both bodies (docs/model.md (E6)):
/// f'' = A phi'' - D psi'' - Bw (phi' - psi')^2 + a sin(theta) psi'^2.
double gap_acceleration(const EscapementGeometry& g, Surface s, const SurfaceContact& k, double phidot,
                        double psidot, double phidd, double psidd);

/// The coupled-motion constraint f(phi, psi) = 0 solved for psi, with d psi/d phi and d2 psi/d phi2.
struct Constraint {
  bool valid;  ///< false when the tip cannot touch the surface line (c sin alpha > rho)
  double psi, dpsi, ddpsi;
  SurfaceContact contact;
};
/// with_angle = false skips the angle psi itself (left 0; an atan2 and an asin): the equations of
/// motion and the guards need only its sine and cosine (contact.sin_theta, cos_theta) and rates.
Constraint solve_constraint(const EscapementGeometry& g, Surface s, double phi_tip, bool with_angle = true);
/// solve_constraint without the angle, from the sine and cosine of phi_tip (callers that have them).
Constraint solve_constraint_from(const EscapementGeometry& g, Surface s, double sin_phi, double cos_phi);

}  // namespace sadfor
