#include "core/escapement.h"

#include <algorithm>
#include <cmath>

#include "core/trig.h"
#include "core/units.h"

namespace sadfor {

const char* to_string(Surface s) {
  switch (s) {
    case Surface::Entrance: return "entrance";
    case Surface::Exit: return "exit";
    case Surface::EntranceEnd: return "entrance_end";
    case Surface::ExitEnd: return "exit_end";
  }
  return "unknown";
}

const char* describe(Surface s) {
  switch (s) {
    case Surface::Entrance: return "entrance working face";
    case Surface::Exit: return "exit working face";
    case Surface::EntranceEnd: return "end of the entrance arm";
    case Surface::ExitEnd: return "end of the exit arm";
  }
  return "unknown surface";
}

namespace {
// Anchor points of the construction (docs/model.md 2.3): Table 1 (L' = 2.30 mm, lambda = 94.574 deg,
// c = 3.332 mm, alpha_ex = 30.2869 deg) and Table 5 row 4 (L' = 2.25 mm, lambda = 95.49 deg,
// c = 3.25 mm, alpha_ex = 30.43 deg).
constexpr double kL1 = 2.30, kLambda1 = 94.574, kC1 = 3.332, kAlphaEx1 = 30.2869;
constexpr double kL2 = 2.25, kLambda2 = 95.49, kC2 = 3.25, kAlphaEx2 = 30.43;
}  // namespace

PalletConstruction construct_pallet(double lambda_deg, double L_prime_mm) {
  using units::deg;
  // Arm tips lie on a chord at distance k(L') from the pivot: c cos(lambda/2) = k.
  const double k1 = kC1 * std::cos(0.5 * kLambda1 * deg);
  const double k2 = kC2 * std::cos(0.5 * kLambda2 * deg);
  // Exit surface inclined delta(L') to the pallet bisector: alpha_ex = lambda/2 - delta.
  const double d1 = 0.5 * kLambda1 - kAlphaEx1;
  const double d2 = 0.5 * kLambda2 - kAlphaEx2;
  const double w = (L_prime_mm - kL1) / (kL2 - kL1);  // linear in L' through the two anchors
  const double k = k1 + w * (k2 - k1);
  const double delta = d1 + w * (d2 - d1);
  PalletConstruction p;
  p.alpha_en_deg = 90.0 - 0.5 * lambda_deg;  // entrance surface along the chord of the arm tips
  p.alpha_ex_deg = 0.5 * lambda_deg - delta;
  p.c_mm = k / std::cos(0.5 * lambda_deg * deg);
  return p;
}

ResolvedPallet resolved_pallet(const EscapementDesign& d) {
  if (d.has_pallet_angles) return {d.c_mm, d.alpha_en_deg, d.alpha_ex_deg, false};
  // eq. (M9): the constructed pallet plus its deviations (0 unless toleranced).
  const PalletConstruction p = construct_pallet(d.lambda_deg, d.L_prime_mm);
  return {p.c_mm + d.c_deviation_mm, p.alpha_en_deg + d.alpha_en_deviation_deg, p.alpha_ex_deg + d.alpha_ex_deviation_deg,
          true};
}

ResolvedPallet resolved_pallet(const SimulationInput& in) { return resolved_pallet(in.design); }

EscapementGeometry make_escapement(const EscapementDesign& d) {
  using units::deg;
  using units::mm;
  EscapementGeometry g{};
  const ResolvedPallet p = resolved_pallet(d);
  g.a = d.a_mm * mm;
  g.b = d.b_mm * mm;
  g.c = p.c_mm * mm;
  g.lambda = d.lambda_deg * deg;
  g.alpha_en = p.alpha_en_deg * deg;
  g.alpha_ex = p.alpha_ex_deg * deg;
  g.n_teeth = d.n_teeth;
  g.pitch = 2.0 * units::pi / d.n_teeth;
  g.face_en = d.face_length_en_mm * mm;
  g.face_ex = d.face_length_ex_mm * mm;
  g.phi_start = d.phi_start_deg * deg;
  g.sin_en = std::sin(g.alpha_en);
  g.cos_en = std::cos(g.alpha_en);
  g.sin_ex = std::sin(g.alpha_ex);
  g.cos_ex = std::cos(g.alpha_ex);
  g.sin_dth = std::sin(g.alpha_ex - g.lambda - g.alpha_en);
  g.cos_dth = std::cos(g.alpha_ex - g.lambda - g.alpha_en);
  g.teeth_between = d.teeth_between != 0 ? d.teeth_between : tooth_pitches_between(g);
  return g;
}

SurfaceContact surface_contact(const EscapementGeometry& G, Surface s, double phi, double psi) {
  const double theta = psi + G.arm_offset(s) + G.alpha(s);
  const SinCos t = sincos(theta), p = sincos(phi);
  return surface_contact(G, s, t.s, t.c, p.s, p.c);
}

double tip_crossing_half_angle(const EscapementGeometry& G) {
  return std::acos((G.a * G.a + G.b * G.b - G.c * G.c) / (2.0 * G.a * G.b));
}

int tooth_pitches_between(const EscapementGeometry& G) {
  const double pitches = 2.0 * tip_crossing_half_angle(G) / G.pitch;
  return std::isfinite(pitches) ? static_cast<int>(std::floor(pitches)) : 0;  // 0: the circles do not cross
}

double penetration_guard(const EscapementGeometry& G, Surface s, double phi, double psi, int* active) {
  return penetration_guard(G, s, surface_contact(G, s, phi, psi), active);
}

double penetration_guard(const EscapementGeometry& G, Surface s, const SurfaceContact& k, int* active) {
  const double parts[3] = {k.gap, -k.g, k.g - G.face_length(s)};
  int i = 0;
  if (parts[1] > parts[i]) i = 1;
  if (parts[2] > parts[i]) i = 2;
  if (active) *active = i;
  return parts[i];
}

double penetration_depth(const EscapementGeometry& G, Surface s, double phi, double psi) {
  return std::max(0.0, -penetration_guard(G, arm_of(s), phi, psi));
}

double gap_acceleration(const EscapementGeometry& G, Surface s, const SurfaceContact& k, double phidot,
                        double psidot, double phidd, double psidd) {
  // eq. (E6): d/dt of f' = A phi' - D psi' with dA = -Bw (dphi - dpsi), dD = dA - a sin(theta) dpsi.
  const double rel = phidot - psidot;
  const double fdd = k.A * phidd - k.D * psidd - k.Bw * rel * rel + G.a * k.sin_theta * psidot * psidot;
  return EscapementGeometry::kappa(s) * fdd;
}

namespace {
Constraint solve_constraint_at(const EscapementGeometry& G, Surface s, double sp, double cp, bool with_angle) {
  Constraint r{};
  const double tx = G.a + G.b * cp, ty = G.b * sp;
  const double rho = std::sqrt(tx * tx + ty * ty), inv_rho = 1.0 / rho;
  const double q = G.c * G.sin_alpha(s) * inv_rho;
  if (!(q < 1.0)) {
    r.valid = false;
    return r;
  }
  // eq. (M5): rho sin(beta - theta) + c sin(alpha) = 0, branch with D = rho cos(theta - beta) > 0,
  // so theta = beta + asin(q); its sine and cosine follow from those of beta and of asin(q).
  const double sb = ty * inv_rho, cb = tx * inv_rho, cq = std::sqrt(1.0 - q * q);
  const double st = sb * cq + cb * q, ct = cb * cq - sb * q;
  if (with_angle) r.psi = std::atan2(ty, tx) + std::asin(q) - G.alpha(s) - G.arm_offset(s);
  r.contact = surface_contact(G, s, st, ct, sp, cp);
  const SurfaceContact& k = r.contact;
  // eq. (M7): psi' = A/D; eq. (M8): psi'' from differentiating A/D with theta' = psi'.
  const double inv_D = 1.0 / k.D;
  r.dpsi = k.A * inv_D;
  const double one_m = 1.0 - r.dpsi;
  const double dA = -k.Bw * one_m;
  const double dD = -G.a * st * r.dpsi - k.Bw * one_m;
  r.ddpsi = (dA - r.dpsi * dD) * inv_D;  // (dA D - A dD) / D^2
  r.valid = true;
  return r;
}
}  // namespace

Constraint solve_constraint(const EscapementGeometry& G, Surface s, double phi, bool with_angle) {
  const SinCos p = sincos(phi);
  return solve_constraint_at(G, s, p.s, p.c, with_angle);
}

Constraint solve_constraint_from(const EscapementGeometry& G, Surface s, double sin_phi, double cos_phi) {
  return solve_constraint_at(G, s, sin_phi, cos_phi, false);
}

}  // namespace sadfor
