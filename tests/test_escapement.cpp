// Tests of core/escapement.{h,cpp}: the coupled-motion constraint psi(phi) and its derivatives, the
// contact quantities (g, A, D, Bw, Cp), the pallet construction against paper Tables 1 and 5, and
// the penetration guard.  Every reference value is recomputed here from raw vector geometry
// (tooth tip T, arm tip P, face direction u), independently of the formulas in the core.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <utility>
#include <vector>

#include "core/escapement.h"
#include "core/parameters.h"
#include "core/trig.h"

using namespace sadfor;

namespace {

const double kPi = std::acos(-1.0);
const double kDeg = kPi / 180.0;

struct V2 {
  double x, y;
};
V2 operator-(V2 a, V2 b) { return {a.x - b.x, a.y - b.y}; }
double dot(V2 a, V2 b) { return a.x * b.x + a.y * b.y; }
double cross(V2 a, V2 b) { return a.x * b.y - a.y * b.x; }

/// Raw geometry of one tooth tip against one surface, written from the frame definition only.
struct Raw {
  V2 T, P, u, n;
  double f;  ///< cross(u, T - P): signed distance of the tip from the face line
  double s;  ///< (T - P).u: position of the tip's foot along u from the arm tip
};

Raw raw(const EscapementGeometry& G, Surface s, double phi, double psi) {
  const double off = s == Surface::Entrance ? 0.0 : -G.lambda;
  const double al = s == Surface::Entrance ? G.alpha_en : G.alpha_ex;
  Raw r;
  r.T = {G.a + G.b * std::cos(phi), G.b * std::sin(phi)};
  r.P = {G.c * std::cos(psi + off), G.c * std::sin(psi + off)};
  r.u = {std::cos(psi + off + al), std::sin(psi + off + al)};
  r.n = {-r.u.y, r.u.x};
  r.f = cross(r.u, r.T - r.P);
  r.s = dot(r.T - r.P, r.u);
  return r;
}

/// Independent solve of f(phi, psi) = 0 for psi: scan psi over a full turn, bisect every sign
/// change, keep the roots on the branch where the tip lies ahead of the pivot along u (T.u > 0).
std::vector<double> raw_roots(const EscapementGeometry& G, Surface s, double phi) {
  std::vector<double> roots;
  const int n = 7200;
  auto f = [&](double psi) { return raw(G, s, phi, psi).f; };
  for (int i = 0; i < n; ++i) {
    double lo = -kPi + 2 * kPi * i / n, hi = -kPi + 2 * kPi * (i + 1) / n;
    double flo = f(lo), fhi = f(hi);
    if (flo == 0.0) {
      roots.push_back(lo);
      continue;
    }
    if (flo * fhi > 0) continue;
    for (int it = 0; it < 200 && hi - lo > 1e-16; ++it) {
      const double mid = 0.5 * (lo + hi);
      const double fm = f(mid);
      if ((fm < 0) == (flo < 0)) {
        lo = mid;
        flo = fm;
      } else {
        hi = mid;
      }
    }
    const double r = 0.5 * (lo + hi);
    if (dot(raw(G, s, phi, r).T, raw(G, s, phi, r).u) > 0) roots.push_back(r);
  }
  return roots;
}

double wrap(double x) { return std::remainder(x, 2 * kPi); }

EscapementGeometry nominal() { return make_escapement(EscapementDesign{}); }

std::vector<double> entrance_phis() { return {136.0, 137.5, 139.0, 140.5, 142.0, 143.0, 144.0}; }
std::vector<double> exit_phis() { return {209.0, 210.5, 212.0, 213.5, 215.0}; }

}  // namespace

// Guards eq. (M5): the closed-form psi of the constraint equals the root of f(phi, psi) = 0 found
// by an independent scan + bisection on the raw cross product cross(u, T - P), on the branch
// T.u > 0; that branch has exactly one root. Also that psi is in the paper's ranges (entrance arm
// at ~41-48 deg for the entrance contact).
TEST_CASE("solve_constraint matches an independent numeric solve of f = 0", "[escapement][M5]") {
  const EscapementGeometry G = nominal();
  for (Surface s : {Surface::Entrance, Surface::Exit}) {
    for (double phid : (s == Surface::Entrance ? entrance_phis() : exit_phis())) {
      const double phi = phid * kDeg;
      const Constraint c = solve_constraint(G, s, phi);
      INFO(to_string(s) << " phi = " << phid << " deg");
      REQUIRE(c.valid);
      const std::vector<double> roots = raw_roots(G, s, phi);
      REQUIRE(roots.size() == 1);
      CHECK(std::abs(wrap(c.psi - roots[0])) < 1e-12);
      // f evaluated from raw geometry at the core's psi vanishes.
      CHECK(std::abs(raw(G, s, phi, c.psi).f) < 1e-15);
      CHECK(std::abs(c.contact.f) < 1e-15);
      if (s == Surface::Entrance) {
        CHECK(wrap(c.psi) / kDeg > 38.0);
        CHECK(wrap(c.psi) / kDeg < 50.0);
      }
    }
  }
}

// Guards eq. (M7) psi' = A/D and eq. (M8) psi'' against central finite differences of psi(phi)
// (Richardson-extrapolated so the difference error is far below the 1e-6 tolerance).
TEST_CASE("dpsi and ddpsi match finite differences of psi(phi)", "[escapement][M7][M8]") {
  const EscapementGeometry G = nominal();
  for (Surface s : {Surface::Entrance, Surface::Exit}) {
    for (double phid : (s == Surface::Entrance ? entrance_phis() : exit_phis())) {
      const double phi = phid * kDeg;
      const Constraint c = solve_constraint(G, s, phi);
      auto psi = [&](double p) { return solve_constraint(G, s, p).psi; };
      auto d1 = [&](double h) { return (psi(phi + h) - psi(phi - h)) / (2 * h); };
      auto d2 = [&](double h) { return (psi(phi + h) - 2 * psi(phi) + psi(phi - h)) / (h * h); };
      const double h = 2e-3;
      const double fd1 = (4 * d1(h / 2) - d1(h)) / 3;
      const double fd2 = (4 * d2(h / 2) - d2(h)) / 3;
      INFO(to_string(s) << " phi = " << phid << " deg: dpsi " << c.dpsi << " fd " << fd1 << ", ddpsi " << c.ddpsi
                        << " fd " << fd2);
      CHECK(std::abs(c.dpsi - fd1) <= 1e-6 * std::abs(fd1));
      // ddpsi can pass near zero: relative to max(|ddpsi|, |dpsi|) (same units, rad/rad^2 vs rad/rad).
      CHECK(std::abs(c.ddpsi - fd2) <= 1e-6 * std::max(std::abs(fd2), std::abs(fd1)));
    }
  }
}

// Guards eq. (M10), docs/model.md 2.7: the paper's A'1 = b cos(phi - psi - alpha) makes the face
// direction psi + alpha, and then psi' = A'1 / (a cos(psi + alpha) + A'1) follows from phi and psi
// alone, whatever fixes the face's offset. On the constraint it is the core's dpsi on both faces
// (the exit arm at psi - lambda). With Table 1's alpha_en it stays in 0.756-1.031 over the paper's
// entrance ranges (phi 132.8-146.8 deg, psi 41-48 deg), far from 0.5; alpha_ex = 30.29 deg in
// the same formula would give 0.37-0.68.
TEST_CASE("the lever ratio is the paper's A'1/D'1 and stays near 1 over the paper's entrance ranges",
          "[escapement][M10]") {
  const EscapementGeometry G = nominal();
  auto paper_ratio = [&](double phi, double arm, double alpha) {
    const double a1 = G.b * std::cos(phi - arm - alpha);
    return a1 / (G.a * std::cos(arm + alpha) + a1);
  };
  for (Surface s : {Surface::Entrance, Surface::Exit}) {
    for (double phid : (s == Surface::Entrance ? entrance_phis() : exit_phis())) {
      const Constraint c = solve_constraint(G, s, phid * kDeg);
      REQUIRE(c.valid);
      const double arm = c.psi + G.arm_offset(s);
      INFO(to_string(s) << " phi = " << phid << " deg: dpsi " << c.dpsi);
      CHECK(c.dpsi == Approx(paper_ratio(phid * kDeg, arm, G.alpha(s))).epsilon(1e-12));
    }
  }
  auto box = [&](double alpha) {
    double lo = 1e300, hi = -1e300;
    for (int i = 0; i <= 140; ++i) {
      for (int j = 0; j <= 70; ++j) {
        const double r = paper_ratio((132.8 + 0.1 * i) * kDeg, (41.0 + 0.1 * j) * kDeg, alpha);
        lo = std::min(lo, r);
        hi = std::max(hi, r);
      }
    }
    return std::pair<double, double>{lo, hi};
  };
  const auto en = box(G.alpha_en);
  CHECK(en.first == Approx(0.756).margin(5e-4));
  CHECK(en.second == Approx(1.031).margin(5e-4));
  const auto ex = box(G.alpha_ex);
  CHECK(ex.first == Approx(0.369).margin(5e-4));
  CHECK(ex.second == Approx(0.682).margin(5e-4));
}

// Guards eq. (M4) and (M6) and the moment-arm definitions of SurfaceContact: g is the signed
// distance of the tip's foot from the arm tip along the face (sigma * (T - P).u, sigma = +1 for the
// entrance, -1 for the exit), A = (T - O_S) x n (arm of the normal about the wheel pivot),
// D = (T - O_P) x n (about the pallet pivot), Cp = (T - O_P) x u and Bw = -(T - O_S) x u (arms of
// the tangential force on the pallet/wheel), and A = df/dphi, D = -df/dpsi by finite differences.
// Checked both on the constraint and off it (free motion, f != 0).
TEST_CASE("surface_contact g, A, D, Bw, Cp equal the raw vector geometry", "[escapement][M4][M6]") {
  const EscapementGeometry G = nominal();
  const V2 OS{G.a, 0.0}, OP{0.0, 0.0};
  for (Surface s : {Surface::Entrance, Surface::Exit}) {
    const double sigma = s == Surface::Entrance ? 1.0 : -1.0;
    for (double phid : (s == Surface::Entrance ? entrance_phis() : exit_phis())) {
      const double phi = phid * kDeg;
      const Constraint c = solve_constraint(G, s, phi);
      for (double dpsi_off : {0.0, 0.7 * kDeg, -1.3 * kDeg}) {
        const double psi = c.psi + dpsi_off;
        const SurfaceContact k = surface_contact(G, s, phi, psi);
        const Raw r = raw(G, s, phi, psi);
        INFO(to_string(s) << " phi = " << phid << " psi offset " << dpsi_off);
        const double L = G.b;  // length scale
        CHECK(std::abs(k.f - r.f) < 1e-15 * 1e3 * L);
        CHECK(std::abs(k.gap - EscapementGeometry::kappa(s) * r.f) < 1e-12 * L);
        CHECK(std::abs(k.g - sigma * r.s) < 1e-12 * L);
        CHECK(std::abs(k.A - cross(r.T - OS, r.n)) < 1e-12 * L);
        CHECK(std::abs(k.D - cross(r.T - OP, r.n)) < 1e-12 * L);
        CHECK(std::abs(k.Cp - cross(r.T - OP, r.u)) < 1e-12 * L);
        CHECK(std::abs(k.Bw + cross(r.T - OS, r.u)) < 1e-12 * L);
        const double h = 1e-6;
        const double dfdphi = (raw(G, s, phi + h, psi).f - raw(G, s, phi - h, psi).f) / (2 * h);
        const double dfdpsi = (raw(G, s, phi, psi + h).f - raw(G, s, phi, psi - h).f) / (2 * h);
        CHECK(std::abs(k.A - dfdphi) < 1e-7 * L);
        CHECK(std::abs(k.D + dfdpsi) < 1e-7 * L);
      }
      // On the constraint, the distance |T - P| equals |g| (the tip lies on the face line).
      const Raw r0 = raw(G, s, phi, c.psi);
      const V2 d = r0.T - r0.P;
      CHECK(std::abs(std::hypot(d.x, d.y) - std::abs(c.contact.g)) < 1e-12 * G.b);
      // The working point lies on the usable face in the paper's ranges (g > 0).
      CHECK(c.contact.g > 0);
    }
  }
}

// Guards eq. (M6) at the face end: where the tip circle (radius b about O_S) crosses the arm-tip
// circle (radius c about O_P), the constrained contact sits exactly at the arm tip, g = 0.  The
// paper's/notes' value is 35.9 deg either side of the axis (phi = 144.1 and 215.9 deg).
TEST_CASE("g vanishes at the tip-circle / arm-circle crossing", "[escapement][M6]") {
  const EscapementGeometry G = nominal();
  const double x = std::acos((G.a * G.a + G.b * G.b - G.c * G.c) / (2 * G.a * G.b));
  CHECK(x / kDeg == Approx(35.9).margin(0.05));
  const Constraint ce = solve_constraint(G, Surface::Entrance, kPi - x);
  const Constraint cx = solve_constraint(G, Surface::Exit, kPi + x);
  REQUIRE(ce.valid);
  REQUIRE(cx.valid);
  CHECK(std::abs(ce.contact.g) < 1e-12 * G.b);
  CHECK(std::abs(cx.contact.g) < 1e-12 * G.b);
  // With the printed 35.9 deg, g is small compared with the face (|g| < 1 % of 1.6 mm).
  CHECK(std::abs(solve_constraint(G, Surface::Entrance, (180 - 35.9) * kDeg).contact.g) < 0.016e-3);
  CHECK(std::abs(solve_constraint(G, Surface::Exit, (180 + 35.9) * kDeg).contact.g) < 0.016e-3);
  // g decreases towards the crossing on the entrance side (the tooth runs off the arm tip as phi
  // increases) and is positive inside the working range.
  CHECK(solve_constraint(G, Surface::Entrance, kPi - x - 2 * kDeg).contact.g > 0);
  CHECK(solve_constraint(G, Surface::Entrance, kPi - x + 1 * kDeg).contact.g < 0);
  CHECK(solve_constraint(G, Surface::Exit, kPi + x - 2 * kDeg).contact.g > 0);
  CHECK(solve_constraint(G, Surface::Exit, kPi + x + 1 * kDeg).contact.g < 0);
}

// NT (docs/model.md 2.5): the crossings 71.8 deg = 4.39 pitches apart give NT = 4 (model-notes
// section 3); a given value is kept; the half angle is the law-of-cosines one, recomputed here from
// raw vectors; a smaller wheel, whose tips meet the arm-tip circle over a shorter arc, has fewer
// teeth between the regions; circles that do not cross give 0.
TEST_CASE("tooth_pitches_between: NT from the geometry", "[escapement][NT]") {
  const EscapementGeometry G = nominal();
  const double x = tip_crossing_half_angle(G);
  const V2 T{G.a + G.b * std::cos(kPi - x), G.b * std::sin(kPi - x)};
  CHECK(std::sqrt(dot(T, T)) == Approx(G.c).epsilon(1e-12));  // the crossing lies on the arm-tip circle
  CHECK(2 * x / G.pitch == Approx(71.8 / (360.0 / 22)).margin(0.01));
  CHECK(tooth_pitches_between(G) == 4);
  CHECK(G.teeth_between == 4);  // the nominal design leaves NT to the geometry

  EscapementDesign given;
  given.teeth_between = 3;
  CHECK(make_escapement(given).teeth_between == 3);

  EscapementDesign small;
  small.b_mm = 3.2;
  const EscapementGeometry S = make_escapement(small);
  CHECK(tooth_pitches_between(S) == 3);
  CHECK(S.teeth_between == 3);

  EscapementGeometry far = G;
  far.c = G.a + G.b + 1e-3;  // the arm tips beyond the wheel's reach
  CHECK(tooth_pitches_between(far) == 0);
}

// Guards construct_pallet (docs/model.md 2.3, the Table 5 rules alpha_en = 90 - lambda/2,
// alpha_ex = lambda/2 - delta(L'), c cos(lambda/2) = k(L')) against paper Table 5 rows 1-4 and
// Table 1.  Tolerances: c printed to 0.01 mm (+-0.005); the angles printed to 0.001 deg but
// derived from lambda printed to 0.01 deg, so +-0.0055 deg covers the propagated rounding
// (row 4's alpha_en 42.250 vs rule 42.255 is exactly at 0.005, see the report).
TEST_CASE("construct_pallet reproduces Table 5 and Table 1", "[escapement][pallet]") {
  struct Row {
    double L, lambda, aen, aex, c;
  };
  const Row rows[4] = {{2.30, 92.93, 43.535, 29.465, 3.28},
                       {2.30, 93.40, 43.400, 29.700, 3.30},
                       {2.30, 94.57, 42.715, 30.285, 3.33},
                       {2.25, 95.49, 42.250, 30.430, 3.25}};
  int mismatches = 0;
  for (int i = 0; i < 4; ++i) {
    const Row& r = rows[i];
    const PalletConstruction p = construct_pallet(r.lambda, r.L);
    INFO("Table 5 row " << i + 1 << ": c " << p.c_mm << " alpha_en " << p.alpha_en_deg << " alpha_ex "
                        << p.alpha_ex_deg);
    CHECK(std::abs(p.c_mm - r.c) <= 0.005);
    CHECK(std::abs(p.alpha_ex_deg - r.aex) <= 0.0055);
    if (std::abs(p.alpha_en_deg - r.aen) > 0.0055) {
      ++mismatches;
      // The only tolerated mismatch is row 2's alpha_en, a typo for 90 - 93.40/2 = 43.30.
      CHECK(i == 1);
      CHECK(p.alpha_en_deg == Approx(43.30).margin(1e-9));
    }
  }
  CHECK(mismatches == 1);
  // Table 1 (lambda 94.574, L' = 2.30): c = 3.332, alpha_en 42.7131, alpha_ex 30.2869; lambda is
  // printed to 0.001 deg, so alpha_en carries +-0.00025 from it.
  const PalletConstruction t1 = construct_pallet(94.574, 2.30);
  CHECK(std::abs(t1.c_mm - 3.332) <= 0.0005);
  CHECK(std::abs(t1.alpha_en_deg - 42.7131) <= 0.0003);
  CHECK(std::abs(t1.alpha_ex_deg - 30.2869) <= 0.00005);
  // make_escapement uses the construction unless angles are given explicitly.
  EscapementDesign d;
  d.has_pallet_angles = false;
  const EscapementGeometry g = make_escapement(d);
  CHECK(g.c == Approx(t1.c_mm * 1e-3).epsilon(1e-14));
  CHECK(g.alpha_en == Approx(t1.alpha_en_deg * kDeg).epsilon(1e-14));
  d.has_pallet_angles = true;
  d.c_mm = 3.1;
  d.alpha_en_deg = 40.0;
  d.alpha_ex_deg = 31.0;
  const EscapementGeometry g2 = make_escapement(d);
  CHECK(g2.c == Approx(3.1e-3).epsilon(1e-14));
  CHECK(g2.alpha_en == Approx(40.0 * kDeg).epsilon(1e-14));
  CHECK(g2.alpha_ex == Approx(31.0 * kDeg).epsilon(1e-14));
}

// Guards (M9): a constructed pallet is the construction plus its deviations, in resolved_pallet and
// in the geometry make_escapement builds; zero deviations are the construction bit for bit, and a
// given pallet is taken as given.
TEST_CASE("resolved_pallet adds the deviations to the constructed pallet", "[escapement][pallet][M9]") {
  EscapementDesign d;
  d.lambda_deg = 95.2;
  d.L_prime_mm = 2.27;
  const PalletConstruction p = construct_pallet(d.lambda_deg, d.L_prime_mm);
  ResolvedPallet r = resolved_pallet(d);
  CHECK(r.constructed);
  CHECK(r.c_mm == p.c_mm);
  CHECK(r.alpha_en_deg == p.alpha_en_deg);
  CHECK(r.alpha_ex_deg == p.alpha_ex_deg);
  d.c_deviation_mm = 0.004;
  d.alpha_en_deviation_deg = -0.05;
  d.alpha_ex_deviation_deg = 0.08;
  r = resolved_pallet(d);
  CHECK(r.c_mm == Approx(p.c_mm + 0.004).epsilon(1e-15));
  CHECK(r.alpha_en_deg == Approx(p.alpha_en_deg - 0.05).epsilon(1e-15));
  CHECK(r.alpha_ex_deg == Approx(p.alpha_ex_deg + 0.08).epsilon(1e-15));
  const EscapementGeometry g = make_escapement(d);
  CHECK(g.c == Approx(r.c_mm * 1e-3).epsilon(1e-14));
  CHECK(g.alpha_en == Approx(r.alpha_en_deg * kDeg).epsilon(1e-14));
  CHECK(g.alpha_ex == Approx(r.alpha_ex_deg * kDeg).epsilon(1e-14));
  CHECK(g.lambda == Approx(95.2 * kDeg).epsilon(1e-14));
  // A sampled lambda rebuilds c and both angles under the same deviations.
  d.lambda_deg = 95.3;
  const PalletConstruction q = construct_pallet(95.3, 2.27);
  CHECK(resolved_pallet(d).c_mm == Approx(q.c_mm + 0.004).epsilon(1e-15));
  CHECK(resolved_pallet(d).alpha_en_deg == Approx(q.alpha_en_deg - 0.05).epsilon(1e-15));
  d.has_pallet_angles = true;
  d.c_mm = 3.1;
  d.alpha_en_deg = 40.0;
  d.alpha_ex_deg = 31.0;
  r = resolved_pallet(d);
  CHECK_FALSE(r.constructed);
  CHECK(r.c_mm == 3.1);
  CHECK(r.alpha_en_deg == 40.0);
  CHECK(r.alpha_ex_deg == 31.0);
}

// Guards penetration_guard = max(gap, -g, g - face_length): negative exactly when the tip is behind
// the face line (kappa * f < 0) and its foot lies within [0, face_length] of the arm tip, with every
// quantity recomputed from raw geometry.  Also the physical sign of kappa: turning the wheel forward
// (phi increasing) at a fixed pallet from a contact pushes the tooth into either face.
TEST_CASE("penetration_guard is negative only behind the working face", "[escapement][guard]") {
  const EscapementGeometry G = nominal();
  int inside = 0, outside = 0;
  for (Surface s : {Surface::Entrance, Surface::Exit}) {
    const double sigma = s == Surface::Entrance ? 1.0 : -1.0;
    const double kap = EscapementGeometry::kappa(s);
    const double lo = s == Surface::Entrance ? 120.0 : 195.0, hi = s == Surface::Entrance ? 160.0 : 235.0;
    for (double phid = lo; phid <= hi; phid += 0.5) {
      const double phi = phid * kDeg;
      for (double psid = 25.0; psid <= 65.0; psid += 0.25) {
        const double psi = psid * kDeg;
        const Raw r = raw(G, s, phi, psi);
        const double gap = kap * r.f, g = sigma * r.s;
        const bool behind = gap < 0 && g > 0 && g < G.face_length(s);
        int comp = -1;
        const double pg = penetration_guard(G, s, phi, psi, &comp);
        if (std::abs(gap) < 1e-12 || std::abs(g) < 1e-12 || std::abs(g - G.face_length(s)) < 1e-12) continue;
        INFO(to_string(s) << " phi " << phid << " psi " << psid << " gap " << gap << " g " << g << " guard " << pg);
        CHECK((pg < 0) == behind);
        CHECK(pg == Approx(std::max({gap, -g, g - G.face_length(s)})).margin(1e-15));
        CHECK(comp >= 0);
        behind ? ++inside : ++outside;
      }
    }
    // Physical sign: from the contact, a forward wheel step at fixed pallet penetrates the face.
    const double phi0 = (s == Surface::Entrance ? 139.0 : 212.0) * kDeg;
    const Constraint c = solve_constraint(G, s, phi0);
    CHECK(penetration_guard(G, s, phi0 + 0.2 * kDeg, c.psi) < 0);
    CHECK(penetration_guard(G, s, phi0 - 0.2 * kDeg, c.psi) > 0);
  }
  CHECK(inside > 50);
  CHECK(outside > 50);
}

// Guards solve_constraint_from (the guards' path, from the sine and cosine of the tip angle): the
// same contact and rates as solve_constraint, bit for bit when the sine and cosine are the same.
TEST_CASE("solve_constraint_from equals solve_constraint", "[escapement][M5]") {
  const EscapementGeometry G = nominal();
  for (Surface s : {Surface::Entrance, Surface::Exit}) {
    for (double phid = 120.0; phid <= 235.0; phid += 0.7) {
      const double phi = phid * kDeg;
      const Constraint a = solve_constraint(G, s, phi, false);
      // solve_constraint takes the sine and cosine of phi from sadfor::sincos (core/trig.h).
      const SinCos p = sincos(phi);
      const Constraint b = solve_constraint_from(G, s, p.s, p.c);
      INFO(to_string(s) << " phi " << phid);
      REQUIRE(a.valid == b.valid);
      if (!a.valid) continue;
      CHECK(a.dpsi == b.dpsi);
      CHECK(a.ddpsi == b.ddpsi);
      CHECK(a.contact.sin_theta == b.contact.sin_theta);
      CHECK(a.contact.cos_theta == b.contact.cos_theta);
      CHECK(a.contact.A == b.contact.A);
      CHECK(a.contact.D == b.contact.D);
      CHECK(a.contact.g == b.contact.g);
      CHECK(a.contact.Bw == b.contact.Bw);
      CHECK(a.contact.Cp == b.contact.Cp);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Arm end faces (docs/model.md 2.6). The references below are written from the working face's raw
// vectors only: the end face of an arm is the line through the arm tip P with direction u_e = -n
// (n the working face's normal), its normal n_e = u. The arm's solid lies behind the working face
// (gap = kappa_w f < 0) and beyond the arm tip along the face (g = sigma_w (T - P).u > 0), so the
// end face's outward normal (towards the free side) is -sigma_w u and the depth of a point behind
// the working face, measured along the end face from the arm tip, is (T - P).(-kappa_w n), with
// the working-face signs written out here: entrance sigma_w = +1, kappa_w = -1; exit -1, +1.

namespace {

struct RawEnd {
  V2 T, P, u, n;  ///< of the WORKING face of the arm
  V2 ue, ne;      ///< end face: direction -n, normal u
  double gap;     ///< (T - P).(-sigma_w u): > 0 on the free side of the end face
  double depth;   ///< (T - P).(-kappa_w n): position along the end face into the solid
  double fe;      ///< cross(ue, T - P): signed distance from the end line with the core's orientation
};

double sigma_w(Surface arm) { return arm == Surface::Entrance ? 1.0 : -1.0; }
double kappa_w(Surface arm) { return arm == Surface::Entrance ? -1.0 : 1.0; }

RawEnd raw_end(const EscapementGeometry& G, Surface arm, double phi, double psi) {
  const Raw w = raw(G, arm, phi, psi);
  RawEnd r;
  r.T = w.T;
  r.P = w.P;
  r.u = w.u;
  r.n = w.n;
  r.ue = {-w.n.x, -w.n.y};
  r.ne = w.u;
  const V2 d = w.T - w.P;
  r.gap = -sigma_w(arm) * dot(d, w.u);
  r.depth = -kappa_w(arm) * dot(d, w.n);
  r.fe = cross(r.ue, d);
  return r;
}

/// Raw gap of a tip against any of the four surfaces (for the trajectory test).
double raw_gap(const EscapementGeometry& G, Surface s, double phi, double psi) {
  if (is_end_face(s)) return raw_end(G, arm_of(s), phi, psi).gap;
  return kappa_w(s) * raw(G, s, phi, psi).f;
}

/// Independent solve of the tip on the end line: scan + bisection of (T - P).u over a full turn of
/// psi, on the branch where the tip lies ahead of the pallet pivot along the end face's direction.
std::vector<double> raw_end_roots(const EscapementGeometry& G, Surface arm, double phi) {
  std::vector<double> roots;
  const int n = 7200;
  auto f = [&](double psi) { return raw_end(G, arm, phi, psi).fe; };
  for (int i = 0; i < n; ++i) {
    double lo = -kPi + 2 * kPi * i / n, hi = -kPi + 2 * kPi * (i + 1) / n;
    double flo = f(lo), fhi = f(hi);
    if (flo * fhi > 0) continue;
    for (int it = 0; it < 200 && hi - lo > 1e-16; ++it) {
      const double mid = 0.5 * (lo + hi);
      const double fm = f(mid);
      if ((fm < 0) == (flo < 0)) {
        lo = mid;
        flo = fm;
      } else {
        hi = mid;
      }
    }
    const double r = 0.5 * (lo + hi);
    const RawEnd e = raw_end(G, arm, phi, r);
    if (dot(e.T, e.ue) > 0) roots.push_back(r);
  }
  return roots;
}

}  // namespace

// Guards the end-face surface lines (Surface::EntranceEnd/ExitEnd; sin_alpha, cos_alpha, kappa,
// sigma of an end face): at random (phi, psi) near both arms, the core's gap and g of an end face
// equal the raw outward distance (T - P).(-sigma_w u) and the raw depth (T - P).(-kappa_w n); the
// claimed identities gap_end = -g_arm and g_end = -gap_arm hold; the moment arms of the end face
// equal the raw cross products with its own direction u_e = -n and normal n_e = u (A = (T - O_S) x
// n_e, D = (T - O_P) x n_e, Cp = (T - O_P) x u_e, Bw = -(T - O_S) x u_e) and A = df/dphi,
// D = -df/dpsi by finite differences of the raw signed distance.
TEST_CASE("end faces: gap, g and moment arms equal the raw vector geometry", "[escapement][end_face][M4][M6]") {
  const EscapementGeometry G = nominal();
  const V2 OS{G.a, 0.0}, OP{0.0, 0.0};
  const double L = G.b;
  std::mt19937 rng(20261215);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  int n = 0;
  for (Surface arm : {Surface::Entrance, Surface::Exit}) {
    const Surface end = end_of(arm);
    REQUIRE(is_end_face(end));
    REQUIRE(arm_of(end) == arm);
    CHECK(std::isinf(G.face_length(end)));
    // alpha' = alpha - 90 deg: sin alpha' = -cos alpha, cos alpha' = sin alpha.
    const double al = arm == Surface::Entrance ? G.alpha_en : G.alpha_ex;
    CHECK(G.sin_alpha(end) == Approx(-std::cos(al)).epsilon(1e-15));
    CHECK(G.cos_alpha(end) == Approx(std::sin(al)).epsilon(1e-15));
    for (int trial = 0; trial < 400; ++trial) {
      const double phid = arm == Surface::Entrance ? 128.0 + 24.0 * U(rng) : 200.0 + 25.0 * U(rng);
      const double psid = 28.0 + 32.0 * U(rng);
      const double phi = phid * kDeg, psi = psid * kDeg;
      const RawEnd r = raw_end(G, arm, phi, psi);
      const SurfaceContact ke = surface_contact(G, end, phi, psi);
      const SurfaceContact kw = surface_contact(G, arm, phi, psi);
      INFO(to_string(end) << " phi " << phid << " psi " << psid << ": gap " << ke.gap << " raw " << r.gap << ", g "
                          << ke.g << " raw " << r.depth);
      CHECK(std::abs(ke.gap - r.gap) < 1e-12 * L);
      CHECK(std::abs(ke.g - r.depth) < 1e-12 * L);
      CHECK(std::abs(ke.gap + kw.g) < 1e-12 * L);
      CHECK(std::abs(ke.g + kw.gap) < 1e-12 * L);
      CHECK(std::abs(ke.f - r.fe) < 1e-12 * L);
      CHECK(std::abs(ke.A - cross(r.T - OS, r.ne)) < 1e-12 * L);
      CHECK(std::abs(ke.D - cross(r.T - OP, r.ne)) < 1e-12 * L);
      CHECK(std::abs(ke.Cp - cross(r.T - OP, r.ue)) < 1e-12 * L);
      CHECK(std::abs(ke.Bw + cross(r.T - OS, r.ue)) < 1e-12 * L);
      // The surface angle of the end face is the working face's minus 90 deg.
      CHECK(std::abs(ke.cos_theta - r.ue.x) < 1e-14);
      CHECK(std::abs(ke.sin_theta - r.ue.y) < 1e-14);
      const double h = 1e-6;
      const double dfdphi = (raw_end(G, arm, phi + h, psi).fe - raw_end(G, arm, phi - h, psi).fe) / (2 * h);
      const double dfdpsi = (raw_end(G, arm, phi, psi + h).fe - raw_end(G, arm, phi, psi - h).fe) / (2 * h);
      CHECK(std::abs(ke.A - dfdphi) < 1e-7 * L);
      CHECK(std::abs(ke.D + dfdpsi) < 1e-7 * L);
      ++n;
    }
  }
  CHECK(n == 800);
}

// Guards solve_constraint for end faces (eq. (M5), (M7), (M8) with alpha' = alpha - 90 deg): near
// each arm's corner the solved psi puts the tip on the end line (raw (T - P).u = 0), equals the
// single root of an independent scan + bisection on the branch T.u_e > 0, has D > 0 there (the
// branch the core selects), and psi' and psi'' match Richardson-extrapolated central differences.
// The tip circle crosses the arm-tip circle at phi = pi -+ x: there the end-face solution is the
// working-face solution (both put the tip at the arm tip).
TEST_CASE("end faces: solve_constraint puts the tip on the end line - rates match finite differences",
          "[escapement][end_face][M5][M7][M8]") {
  const EscapementGeometry G = nominal();
  const double x = tip_crossing_half_angle(G);
  for (Surface arm : {Surface::Entrance, Surface::Exit}) {
    const Surface end = end_of(arm);
    const double corner = arm == Surface::Entrance ? kPi - x : kPi + x;
    {
      const Constraint ce = solve_constraint(G, end, corner);
      const Constraint cw = solve_constraint(G, arm, corner);
      REQUIRE(ce.valid);
      REQUIRE(cw.valid);
      CHECK(std::abs(wrap(ce.psi - cw.psi)) < 1e-9);
    }
    int deep = 0;
    for (double dphid : {-3.0, -2.0, -1.0, -0.5, 0.5, 1.0, 2.0, 3.0}) {
      const double phi = corner + dphid * kDeg;
      const Constraint c = solve_constraint(G, end, phi);
      INFO(to_string(end) << " phi = corner + " << dphid << " deg");
      REQUIRE(c.valid);
      const RawEnd r = raw_end(G, arm, phi, c.psi);
      CHECK(std::abs(dot(r.T - r.P, r.u)) < 1e-15);  // the tip on the end line
      CHECK(std::abs(c.contact.f) < 1e-15);
      CHECK(std::abs(c.contact.gap) < 1e-15);
      CHECK(std::abs(c.contact.g - r.depth) < 1e-12 * G.b);
      CHECK(c.contact.D > 0);
      CHECK(dot(r.T, r.ue) > 0);
      if (r.depth > 0) ++deep;
      const std::vector<double> roots = raw_end_roots(G, arm, phi);
      REQUIRE(roots.size() == 1);
      CHECK(std::abs(wrap(c.psi - roots[0])) < 1e-12);
      auto psi = [&](double p) { return solve_constraint(G, end, p).psi; };
      auto d1 = [&](double h) { return (psi(phi + h) - psi(phi - h)) / (2 * h); };
      auto d2 = [&](double h) { return (psi(phi + h) - 2 * psi(phi) + psi(phi - h)) / (h * h); };
      const double h = 2e-3;
      const double fd1 = (4 * d1(h / 2) - d1(h)) / 3;
      const double fd2 = (4 * d2(h / 2) - d2(h)) / 3;
      INFO("dpsi " << c.dpsi << " fd " << fd1 << ", ddpsi " << c.ddpsi << " fd " << fd2);
      CHECK(std::abs(c.dpsi - c.contact.A / c.contact.D) <= 1e-14 * std::abs(c.dpsi));
      CHECK(std::abs(c.dpsi - fd1) <= 1e-6 * std::max(std::abs(fd1), 1e-3));
      CHECK(std::abs(c.ddpsi - fd2) <= 1e-6 * std::max(std::abs(fd2), std::abs(fd1)));
    }
    // On one side of the corner the tip on the end line is inside the arm's depth.
    CHECK(deep >= 3);
  }
}

// Guards gap_acceleration (docs/model.md (E6)) for working and end faces: along a constant-
// acceleration trajectory phi(t) = phi0 + phid t + phidd t^2/2, psi(t) likewise, the raw gap
// (working: kappa_w cross(u, T - P); end: (T - P).(-sigma_w u)) has first derivative
// kappa (A phid - D psid) and second derivative gap_acceleration at t = 0, by Richardson-
// extrapolated central differences. Random states near both arms, rates and accelerations of
// either sign (time in arbitrary units).
TEST_CASE("gap_acceleration is the second time derivative of the raw gap", "[escapement][end_face][E6]") {
  const EscapementGeometry G = nominal();
  std::mt19937 rng(77);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  int n = 0;
  for (Surface s : {Surface::Entrance, Surface::Exit, Surface::EntranceEnd, Surface::ExitEnd}) {
    for (int trial = 0; trial < 100; ++trial) {
      const double phi0 = (arm_of(s) == Surface::Entrance ? 140.0 + 8.0 * U(rng) : 212.0 + 8.0 * U(rng)) * kDeg;
      const double psi0 = (44.0 + 10.0 * U(rng)) * kDeg;
      const double phid = 2.0 * U(rng), psid = 3.0 * U(rng), phidd = 5.0 * U(rng), psidd = 5.0 * U(rng);
      auto gap_at = [&](double t) {
        return raw_gap(G, s, phi0 + phid * t + 0.5 * phidd * t * t, psi0 + psid * t + 0.5 * psidd * t * t);
      };
      auto d1 = [&](double h) { return (gap_at(h) - gap_at(-h)) / (2 * h); };
      auto d2 = [&](double h) { return (gap_at(h) - 2 * gap_at(0) + gap_at(-h)) / (h * h); };
      const double h = 2e-3;
      const double fd1 = (4 * d1(h / 2) - d1(h)) / 3;
      const double fd2 = (4 * d2(h / 2) - d2(h)) / 3;
      const SurfaceContact k = surface_contact(G, s, phi0, psi0);
      const double acc = gap_acceleration(G, s, k, phid, psid, phidd, psidd);
      const double rate = EscapementGeometry::kappa(s) * (k.A * phid - k.D * psid);
      const double scale = G.a * (std::abs(phidd) + std::abs(psidd) + phid * phid + psid * psid);
      INFO(to_string(s) << " phi " << phi0 / kDeg << " psi " << psi0 / kDeg << " rates " << phid << ", " << psid
                        << " accelerations " << phidd << ", " << psidd << ": gap'' " << acc << " fd " << fd2);
      CHECK(std::abs(rate - fd1) <= 1e-9 * G.a * (std::abs(phid) + std::abs(psid)));
      CHECK(std::abs(acc - fd2) <= 1e-7 * scale);
      ++n;
    }
  }
  CHECK(n == 400);
}
