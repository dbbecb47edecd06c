// Tests of resolve_impact_energetic (core/impact.{h,cpp}): Stronge's energetic restitution with
// Coulomb friction and slip-stick-reversal during the impulse, docs/model.md (I7)-(I10), and a whole
// run under model.impact_law = "energetic".
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "core/dynamics.h"
#include "core/escapement.h"
#include "core/hybrid/impact_transition.h"
#include "core/impact.h"
#include "core/parameters.h"
#include "core/simulator.h"
#include "tests/impact_support.h"

using namespace sadfor;

namespace {

ImpactInput make_input(Surface s, double phi_deg, double phidot, double psidot, double e, double mu1) {
  return sadfor_test::make_impact_input(s, phi_deg, phidot, psidot, e, mu1);
}

double vn(const ImpactInput& in, double phidot, double psidot) { return in.kappa * (in.A * phidot - in.D * psidot); }

double ke(const ImpactInput& in, double phidot, double psidot) {
  return 0.5 * (in.J * phidot * phidot + in.Ip * psidot * psidot);
}

/// (I7): the entries of W in (n, t) coordinates, p_t = -Lambda_t.
struct W2 {
  double nn, nt, tt;
};
W2 inverse_mass(const ImpactInput& in) {
  return {in.A * in.A / in.J + in.D * in.D / in.Ip, -in.kappa * (in.A * in.Bw / in.J - in.D * in.Cp / in.Ip),
          in.Bw * in.Bw / in.J + in.Cp * in.Cp / in.Ip};
}

/// Random approaching states of the nominal geometry on both working faces (tip angles and rates as
/// in tests/test_impact.cpp's friction samples), `per_cell` of them for every (e, mu1) pair.
std::vector<ImpactInput> samples(const std::vector<double>& es, const std::vector<double>& mus, int per_cell) {
  std::mt19937 rng(20240521);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  std::vector<ImpactInput> out;
  for (double e : es)
    for (double mu1 : mus)
      for (int n = 0; n < per_cell;) {
        const Surface s = n % 2 ? Surface::Exit : Surface::Entrance;
        const double phi = s == Surface::Entrance ? 138.0 + 5.0 * U(rng) : 212.0 + 3.0 * U(rng);
        const double pd = 150.0 * U(rng), sd = 150.0 * U(rng);
        const ImpactInput in = make_input(s, phi, pd, sd, e, mu1);
        if (!(vn(in, pd, sd) < -1e-3)) continue;
        out.push_back(in);
        ++n;
      }
  return out;
}

std::vector<double> grid(double lo, double hi, int n) {
  std::vector<double> v;
  for (int i = 0; i <= n; ++i) v.push_back(lo + (hi - lo) * i / n);
  return v;
}

}  // namespace

// Guards the point of the law, (I10): over e_r in [0, 1] and mu1 in [0, 0.5] (11 x 11 values, 1500
// random approaching states each, 181500 impacts) no impact gains energy: the worst gain is <= 1e-12
// J (measured: the worst is a loss, printed below), while the Newton law gains up to 53 % of the
// kinetic energy on such states (test_impact). Each impact also satisfies the momentum balance (I1),
// lies in the Coulomb cone, separates (vn_after >= 0), and its energy_lost is KE before minus after.
// No state of the scan is self-locking (mu1 |W_tn| < W_nn, (I8)); the largest ratio is printed.
TEST_CASE("energetic impact: no energy gain over e_r in [0, 1], mu1 in [0, 0.5]", "[impact][energetic][I10][energy]") {
  double worst_gain = -1e300, worst_rel = -1e300, worst_lock = 0;
  int n = 0, sticks = 0, reversals = 0;
  for (const ImpactInput& in : samples(grid(0, 1, 10), grid(0, 0.5, 10), 1500)) {
    const ImpactOutput o = resolve_impact_energetic(in);
    const double E0 = ke(in, in.phidot, in.psidot);
    const W2 W = inverse_mass(in);
    worst_lock = std::max(worst_lock, in.mu1 * std::abs(W.nt) / W.nn);
    INFO("kappa " << in.kappa << " phidot " << in.phidot << " psidot " << in.psidot << " e " << in.e << " mu1 "
                  << in.mu1 << " lost " << o.energy_lost << " of " << E0);
    worst_gain = std::max(worst_gain, -o.energy_lost);
    worst_rel = std::max(worst_rel, -o.energy_lost / E0);
    CHECK(o.energy_lost >= -1e-12);
    CHECK(o.energy_lost == Approx(E0 - ke(in, o.phidot, o.psidot)).margin(1e-14 * E0));
    CHECK(o.impulse_n > 0);
    CHECK(std::abs(o.impulse_t) <= in.mu1 * o.impulse_n * (1 + 1e-12));
    const double scaleJ = in.J * (std::abs(in.phidot) + std::abs(o.phidot));
    const double scaleP = in.Ip * (std::abs(in.psidot) + std::abs(o.psidot));
    CHECK(std::abs(in.J * (o.phidot - in.phidot) - (in.kappa * in.A * o.impulse_n + in.Bw * o.impulse_t)) <=
          1e-12 * scaleJ);
    CHECK(std::abs(in.Ip * (o.psidot - in.psidot) - (-in.kappa * in.D * o.impulse_n + in.Cp * o.impulse_t)) <=
          1e-12 * scaleP);
    CHECK(o.vn_after >= -1e-12 * std::abs(o.vn_before));
    if (o.sticking) ++sticks;
    if (o.vs_after * o.vs_before < 0) ++reversals;
    ++n;
  }
  WARN("energetic law: worst energy gain per impact " << worst_gain << " J (relative " << worst_rel << ") over " << n
                                                      << " impacts, " << sticks << " sticking, " << reversals
                                                      << " reversed; largest mu1 |W_tn| / W_nn " << worst_lock);
  CHECK(n == 11 * 11 * 1500);
  CHECK(worst_gain <= 1e-12);
  CHECK(sticks > 100);
  CHECK(reversals > 100);
  CHECK(worst_lock < 1);
}

// Guards the frictionless reduction (I10) with W_tn dp_t = 0: the normal rate is linear in p_n with
// slope W_nn, compression ends at p_c = -vn^-/W_nn with W_c = -vn^-^2/(2 W_nn), restitution adds
// e |vn^-| / W_nn, so the impulse is Newton's (1 + e)|vn^-| / W_nn: both laws agree to round-off for
// every e (11 values) on the random states.
TEST_CASE("energetic impact, mu1 = 0: Newton's result for every e", "[impact][energetic][I10]") {
  for (const ImpactInput& in : samples(grid(0, 1, 10), {0.0}, 300)) {
    const ImpactOutput a = resolve_impact_energetic(in);
    const ImpactOutput b = resolve_impact(in);
    INFO("e " << in.e << " phidot " << in.phidot << " psidot " << in.psidot);
    const double scale = std::abs(in.phidot) + std::abs(in.psidot);
    CHECK(a.impulse_t == 0.0);
    CHECK(std::abs(a.impulse_n - b.impulse_n) <= 1e-13 * b.impulse_n);
    CHECK(std::abs(a.phidot - b.phidot) <= 1e-13 * scale);
    CHECK(std::abs(a.psidot - b.psidot) <= 1e-13 * scale);
    CHECK(std::abs(a.vn_after + in.e * a.vn_before) <= 1e-12 * std::abs(a.vn_before));
    CHECK_FALSE(a.sticking);
  }
}

// Guards e = 0: the impact ends where compression does (vn = 0), the plastic impact. When the tip
// slides in one direction throughout, the normal rate is linear with slope W_nn - mu1 s W_nt and
// p_n = -vn^- / (W_nn - mu1 s W_nt), which is Newton's (I4) at e = 0: the two laws agree to
// round-off there. Where the energetic law sticks, Newton's does too with the same end state
// (vn = vs = 0). Where sliding stops and the cone cannot hold the tip, the energetic law slides
// back; Newton's (I5) accepts a stick whenever the TOTAL impulse lies in the cone, which can
// hold although the sliding-back phase is not one of sticking: there the laws differ (counted and
// printed; with (I5b) they agree again).
TEST_CASE("energetic impact, e = 0: Newton's plastic impact when sliding throughout", "[impact][energetic][I10]") {
  int slide_through = 0, sticks = 0, reversals = 0, newton_sticks_instead = 0;
  for (const ImpactInput& in : samples({0.0}, grid(0.05, 0.5, 9), 400)) {
    const ImpactOutput a = resolve_impact_energetic(in);
    const ImpactOutput b = resolve_impact(in);
    INFO("mu1 " << in.mu1 << " phidot " << in.phidot << " psidot " << in.psidot << " vs " << a.vs_before << " -> "
                << a.vs_after << " / " << b.vs_after);
    CHECK(std::abs(a.vn_after) <= 1e-12 * std::abs(a.vn_before));
    const bool full_cone = std::abs(a.impulse_t) >= in.mu1 * a.impulse_n * (1 - 1e-12);
    if (!a.sticking && !full_cone && b.sticking) {
      ++newton_sticks_instead;
      continue;
    }
    const double scale = std::abs(in.phidot) + std::abs(in.psidot);
    CHECK(std::abs(a.phidot - b.phidot) <= 1e-12 * scale);
    CHECK(std::abs(a.psidot - b.psidot) <= 1e-12 * scale);
    CHECK(std::abs(a.impulse_n - b.impulse_n) <= 1e-12 * b.impulse_n);
    CHECK(std::abs(a.impulse_t - b.impulse_t) <= 1e-12 * b.impulse_n);
    CHECK(a.sticking == b.sticking);
    if (a.sticking) {
      ++sticks;
    } else if (full_cone) {
      ++slide_through;
      const W2 W = inverse_mass(in);
      const double s = a.vs_before > 0 ? 1.0 : -1.0;
      CHECK(a.impulse_n == Approx(-a.vn_before / (W.nn - in.mu1 * s * W.nt)).epsilon(1e-13));
    } else {
      ++reversals;
    }
  }
  WARN("e = 0: " << slide_through << " slide throughout, " << sticks << " stick, " << reversals
                 << " slide back (all as Newton's), " << newton_sticks_instead << " slide back where Newton's sticks");
  CHECK(slide_through > 100);
  CHECK(sticks > 10);
  CHECK(reversals > 10);
}

// Guards the sticking phase (I9): on the random states with mu1 = 0.5, every impact the law reports
// as sticking ends with vs_after = 0 (1e-12 of the rates' scale), has |W_tn| <= mu1 W_tt, and its
// tangential impulse lies inside the cone. Sticking impacts must occur, at every e.
TEST_CASE("energetic impact: a sticking impact ends with zero sliding", "[impact][energetic][I9]") {
  for (double e : {0.0, 0.5, 1.0}) {
    int sticks = 0;
    for (const ImpactInput& in : samples({e}, {0.5}, 2000)) {
      const ImpactOutput o = resolve_impact_energetic(in);
      if (!o.sticking) continue;
      ++sticks;
      const W2 W = inverse_mass(in);
      INFO("e " << e << " phidot " << in.phidot << " psidot " << in.psidot << " vs " << o.vs_before << " -> "
                << o.vs_after);
      CHECK(std::abs(W.nt) <= in.mu1 * W.tt);
      CHECK(std::abs(o.vs_after) <= 1e-12 * (std::abs(o.vs_before) + std::abs(o.vn_before)));
      CHECK(std::abs(o.impulse_t) <= in.mu1 * o.impulse_n);
    }
    INFO("e " << e);
    CHECK(sticks > 50);
  }
}

// A 2x2 case by hand (I7)-(I10). J = Ip = 1, kappa = 1, A = D = Bw = 1, Cp = 0 give
// W_nn = A^2 + D^2 = 2, W_nt = -(A Bw - D Cp) = -1, W_tt = Bw^2 = 1; vn = phidot - psidot and
// vs = -phidot, so phidot = -0.3, psidot = 0.7 give vn^- = -1, vs^- = 0.3. mu1 = 0.5, e = 0.5.
//  1. Slide s = +1 (dp_t = -0.5 dp_n): dvn/dp_n = 2 + 0.5 = 2.5, dvs/dp_n = -1 - 0.5 = -1.5.
//     vs = 0 at p_n = 0.2 (vn = -0.5); W_c so far -1 * 0.2 + 2.5 * 0.04 / 2 = -0.15.
//  2. |W_tn| / W_tt = 1 > 0.5: no stick; the tip slides back, the way W_tn drives it, s =
//     sign(W_tn) = -1: dp_t = +0.5 dp_n, dvn/dp_n = 2 - 0.5 = 1.5, dvs/dp_n = -1 + 0.5 = -0.5.
//     vn = 0 after 0.5 / 1.5 = 1/3: p_c = 0.2 + 1/3 = 8/15; W_c = -0.15 - 0.5/3 + 1.5/18 = -7/30.
//  3. Restitution in the same phase: 1.5 d^2 / 2 = e^2 * 7/30 = 7/120, d = sqrt(7/90).
// So p_n = 8/15 + sqrt(7/90), p_t = -0.5 * 0.2 + 0.5 * (1/3 + d) = 1/15 + d/2 (Lambda_t = -p_t),
// vn^+ = 1.5 d, vs^+ = -0.5 (1/3 + d); not sticking. Energy: (1 - e^2) W_c = -0.175 from the normal
// impulse plus the friction work -mu1 * (int |vs| dp_n) = -0.5 * (0.3 * 0.2 / 2 + 0.5 (1/3 + d)^2 / 2).
TEST_CASE("energetic impact: a 2x2 case worked by hand (slide, reversal, restitution)", "[impact][energetic][I10]") {
  ImpactInput in;
  in.J = in.Ip = 1;
  in.A = in.D = in.Bw = 1;
  in.Cp = 0;
  in.kappa = 1;
  in.phidot = -0.3;
  in.psidot = 0.7;
  in.e = 0.5;
  in.mu1 = 0.5;
  const ImpactOutput o = resolve_impact_energetic(in);
  const double d = std::sqrt(7.0 / 90.0);
  CHECK(std::abs(o.vn_before + 1.0) <= 1e-15);
  CHECK(std::abs(o.vs_before - 0.3) <= 1e-15);
  CHECK(std::abs(o.impulse_n - (8.0 / 15.0 + d)) <= 1e-12);
  CHECK(std::abs(o.impulse_t + (1.0 / 15.0 + d / 2)) <= 1e-12);
  CHECK(std::abs(o.vn_after - 1.5 * d) <= 1e-12);
  CHECK(std::abs(o.vs_after + 0.5 * (1.0 / 3.0 + d)) <= 1e-12);
  CHECK_FALSE(o.sticking);
  const double friction = 0.5 * (0.3 * 0.2 / 2 + 0.5 * (1.0 / 3.0 + d) * (1.0 / 3.0 + d) / 2);
  CHECK(std::abs(o.energy_lost - (0.175 + friction)) <= 1e-12);
}

// Guards the law choice (core/hybrid/impact_transition): "energetic" rebounds like Newton's law
// (plastic at e_r = 0 or at the rebound limit) and resolve_rebounding calls the energetic impact.
TEST_CASE("impact law choice: energetic rebounds like newton and resolves energetically", "[impact_transition][energetic]") {
  ModelOptions mo;
  mo.impact_law = "energetic";
  mo.max_rebounds = 3;
  mo.restitution = 0.9;
  hybrid::ImpactLaw law = hybrid::impact_law_for(mo, 0);
  CHECK(law.energetic);
  CHECK_FALSE(law.paper);
  CHECK_FALSE(law.plastic);
  CHECK(law.e == 0.9);
  law = hybrid::impact_law_for(mo, 3);
  CHECK(law.plastic);
  CHECK(law.e == 0.0);
  ImpactInput in = make_input(Surface::Entrance, 139.0, 100.0, -50.0, 0.9, 0.5);
  REQUIRE(vn(in, in.phidot, in.psidot) < 0);
  law = hybrid::impact_law_for(mo, 0);
  CHECK(hybrid::resolve_rebounding(law, in).phidot == resolve_impact_energetic(in).phidot);
  mo.impact_law = "newton";
  CHECK_FALSE(hybrid::impact_law_for(mo, 0).energetic);
  CHECK(hybrid::resolve_rebounding(hybrid::impact_law_for(mo, 0), in).phidot == resolve_impact(in).phidot);
}

// Guards the law in a whole run: the nominal design with model.impact_law = "energetic", e_r = 0.9
// (above the 0.7 the newton law is limited to with friction) and mu1 = 0.25 arms regularly, with
// rebounds onto the arms' end faces; every logged impact loses energy, the logged losses sum to the
// ledger's impact loss, the ledger closes to 1e-6 (the defaults' bound; about 3e-10 is reached) and
// the deepest tip inside a pallet solid is within the reported tolerance (9.6). It differs from the
// paper's law at the same e_r. At mu1 = 0.3 the nominal design does not start under any law: the
// documented Stalled status at the start (9.4), before any impact.
TEST_CASE("simulate under the energetic law, e_r = 0.9: armed, ledger closes - stalled at mu1 = 0.3",
          "[simulator][impact][energetic]") {
  SimulationInput in;
  in.model.impact_law = "energetic";
  in.model.restitution = 0.9;
  in.model.mu1 = 0.25;
  REQUIRE(validate(in).empty());
  RunOptions opt;
  opt.record_history = true;
  const SimulationResult r = simulate(in, opt);
  INFO("status " << to_string(r.status) << " (" << r.message << "), impacts " << r.impacts << ", end-face "
                 << r.end_face_impacts << ", depth " << r.max_penetration_mm << " mm (tol " << r.penetration_tol_mm
                 << ")");
  CHECK(r.status == RunStatus::Armed);
  CHECK(r.tooth_skips == 0);
  CHECK(r.impacts > 100);
  CHECK(r.end_face_impacts > 0);
  CHECK(r.max_penetration_mm >= 0);
  CHECK(r.max_penetration_mm <= r.penetration_tol_mm);
  double logged = 0;
  for (const ImpactRecord& rec : r.impact_log) {
    INFO("impact at t " << rec.t_s << ": lost " << rec.energy_lost_J);
    CHECK(rec.energy_lost_J >= -1e-15);
    logged += rec.energy_lost_J;
  }
  CHECK(logged == Approx(r.energy.impact_loss_J).epsilon(1e-12));
  const EnergyLedger& e = r.energy;
  INFO("W " << e.drive_work_J << " KE " << e.kinetic_J << " friction " << e.friction_loss_J << " impacts "
            << e.impact_loss_J << " balance " << e.balance_rel_error);
  CHECK(std::abs(e.balance_rel_error) <= 1e-6);
  CHECK(e.impact_loss_J > 0);
  SimulationInput paper = in;
  paper.model.impact_law = "paper";
  CHECK(std::abs(simulate(paper).arming_time_s - r.arming_time_s) > 1e-4 * r.arming_time_s);

  in.model.mu1 = 0.3;
  REQUIRE(validate(in).empty());
  const SimulationResult st = simulate(in);
  INFO("mu1 0.3: " << to_string(st.status) << " (" << st.message << ")");
  CHECK(st.status == RunStatus::Stalled);
  CHECK(st.impacts == 0);
}
