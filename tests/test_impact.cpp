// Tests of core/impact.{h,cpp}: the tooth/pallet impact from the angular-momentum balance of the
// train (reduced to the wheel) and the pallet about their pivots, Newton restitution and Coulomb
// friction.  The frictionless case is compared with the paper's eq. (21)-(22) written out here.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <vector>

#include "core/dynamics.h"
#include "core/escapement.h"
#include "core/impact.h"
#include "core/parameters.h"
#include "tests/impact_support.h"

using namespace sadfor;

namespace {

const double kDeg = std::acos(-1.0) / 180.0;

ImpactInput make_input(Surface s, double phi_deg, double phidot, double psidot, double e, double mu1) {
  return sadfor_test::make_impact_input(s, phi_deg, phidot, psidot, e, mu1);
}

double vn(const ImpactInput& in, double phidot, double psidot) {
  return in.kappa * (in.A * phidot - in.D * psidot);
}

double ke(const ImpactInput& in, double phidot, double psidot) {
  return 0.5 * (in.J * phidot * phidot + in.Ip * psidot * psidot);
}

/// Approaching velocity pairs (rad/s) for a surface: vn_before < 0 is required.
std::vector<std::pair<double, double>> approaching(Surface s, double phi_deg) {
  std::vector<std::pair<double, double>> out;
  const ImpactInput probe = make_input(s, phi_deg, 0, 0, 0, 0);
  for (double pd : {-60.0, -5.0, 0.0, 20.0, 80.0, 150.0})
    for (double sd : {-120.0, -30.0, 0.0, 40.0, 100.0})
      if (vn(probe, pd, sd) < -1e-6) out.push_back({pd, sd});
  return out;
}

const double kEntrancePhis[] = {136.0, 139.0, 142.0};
const double kExitPhis[] = {210.0, 212.5, 215.0};

}  // namespace

// Guards eq. (I1)-(I2) with mu1 = 0: the velocity jumps come from one normal impulse L >= 0 acting
// with moment arm kappa*A on the wheel and -kappa*D on the pallet (J dphidot = kappa A L,
// Ip dpsidot = -kappa D L), Newton's law vn_after = -e vn_before, and the gap rate reported is
// kappa (A phidot - D psidot).
TEST_CASE("frictionless impact: momentum balance and Newton restitution", "[impact][I1][I2]") {
  int n = 0;
  for (Surface s : {Surface::Entrance, Surface::Exit}) {
    for (double phi : (s == Surface::Entrance ? kEntrancePhis : kExitPhis)) {
      for (auto [pd, sd] : approaching(s, phi)) {
        for (double e : {0.0, 0.3, 1.0}) {
          const ImpactInput in = make_input(s, phi, pd, sd, e, 0.0);
          const ImpactOutput o = resolve_impact(in);
          INFO(to_string(s) << " phi " << phi << " phidot " << pd << " psidot " << sd << " e " << e);
          const double L = o.impulse_n;
          CHECK(L >= 0);
          CHECK(o.impulse_t == 0.0);
          const double v0 = vn(in, pd, sd);
          CHECK(o.vn_before == Approx(v0).epsilon(1e-14));
          const double scaleJ = in.J * (std::abs(pd) + std::abs(o.phidot)) + 1e-300;
          const double scaleP = in.Ip * (std::abs(sd) + std::abs(o.psidot)) + 1e-300;
          CHECK(std::abs(in.J * (o.phidot - pd) - in.kappa * in.A * L) <= 1e-13 * scaleJ);
          CHECK(std::abs(in.Ip * (o.psidot - sd) + in.kappa * in.D * L) <= 1e-13 * scaleP);
          const double v1 = vn(in, o.phidot, o.psidot);
          CHECK(std::abs(v1 + e * v0) <= 1e-12 * std::abs(v0));
          CHECK(o.vn_after == Approx(v1).margin(1e-14 * std::abs(v0)));
          ++n;
        }
      }
    }
  }
  CHECK(n > 50);
}

// Guards the reduction to the paper's plastic impact (e = 0), eq. (21)-(22) written out:
//   phidot_f = (Ip A psidot_i + J D phidot_i) / (Ip A^2 / D + J D),  psidot_f = phidot_f A / D.
// With the core's sign convention (A, D as in SurfaceContact, kappa only flips the gap sign) the
// formulas hold unchanged on both surfaces: eliminating L from the momentum balance gives
// J D dphidot + Ip A dpsidot = 0 and e = 0 gives A phidot_f = D psidot_f.
TEST_CASE("plastic impact reduces to the paper's eq. (21)-(22)", "[impact][I2][paper]") {
  for (Surface s : {Surface::Entrance, Surface::Exit}) {
    for (double phi : (s == Surface::Entrance ? kEntrancePhis : kExitPhis)) {
      for (auto [pd, sd] : approaching(s, phi)) {
        const ImpactInput in = make_input(s, phi, pd, sd, 0.0, 0.0);
        const ImpactOutput o = resolve_impact(in);
        const double A = in.A, D = in.D, J = in.J, Ip = in.Ip;
        const double phidot_f = (Ip * A * sd + J * D * pd) / (Ip * A * A / D + J * D);
        const double psidot_f = phidot_f * A / D;
        INFO(to_string(s) << " phi " << phi << " phidot " << pd << " psidot " << sd);
        const double scale = std::abs(pd) + std::abs(sd);
        CHECK(std::abs(o.phidot - phidot_f) <= 1e-13 * scale);
        CHECK(std::abs(o.psidot - psidot_f) <= 1e-13 * scale);
      }
    }
  }
}

// Guards the energy bookkeeping of eq. (I1)-(I3) with mu1 = 0: the loss equals the analytic
// (1 - e^2)/2 * vn^2 / a_nn with a_nn = A^2/J + D^2/Ip, recomputed here; the reported energy_lost
// is KE before minus KE after; e = 1 loses nothing (1e-15 relative).
TEST_CASE("frictionless impact energy loss is (1 - e^2)/2 vn^2 / a_nn", "[impact][I3][energy]") {
  for (Surface s : {Surface::Entrance, Surface::Exit}) {
    for (double phi : (s == Surface::Entrance ? kEntrancePhis : kExitPhis)) {
      for (auto [pd, sd] : approaching(s, phi)) {
        for (double e : {0.0, 0.3, 1.0}) {
          const ImpactInput in = make_input(s, phi, pd, sd, e, 0.0);
          const ImpactOutput o = resolve_impact(in);
          const double v0 = vn(in, pd, sd);
          const double a_nn = in.A * in.A / in.J + in.D * in.D / in.Ip;
          const double expected = 0.5 * (1 - e * e) * v0 * v0 / a_nn;
          const double E0 = ke(in, pd, sd);
          INFO(to_string(s) << " phi " << phi << " phidot " << pd << " psidot " << sd << " e " << e << " lost "
                            << o.energy_lost << " expected " << expected);
          CHECK(o.energy_lost == Approx(E0 - ke(in, o.phidot, o.psidot)).margin(1e-15 * E0));
          CHECK(std::abs(o.energy_lost - expected) <= 1e-12 * E0);
          if (e == 1.0) CHECK(std::abs(o.energy_lost) <= 1e-15 * E0 * 4);
        }
      }
    }
  }
}

namespace {

struct FrictionSample {
  ImpactInput in;
  double v0, E0;
};

/// Random approaching states near the working ranges, with restitution from es and friction from mus.
std::vector<FrictionSample> friction_samples(std::vector<double> es, std::vector<double> mus, int trials) {
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  std::vector<FrictionSample> out;
  for (int trial = 0; trial < trials; ++trial) {
    const Surface s = trial % 2 ? Surface::Exit : Surface::Entrance;
    const double phi = s == Surface::Entrance ? 138.0 + 5.0 * U(rng) : 212.0 + 3.0 * U(rng);
    const double pd = 150.0 * U(rng), sd = 150.0 * U(rng);
    const double e = es[(trial / 2) % es.size()];
    const double mu1 = mus[(trial / (2 * es.size())) % mus.size()];
    const ImpactInput in = make_input(s, phi, pd, sd, e, mu1);
    const double v0 = vn(in, pd, sd);
    if (!(v0 < -1e-3)) continue;
    out.push_back({in, v0, ke(in, pd, sd)});
  }
  return out;
}

}  // namespace

// Guards eq. (I4)-(I5) with friction: for random approaching states, restitution in {0, 0.3, 1}
// and mu1 in {0.05, 0.1, 0.3, 0.7}, the impulse lies in the Coulomb cone (|L_t| <= mu1 L_n,
// L_n >= 0), the velocity jumps satisfy the momentum balance with both impulses
// (J dphidot = kappa A L + Bw Lt, Ip dpsidot = -kappa D L + Cp Lt, eq. (I1)), Newton's law holds on
// the normal (eq. (I2)), sticking ends with zero sliding, and a sliding end has the friction
// opposing the final sliding.
TEST_CASE("impact with friction: Coulomb cone, momentum balance, restitution", "[impact][I4][I5]") {
  int n = 0, sticks = 0, slides = 0;
  for (const FrictionSample& fs : friction_samples({0.0, 0.3, 1.0}, {0.05, 0.1, 0.3, 0.7}, 6000)) {
    const ImpactInput& in = fs.in;
    const ImpactOutput o = resolve_impact(in);
    ++n;
    o.sticking ? ++sticks : ++slides;
    INFO("kappa " << in.kappa << " phidot " << in.phidot << " psidot " << in.psidot << " e " << in.e << " mu1 "
                  << in.mu1 << " Ln " << o.impulse_n << " Lt " << o.impulse_t << " vs " << o.vs_before << " -> "
                  << o.vs_after);
    CHECK(o.impulse_n >= 0);
    CHECK(std::abs(o.impulse_t) <= in.mu1 * o.impulse_n * (1 + 1e-12));
    const double scaleJ = in.J * (std::abs(in.phidot) + std::abs(o.phidot));
    const double scaleP = in.Ip * (std::abs(in.psidot) + std::abs(o.psidot));
    CHECK(std::abs(in.J * (o.phidot - in.phidot) - (in.kappa * in.A * o.impulse_n + in.Bw * o.impulse_t)) <=
          1e-12 * scaleJ);
    CHECK(std::abs(in.Ip * (o.psidot - in.psidot) - (-in.kappa * in.D * o.impulse_n + in.Cp * o.impulse_t)) <=
          1e-12 * scaleP);
    CHECK(std::abs(vn(in, o.phidot, o.psidot) + in.e * fs.v0) <= 1e-10 * std::abs(fs.v0));
    // vs: tip relative to the pallet along u (recomputed from the raw arms).
    CHECK(o.vs_before == Approx(-(in.Bw * in.phidot + in.Cp * in.psidot)).epsilon(1e-13));
    if (o.sticking) {
      CHECK(std::abs(o.vs_after) <= 1e-9 * (std::abs(o.vs_before) + std::abs(fs.v0)));
    } else if (o.vs_after * o.vs_before > 0) {
      CHECK(o.vs_after * o.impulse_t >= 0);  // one sliding phase: friction drags the pallet along
    } else {
      // Two phases (eq. (I5b)): the net tangential impulse lies strictly inside the cone.
      CHECK(std::abs(o.impulse_t) < in.mu1 * o.impulse_n);
    }
  }
  CHECK(n > 1000);
  CHECK(sticks > 0);
  CHECK(slides > 0);
}

// Guards Coulomb's law at the start of the impact (eq. (I4)-(I5)).  A tangential impulse on the
// boundary of the cone (|L_t| = mu1 L_n) means the contact slid in ONE direction during the whole
// impact; friction then acts on the pallet along u with the sign of the initial sliding vs_before
// (the tip drags the pallet).  A correct treatment of sliding reversal (slide in the initial
// direction until vs = 0, then stick or slide back, Routh's method) yields |L_t| < mu1 L_n in
// those cases, so this holds for any correct model.  (Before the two-phase impulse of
// eq. (I5b) the reversed direction was applied to the whole impulse and this failed.)
TEST_CASE("full-cone friction impulse opposes the initial sliding", "[impact][I4][I5][bug]") {
  int n = 0, wrong = 0;
  for (const FrictionSample& fs : friction_samples({0.0, 0.3, 1.0}, {0.05, 0.1, 0.3}, 6000)) {
    const ImpactOutput o = resolve_impact(fs.in);
    if (o.sticking || std::abs(o.impulse_t) < fs.in.mu1 * o.impulse_n * (1 - 1e-12)) continue;
    ++n;
    if (o.impulse_t * o.vs_before < 0) ++wrong;
  }
  INFO(wrong << " of " << n << " full-cone sliding impacts have friction aiding the initial sliding");
  CHECK(n > 100);
  CHECK(wrong == 0);
}

// Guards dissipation of the impact with friction up to e = 0.7, the largest restitution the input
// checks accept with friction (io/plausibility, docs/model.md 15): the kinetic energy after the
// impact never exceeds the energy before, over mu1 up to the end of its range.
TEST_CASE("impact with friction does not create energy (e <= 0.7)", "[impact][I4][energy]") {
  for (const FrictionSample& fs : friction_samples({0.0, 0.3, 0.5, 0.7}, {0.05, 0.1, 0.3, 0.7, 0.999}, 40000)) {
    const ImpactOutput o = resolve_impact(fs.in);
    INFO("kappa " << fs.in.kappa << " phidot " << fs.in.phidot << " psidot " << fs.in.psidot << " e " << fs.in.e
                  << " mu1 " << fs.in.mu1 << " lost " << o.energy_lost << " of " << fs.E0);
    CHECK(o.energy_lost >= -1e-14 * fs.E0);
    CHECK(o.energy_lost == Approx(fs.E0 - ke(fs.in, o.phidot, o.psidot)).margin(1e-14 * fs.E0));
  }
}

// Why that limit exists: with friction, Newton's kinematic restitution on the normal can create
// energy (Kane's paradox; here mostly sticking impacts, where the tangential stop feeds the normal
// rebound through the coupled inverse mass). Measured on these samples: none up to e = 0.75, 6.7 %
// at e = 0.78 (mu1 >= 0.5), 53 % at e = 1 (mu1 = 0.3). If this fails, the impact law changed and
// the input limit may be revisited.
TEST_CASE("impact with friction: Newton restitution near e = 1 can create energy", "[impact][I4][energy]") {
  double worst = 0;
  for (const FrictionSample& fs : friction_samples({1.0}, {0.3}, 6000)) {
    const ImpactOutput o = resolve_impact(fs.in);
    worst = std::max(worst, -o.energy_lost / fs.E0);
  }
  INFO("worst relative energy gain " << worst);
  CHECK(worst > 0.1);
}

// Guards eq. (P1), the paper's law (eq. (16)-(17) restored): the paper's eq. (17) written out,
// D psidot_f - A phidot_f = e (D psidot_i - A phidot_i) (gap rate after = +e times before), the
// angular momentum balance with one normal impulse (J dphidot = kappa A L, Ip dpsidot = -kappa D L),
// the reduction to the plastic impact at e = 0, and no interaction at all at e = 1.
TEST_CASE("the paper's impact law: eq. (17), momentum balance, plastic limit", "[impact][P1]") {
  int n = 0;
  for (Surface s : {Surface::Entrance, Surface::Exit})
    for (double phi : s == Surface::Entrance ? kEntrancePhis : kExitPhis)
      for (auto [pd, sd] : approaching(s, phi))
        for (double e : {0.0, 0.3, 0.7, 1.0}) {
          const ImpactInput in = make_input(s, phi, pd, sd, e, 0.0);
          const ImpactOutput p = resolve_impact_paper(in);
          INFO("surface " << to_string(s) << " phi " << phi << " rates " << pd << ", " << sd << " e " << e);
          const double scale = std::abs(in.D * sd) + std::abs(in.A * pd);
          // eq. (17) as printed, in the paper's symbols A' = A, D' = D.
          CHECK(in.D * p.psidot - in.A * p.phidot == Approx(e * (in.D * sd - in.A * pd)).margin(1e-12 * scale));
          CHECK(p.vn_after == Approx(e * p.vn_before).margin(1e-12 * scale));
          // One normal impulse L about both pivots.
          const double L = p.impulse_n;
          CHECK(in.J * (p.phidot - pd) == Approx(in.kappa * in.A * L).margin(1e-15));
          CHECK(in.Ip * (p.psidot - sd) == Approx(-in.kappa * in.D * L).margin(1e-15));
          const ImpactInput in0 = make_input(s, phi, pd, sd, 0.0, 0.0);
          const ImpactOutput plastic = resolve_impact(in0);
          CHECK(L == Approx((1.0 - e) * plastic.impulse_n).margin(1e-18));
          if (e == 0.0) {
            CHECK(p.phidot == Approx(plastic.phidot).margin(1e-12));
            CHECK(p.psidot == Approx(plastic.psidot).margin(1e-12));
          }
          if (e == 1.0) {
            CHECK(p.phidot == pd);
            CHECK(p.psidot == sd);
            CHECK(p.energy_lost == Approx(0.0).margin(1e-20));
          }
          CHECK(p.energy_lost == Approx(ke(in, pd, sd) - ke(in, p.phidot, p.psidot)).margin(1e-18));
          ++n;
        }
  CHECK(n > 40);
}

// eq. (16) restored: the paper's wheel rate with I_3 read as the reduced train inertia (I_STOR, as
// in eq. (21)), phidot_f = [phidot_i (J D^2 + e Ip A^2) + (1 - e) Ip A D psidot_i] / (Ip A^2 + J D^2),
// with friction the same interpolation of the plastic impact.
TEST_CASE("the paper's impact law: eq. (16) with its powers restored - friction interpolated", "[impact][P1]") {
  for (Surface s : {Surface::Entrance, Surface::Exit})
    for (double phi : s == Surface::Entrance ? kEntrancePhis : kExitPhis)
      for (auto [pd, sd] : approaching(s, phi)) {
        const double e = 0.3;
        const ImpactInput in = make_input(s, phi, pd, sd, e, 0.0);
        const ImpactOutput p = resolve_impact_paper(in);
        const double A = in.A, D = in.D, J = in.J, Ip = in.Ip;
        const double eq16 = (pd * (J * D * D + e * Ip * A * A) + (1 - e) * Ip * A * D * sd) / (Ip * A * A + J * D * D);
        INFO("surface " << to_string(s) << " phi " << phi << " rates " << pd << ", " << sd);
        CHECK(p.phidot == Approx(eq16).epsilon(1e-12).margin(1e-12));
        const ImpactInput inf = make_input(s, phi, pd, sd, e, 0.1);
        const ImpactOutput pf = resolve_impact_paper(inf);
        ImpactInput inf0 = inf;
        inf0.e = 0;
        const ImpactOutput plf = resolve_impact(inf0);
        CHECK(pf.phidot == Approx(0.7 * plf.phidot + 0.3 * pd).epsilon(1e-12).margin(1e-12));
        CHECK(pf.psidot == Approx(0.7 * plf.psidot + 0.3 * sd).epsilon(1e-12).margin(1e-12));
        CHECK(pf.impulse_t == Approx(0.7 * plf.impulse_t).margin(1e-18));
      }
}

// A corner impact: a tooth tip strikes the END face of an arm (Surface::EntranceEnd, and ExitEnd
// the same way; docs/model.md 2.6). The pose is nominal, the tip on the end line 1 deg of wheel
// angle past the tip-circle / arm-tip-circle crossing (pi - x at the entrance, pi + x at the exit),
// where it lies ~0.11 mm (entrance) / ~0.14 mm (exit) behind the working face, inside the arm's
// depth. Every reference is written from raw vectors of the WORKING face at the tip (T the tip, P
// the arm tip, u the face direction, n = (-u_y, u_x)): the end face's outward normal is -sigma_w u
// (sigma_w = +1 at the entrance: the solid lies along +u from the arm tip; -1 at the exit), its
// direction (along which the core's tangential impulse acts on the pallet) is u_e = -n.
// Guards resolve_impact fed from surface_contact(EntranceEnd / ExitEnd): the wheel's angular momentum change
// J dphidot is the moment about O_S of the impulse on the tip, Ln (-sigma_w u) - Lt u_e, the
// pallet's Ip dpsidot the moment about O_P of its reaction; Newton's law on the raw normal rate of
// the tip relative to the pallet's material point at T (vn_after = -e vn_before); the raw sliding
// rate along u_e is the reported vs; with mu1 = 0.2 the impulse lies in the Coulomb cone; with
// mu1 = 0 the loss is (1 - e^2)/2 vn^2 / a_nn, a_nn from the raw moment arms.
TEST_CASE("corner impact on an arm's end face: raw momentum balance and restitution",
          "[impact][end_face][I1][I2][I3]") {
  struct V2 {
    double x, y;
  };
  auto sub = [](V2 a, V2 b) { return V2{a.x - b.x, a.y - b.y}; };
  auto dot = [](V2 a, V2 b) { return a.x * b.x + a.y * b.y; };
  auto cross = [](V2 a, V2 b) { return a.x * b.y - a.y * b.x; };
  auto zcross = [](double w, V2 r) { return V2{-w * r.y, w * r.x}; };  // velocity w z x r

  const Model m = make_model(SimulationInput{});  // J_train and Ip of the nominal model
  const EscapementGeometry G = make_escapement(EscapementDesign{});
  const double x = tip_crossing_half_angle(G);
  for (Surface end : {Surface::EntranceEnd, Surface::ExitEnd}) {
    const bool entrance = end == Surface::EntranceEnd;
    const double phi = std::acos(-1.0) + (entrance ? -x : x) + 1.0 * kDeg;
    const Constraint c = solve_constraint(G, end, phi);
    REQUIRE(c.valid);
    const double psi = c.psi;

    // Raw geometry of the arm's working face at (phi, psi).
    const double arm = entrance ? psi : psi - G.lambda, alpha = entrance ? G.alpha_en : G.alpha_ex;
    const V2 OS{G.a, 0.0}, OP{0.0, 0.0};
    const V2 T{G.a + G.b * std::cos(phi), G.b * std::sin(phi)};
    const V2 P{G.c * std::cos(arm), G.c * std::sin(arm)};
    const V2 u{std::cos(arm + alpha), std::sin(arm + alpha)};
    const V2 n{-u.y, u.x};
    const double sigma_w = entrance ? 1.0 : -1.0, kappa_w = entrance ? -1.0 : 1.0;
    const V2 n_out{-sigma_w * u.x, -sigma_w * u.y};
    const V2 u_e{-n.x, -n.y};
    const V2 d = sub(T, P);
    // The tip is on the end line, inside the arm's depth (behind the working face, within 0.5 mm).
    REQUIRE(std::abs(dot(d, n_out)) < 1e-15);
    const double depth = -kappa_w * dot(d, n);
    INFO(to_string(end) << " pose: phi " << phi / kDeg << " deg, psi " << psi / kDeg << " deg, depth " << depth * 1e3
                        << " mm");
    REQUIRE(depth > 0.05e-3);
    REQUIRE(depth < 0.5e-3);

    const SurfaceContact k = surface_contact(G, end, phi, psi);
    const double arm_S = cross(sub(T, OS), n_out), arm_P = cross(sub(T, OP), n_out);
    const double a_nn = arm_S * arm_S / m.J_train + arm_P * arm_P / m.mass.Ip;
    int n_cases = 0, n_slide = 0;
    for (double pd : {-80.0, -10.0, 0.0, 30.0, 120.0}) {
      for (double sd : {-200.0, -60.0, -5.0, 0.0, 40.0}) {
        auto rel = [&](double phidot, double psidot) {
          const V2 vt = zcross(phidot, sub(T, OS)), vp = zcross(psidot, sub(T, OP));
          return sub(vt, vp);
        };
        const double vn0 = dot(rel(pd, sd), n_out);
        if (!(vn0 < -1e-6)) continue;  // not closing the end-face gap
        for (double mu1 : {0.0, 0.2}) {
          for (double e : {0.0, 0.3, 1.0}) {
            ImpactInput in;
            in.J = m.J_train;
            in.Ip = m.mass.Ip;
            in.A = k.A;
            in.D = k.D;
            in.Bw = k.Bw;
            in.Cp = k.Cp;
            in.kappa = EscapementGeometry::kappa(end);
            in.phidot = pd;
            in.psidot = sd;
            in.e = e;
            in.mu1 = mu1;
            const ImpactOutput o = resolve_impact(in);
            INFO("phidot " << pd << " psidot " << sd << " mu1 " << mu1 << " e " << e << ": Ln " << o.impulse_n << " Lt "
                           << o.impulse_t << " vn " << o.vn_before << " -> " << o.vn_after);
            CHECK(o.vn_before == Approx(vn0).epsilon(1e-12));
            CHECK(o.vs_before == Approx(dot(rel(pd, sd), u_e)).epsilon(1e-12).margin(1e-12 * std::abs(vn0)));
            CHECK(o.impulse_n >= 0);
            CHECK(std::abs(o.impulse_t) <= mu1 * o.impulse_n * (1 + 1e-12));
            // Impulse on the tip (the wheel) and its reaction on the pallet, both at T.
            const V2 Pw{o.impulse_n * n_out.x - o.impulse_t * u_e.x, o.impulse_n * n_out.y - o.impulse_t * u_e.y};
            const double scaleJ = m.J_train * (std::abs(pd) + std::abs(o.phidot));
            const double scaleP = m.mass.Ip * (std::abs(sd) + std::abs(o.psidot));
            CHECK(std::abs(m.J_train * (o.phidot - pd) - cross(sub(T, OS), Pw)) <= 1e-12 * scaleJ);
            CHECK(std::abs(m.mass.Ip * (o.psidot - sd) - cross(sub(T, OP), V2{-Pw.x, -Pw.y})) <= 1e-12 * scaleP);
            // Newton's law on the raw end-face normal rate.
            const double vn1 = dot(rel(o.phidot, o.psidot), n_out);
            CHECK(std::abs(vn1 + e * vn0) <= 1e-10 * std::abs(vn0));
            CHECK(o.vn_after == Approx(vn1).margin(1e-12 * std::abs(vn0)));
            const double E0 = ke(in, pd, sd), E1 = ke(in, o.phidot, o.psidot);
            CHECK(o.energy_lost == Approx(E0 - E1).margin(1e-14 * E0));
            if (mu1 == 0.0) {
              CHECK(o.impulse_t == 0.0);
              CHECK(std::abs(o.energy_lost - 0.5 * (1 - e * e) * vn0 * vn0 / a_nn) <= 1e-12 * E0);
            } else if (!o.sticking) {
              ++n_slide;
            }
            ++n_cases;
          }
        }
      }
    }
    CHECK(n_cases >= 30);
    CHECK(n_slide > 0);
  }
}
