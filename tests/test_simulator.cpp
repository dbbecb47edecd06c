// Tests of simulate() (core/simulator.h; the run itself is core/hybrid/): whole arming runs of the
// hybrid simulation: the nominal result, spin invariance (model-notes 5), the energy ledger, the
// per-impact losses, the RK4 baseline and the bounded/stalled outcomes.  Each nominal run takes
// ~0.1 s in Release; RK4 ~1 s.
#include <catch2/catch.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <optional>
#include <thread>
#include <vector>

#include "core/dynamics.h"
#include "core/escapement.h"
#include "core/parameters.h"
#include "core/simulator.h"
#include "tests/known_runs.h"

using namespace sadfor;

// Guards the nominal design end to end (paper Tables 1-4, model-notes 1 and 5): it arms, after
// ~91 teeth (PHICUTD = 1496.3 deg over 360/22 deg per cycle = 91.4), every cycle with an impact on
// each surface, and the wheel turned at least PHICUTD.
TEST_CASE("the nominal design arms after about 91 teeth", "[simulator]") {
  const SimulationInput in;
  REQUIRE(validate(in).empty());
  const SimulationResult r = simulate(in);
  INFO("status " << to_string(r.status) << " (" << r.message << "), cycles " << r.cycles << ", t " << r.arming_time_s);
  REQUIRE(r.status == RunStatus::Armed);
  CHECK(r.cycles >= 90);
  CHECK(r.cycles <= 93);
  CHECK(r.impacts >= 2 * 90);
  CHECK(r.final_phi_cum_deg == Approx(46.76 * 32).epsilon(1e-9));
  CHECK(r.revolutions_to_arm == Approx(r.arming_time_s * 3200.0 / 60.0).epsilon(1e-12));
  CHECK(r.safety_distance_m == Approx(207.0 * r.arming_time_s).epsilon(1e-12));
  CHECK(r.arming_time_s > 0.2);
  CHECK(r.arming_time_s < 2.0);
}

// Guards the coupled ranges of docs/model.md 2.7 on the nominal run (history): while coupled, the
// engaged tooth's angle (phi + tooth * pitch) stays on the face side of the tip-circle/arm-tip-circle
// crossing and reaches it at every drop-off (entrance pi - x = 144.11 deg, exit pi + x = 215.89 deg;
// the arm's angle there is the crossing seen from O_P, +-48.39 deg); every coupled row's psidot is
// (A/D) phidot of (M7) at that row; the median of psidot/phidot is the geometry's, about 0.94 at the
// entrance and -1.11 at the exit, not the 0.5 that the paper's ranges were read to imply.
TEST_CASE("coupled ranges and lever ratio of the nominal run follow the geometry", "[simulator][M7][M10]") {
  const SimulationInput in;
  RunOptions opt;
  opt.record_history = true;
  const SimulationResult r = simulate(in, opt);
  REQUIRE(r.status == RunStatus::Armed);
  const Model m = make_model(in);
  const EscapementGeometry& G = m.esc;
  const double x = tip_crossing_half_angle(G), pi = std::acos(-1.0);
  const double arm_at_crossing = std::atan2(G.b * std::sin(pi - x), G.a + G.b * std::cos(pi - x));
  for (Surface s : {Surface::Entrance, Surface::Exit}) {
    const Phase ph = s == Surface::Entrance ? Phase::EntranceCoupled : Phase::ExitCoupled;
    const double sign = s == Surface::Entrance ? 1.0 : -1.0;
    double phi_far = -1e300, arm_far = -1e300;
    std::vector<double> ratios;
    for (const HistoryRow& row : r.history) {
      if (row.phase != ph) continue;
      const double phi_j = row.phi_rad + row.tooth * G.pitch, arm = row.psi_rad + G.arm_offset(s);
      phi_far = std::max(phi_far, phi_j - pi);
      arm_far = std::max(arm_far, sign * arm);
      const SurfaceContact k = surface_contact(G, s, phi_j, row.psi_rad);
      INFO(to_string(s) << " row at t " << row.t_s << ": phi " << phi_j << ", psi " << row.psi_rad);
      CHECK(row.psidot_rad_s == Approx(k.A / k.D * row.phidot_rad_s).epsilon(1e-7).margin(1e-9));
      if (std::abs(row.phidot_rad_s) > 1.0) ratios.push_back(row.psidot_rad_s / row.phidot_rad_s);
    }
    REQUIRE(ratios.size() > 100);
    std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
    const double median = ratios[ratios.size() / 2];
    INFO(to_string(s) << ": farthest phi - pi " << phi_far << ", farthest arm " << arm_far << ", median " << median);
    CHECK(phi_far == Approx(-sign * x).margin(1e-6));
    CHECK(arm_far == Approx(arm_at_crossing).margin(1e-6));
    CHECK(median == Approx(s == Surface::Entrance ? 0.94 : -1.11).margin(0.03));
  }
}

// Guards spin invariance (model-notes 5): every load scales as omega^2, so in tau = omega t the run
// is identical and the revolutions to arm agree at 3200, 7000 and 18000 rpm to 1e-9 relative; the
// event sequence is the same and the arming time scales as 1/n.
TEST_CASE("revolutions to arm do not depend on the spin rate", "[simulator][spin]") {
  SimulationInput in;
  const SimulationResult r0 = simulate(in);
  REQUIRE(r0.status == RunStatus::Armed);
  for (double rpm : {7000.0, 18000.0}) {
    in.launch.spin_rpm = rpm;
    const SimulationResult r = simulate(in);
    INFO("rpm " << rpm << ": N_p " << r.revolutions_to_arm << " vs " << r0.revolutions_to_arm);
    REQUIRE(r.status == RunStatus::Armed);
    CHECK(std::abs(r.revolutions_to_arm - r0.revolutions_to_arm) <= 1e-9 * r0.revolutions_to_arm);
    CHECK(r.cycles == r0.cycles);
    CHECK(r.impacts == r0.impacts);
    CHECK(r.arming_time_s * rpm == Approx(r0.arming_time_s * 3200.0).epsilon(1e-9));
    CHECK(r.energy.drive_work_J / (rpm * rpm) == Approx(r0.energy.drive_work_J / (3200.0 * 3200.0)).epsilon(1e-8));
  }
}

// Guards the energy ledger (model-notes 5): work of the centrifugal field = kinetic energy +
// friction loss + impact loss.  With mu = mu1 = 0 and e = 1 nothing is lost: the balance closes to
// 1e-8 and the impact and friction losses are 0 (1e-12 of the drive work), checked at the end of
// the run whatever its status; with the defaults the balance closes to 1e-6.
TEST_CASE("energy ledger balances", "[simulator][energy]") {
  SECTION("lossless") {
    SimulationInput in;
    in.model.mu = 0;
    in.model.mu1 = 0;
    in.model.restitution = 1;
    const SimulationResult r = simulate(in);
    const EnergyLedger& e = r.energy;
    INFO("status " << to_string(r.status) << " (" << r.message << "), W " << e.drive_work_J << " KE " << e.kinetic_J
                   << " friction " << e.friction_loss_J << " impacts " << e.impact_loss_J << " balance "
                   << e.balance_rel_error);
    CHECK(r.impacts > 0);
    CHECK(e.drive_work_J > 0);
    CHECK(std::abs(e.balance_rel_error) <= 1e-8);
    CHECK(std::abs(e.impact_loss_J) <= 1e-12 * e.drive_work_J);
    CHECK(std::abs(e.friction_loss_J) <= 1e-12 * e.drive_work_J);
    CHECK(e.kinetic_J == Approx(e.drive_work_J).epsilon(1e-8));
  }
  SECTION("defaults") {
    const SimulationResult r = simulate(SimulationInput{});
    const EnergyLedger& e = r.energy;
    INFO("W " << e.drive_work_J << " KE " << e.kinetic_J << " friction " << e.friction_loss_J << " impacts "
              << e.impact_loss_J << " balance " << e.balance_rel_error);
    CHECK(r.status == RunStatus::Armed);
    CHECK(std::abs(e.balance_rel_error) <= 1e-6);
    CHECK(e.friction_loss_J > 0);
    CHECK(e.impact_loss_J > 0);
    CHECK(e.kinetic_J >= 0);
    CHECK(std::abs(e.drive_work_J - e.kinetic_J - e.friction_loss_J - e.impact_loss_J) <=
          1e-6 * e.drive_work_J);
  }
}

// Guards each logged impact (eq. (I2), (I3), (I6)) with e = 0.3 and mu1 = 0: the log's normal
// velocities obey Newton's law (vn_after = -e vn_before with vn = v_pallet - v_wheel, e = 0.3 or 0
// once the rebound flight is below rest_gap_nm / the rebound limit), and the logged loss equals the
// analytic (1 - e^2)/2 vn^2 / a_nn with a_nn = A^2/J + D^2/Ip, A, D recomputed from the pre-impact
// history row (same time stamp) with surface_contact.  The losses are >= 0 and sum to the ledger's
// impact loss.
TEST_CASE("logged impact losses equal the analytic loss", "[simulator][impact][energy]") {
  SimulationInput in;
  in.model.restitution = 0.3;
  in.model.mu1 = 0;
  RunOptions opt;
  opt.record_history = true;
  const SimulationResult r = simulate(in, opt);
  const Model m = make_model(in);
  REQUIRE(r.impact_log.size() == static_cast<size_t>(r.impacts));
  REQUIRE(r.impacts > 20);
  double sum = 0;
  int matched = 0, rebounds = 0;
  std::size_t h = 0;
  for (const ImpactRecord& rec : r.impact_log) {
    sum += rec.energy_lost_J;
    CHECK(rec.energy_lost_J >= 0);
    // Gap rate kappa (VS - VP): VS = A phidot and VP = D psidot along the surface normal, eq. (I6).
    const double kap = EscapementGeometry::kappa(rec.surface == "entrance" ? Surface::Entrance : Surface::Exit);
    const double vnb = kap * (rec.vs_before_mps - rec.vp_before_mps), vna = kap * (rec.vs_after_mps - rec.vp_after_mps);
    REQUIRE(vnb < 0);
    const double e = -vna / vnb;
    INFO("impact at t " << rec.t_s << " on the " << rec.surface << " surface, tooth " << rec.tooth << ": vn " << vnb
                        << " -> " << vna << ", lost " << rec.energy_lost_J);
    CHECK((std::abs(e - 0.3) <= 1e-9 || std::abs(e) <= 1e-9));
    if (std::abs(e - 0.3) <= 1e-9) ++rebounds;
    while (h < r.history.size() && r.history[h].t_s < rec.t_s) ++h;
    if (h == r.history.size() || r.history[h].t_s != rec.t_s) continue;
    const HistoryRow& row = r.history[h];
    const Surface s = rec.surface == "entrance" ? Surface::Entrance : Surface::Exit;
    const SurfaceContact k = surface_contact(m.esc, s, row.phi_rad + rec.tooth * m.esc.pitch, row.psi_rad);
    // The log's wheel/pallet velocities are A*phidot and D*psidot, eq. (I6).
    CHECK(rec.vs_before_mps == Approx(k.A * row.phidot_rad_s).epsilon(1e-9).margin(1e-12));
    CHECK(rec.vp_before_mps == Approx(k.D * row.psidot_rad_s).epsilon(1e-9).margin(1e-12));
    CHECK(std::abs(k.gap) <= 1e-9 * m.esc.b);  // the impact happens at contact
    const double a_nn = k.A * k.A / m.J_train + k.D * k.D / m.mass.Ip;
    const double expected = 0.5 * (1 - e * e) * vnb * vnb / a_nn;
    CHECK(rec.energy_lost_J == Approx(expected).epsilon(1e-8).margin(1e-20));
    ++matched;
  }
  CHECK(matched == r.impacts);
  CHECK(rebounds > 10);
  CHECK(sum == Approx(r.energy.impact_loss_J).epsilon(1e-12));
  CHECK(std::abs(r.energy.balance_rel_error) <= 1e-6);
}

// Guards the RK4 baseline (the paper's fixed-step method) against the event-driven DOPRI5: with
// rk4_step = 1e-3 the nominal design arms within 1e-3 relative of DOPRI5's arming time, with the
// same number of cycles.
TEST_CASE("RK4 baseline agrees with DOPRI5", "[simulator][rk4]") {
  SimulationInput in;
  const SimulationResult d = simulate(in);
  in.model.integrator = "rk4";
  in.model.rk4_step = 1e-3;
  const SimulationResult r = simulate(in);
  INFO("dopri5 " << d.arming_time_s << " s, rk4 " << r.arming_time_s << " s (" << r.message << ")");
  REQUIRE(d.status == RunStatus::Armed);
  REQUIRE(r.status == RunStatus::Armed);
  CHECK(std::abs(r.arming_time_s - d.arming_time_s) <= 1e-3 * d.arming_time_s);
  CHECK(r.cycles == d.cycles);
}

// Guards the run bounds and the stall detection: max_revolutions = 1 ends with TimeLimit at one
// projectile revolution, max_events = 5 with EventLimit, and overwhelming friction (mu = mu1 = 0.99,
// rotor journal radius 5 mm) with Stalled, each promptly (the test would hang otherwise).
TEST_CASE("bounded and stalled runs", "[simulator][limits]") {
  {
    SimulationInput in;
    in.model.max_revolutions = 1;
    const SimulationResult r = simulate(in);
    INFO(r.message);
    CHECK(r.status == RunStatus::TimeLimit);
    CHECK(r.revolutions_to_arm == Approx(1.0).epsilon(1e-12));
    CHECK(r.cycles < 10);
  }
  {
    SimulationInput in;
    in.model.max_events = 5;
    const SimulationResult r = simulate(in);
    INFO(r.message);
    CHECK(r.status == RunStatus::EventLimit);
    CHECK(r.events <= 6);
  }
  {
    SimulationInput in;
    in.model.mu = 0.99;
    in.model.mu1 = 0.99;
    in.train.rho1_mm = 5;
    REQUIRE(validate(in).empty());
    const SimulationResult r = simulate(in);
    INFO(r.message);
    CHECK(r.status == RunStatus::Stalled);
    CHECK(r.cycles == 0);
  }
}

// The paper's impact law in a whole run (eq. (P1), (P2)), e_r = 0.3 on the nominal design: every
// logged impact has vn_after = +0.3 vn_before (eq. (17)); the logged losses, which include the
// pallet-rate change on entering coupled motion, sum to the ledger's impact loss, and the ledger
// closes to 1e-6 (the defaults' bound; about 1e-9 is reached);
// N_p does not depend on the spin rate (1e-9); and the run differs from Newton's.
TEST_CASE("the paper's impact law: eq. (17) in the log, energy ledger, spin invariance", "[simulator][impact][P1]") {
  SimulationInput in;
  in.model.restitution = 0.3;
  in.model.impact_law = "paper";
  RunOptions opt;
  opt.record_history = true;
  const SimulationResult r = simulate(in, opt);
  REQUIRE(r.status == RunStatus::Armed);
  REQUIRE(r.impacts > 20);
  CHECK(r.tooth_skips == 0);
  double logged = 0;
  for (const ImpactRecord& rec : r.impact_log) {
    const double kap = EscapementGeometry::kappa(rec.surface == "entrance" ? Surface::Entrance : Surface::Exit);
    const double vnb = kap * (rec.vs_before_mps - rec.vp_before_mps), vna = kap * (rec.vs_after_mps - rec.vp_after_mps);
    INFO("impact at t " << rec.t_s << ": vn " << vnb << " -> " << vna);
    REQUIRE(vnb < 0);
    CHECK(vna == Approx(0.3 * vnb).epsilon(1e-9));
    CHECK(rec.energy_lost_J >= 0);  // measured: the (P2) term never outweighs the impact's own loss here
    logged += rec.energy_lost_J;
  }
  CHECK(logged == Approx(r.energy.impact_loss_J).epsilon(1e-12));
  const EnergyLedger& e = r.energy;
  INFO("W " << e.drive_work_J << " KE " << e.kinetic_J << " friction " << e.friction_loss_J << " impacts "
            << e.impact_loss_J << " balance " << e.balance_rel_error);
  CHECK(std::abs(e.balance_rel_error) <= 1e-6);
  CHECK(e.impact_loss_J > 0);
  for (double rpm : {7000.0, 18000.0}) {
    SimulationInput fast = in;
    fast.launch.spin_rpm = rpm;
    const SimulationResult rf = simulate(fast);
    INFO("rpm " << rpm << ": N_p " << rf.revolutions_to_arm << " vs " << r.revolutions_to_arm);
    REQUIRE(rf.status == RunStatus::Armed);
    CHECK(std::abs(rf.revolutions_to_arm - r.revolutions_to_arm) <= 1e-9 * r.revolutions_to_arm);
  }
  in.model.impact_law = "newton";
  const SimulationResult rn = simulate(in);
  CHECK(std::abs(rn.arming_time_s - r.arming_time_s) > 1e-3 * r.arming_time_s);
}

// Guards RunStatus::Runaway and the first-skip report (docs/model.md 9.4) on Table 6 row 10 of
// variant 2, the cell the paper prints as '-': design as in studies/table5.json row 10 (b 4.175,
// L' 2.25, lambda 95.49, alpha_en 42.25, alpha_ex 30.43, c 3.25 given, so has_pallet_angles),
// e_r = 0, the paper's impact law and stop_on_tooth_skip = false as in studies/table6.json, at
// minimum acceleration (3200 rpm, 207 m/s). The run reaches the arming angle after tooth skips:
// Runaway, with the first skip after >= 0 regular cycles at a time inside (0, arming time). With
// stop_on_tooth_skip = true the same run ends as ToothSkip at that first skip (same time, same
// cycle count).
TEST_CASE("Table 6 row 10 of V2 runs away - with stop_on_tooth_skip it ends at its first skip",
          "[simulator][runaway][table6]") {
  SimulationInput in = sadfor_test::table6_v2_row10();
  in.model.stop_on_tooth_skip = false;
  REQUIRE(validate(in).empty());
  const SimulationResult r = simulate(in);
  INFO("status " << to_string(r.status) << " (" << r.message << "), skips " << r.tooth_skips << ", first after "
                 << r.first_skip_cycle << " cycles at " << r.first_skip_time_s << " s, armed at " << r.arming_time_s);
  CHECK(r.status == RunStatus::Runaway);
  CHECK(r.tooth_skips > 0);
  CHECK(r.first_skip_cycle >= 0);
  CHECK(r.first_skip_time_s > 0);
  CHECK(r.arming_time_s > 0);
  CHECK(r.first_skip_time_s < r.arming_time_s);
  CHECK(r.final_phi_cum_deg >= 46.76 * 32 * (1 - 1e-12));  // it did reach the arming angle

  in.model.stop_on_tooth_skip = true;
  const SimulationResult s = simulate(in);
  INFO("stop: status " << to_string(s.status) << " (" << s.message << "), skips " << s.tooth_skips << ", first after "
                       << s.first_skip_cycle << " cycles at " << s.first_skip_time_s << " s, end " << s.arming_time_s);
  CHECK(s.status == RunStatus::ToothSkip);
  CHECK(s.tooth_skips == 1);
  CHECK(s.first_skip_cycle == r.first_skip_cycle);
  CHECK(s.first_skip_time_s == Approx(r.first_skip_time_s).epsilon(1e-12));
  CHECK(s.arming_time_s == Approx(s.first_skip_time_s).epsilon(1e-12));
}

namespace {

/// The contact invariant and the regular outcome of one nominal run (docs/model.md 9.4, 9.6).
void check_regular(const SimulationResult& r) {
  CHECK(r.status != RunStatus::Jam);
  CHECK(r.status != RunStatus::Penetration);
  CHECK(r.status == RunStatus::Armed);
  CHECK(r.tooth_skips == 0);
  CHECK(r.penetration_tol_mm > 0);
  CHECK(r.max_penetration_mm >= 0);
  CHECK(r.max_penetration_mm <= r.penetration_tol_mm);
}

}  // namespace

// Guards the nominal design under Newton restitution e_r = 0, 0.1, ..., 1.0 (rebounds, Zeno
// sequences ended at rest_gap, corner strikes on the arm ends, the lossless e_r = 1): every run
// arms regularly (no Jam, no Penetration, no skip) with the deepest tip inside a pallet solid within
// the reported tolerance; from e_r = 0.8 on the rebounding pallet strikes arm ends
// (end_face_impacts > 0; measured 23, 49, 69 at e_r = 0.8, 0.9, 1.0); e_r = 0 has none.
TEST_CASE("nominal design under Newton restitution 0..1: armed, contact invariant holds",
          "[simulator][impact][end_face][penetration]") {
  for (int k = 0; k <= 10; ++k) {
    SimulationInput in;
    in.model.restitution = k / 10.0;
    in.model.impact_law = "newton";
    const SimulationResult r = simulate(in);
    INFO("e_r " << in.model.restitution << ": status " << to_string(r.status) << " (" << r.message << "), max depth "
                << r.max_penetration_mm << " mm (tol " << r.penetration_tol_mm << "), end-face impacts "
                << r.end_face_impacts << ", impacts " << r.impacts);
    check_regular(r);
    if (k >= 8) CHECK(r.end_face_impacts > 0);
    if (k == 0) CHECK(r.end_face_impacts == 0);
    CHECK(r.end_face_impacts <= r.impacts);
  }
}

// The same for the paper's impact law (eq. (P1): coupled motion at once after every impact), e_r =
// 0, 0.1, ..., 1.0: armed, no Jam/Penetration, depth within the tolerance, and no strike on an arm
// end (the paper's law never rebounds).
TEST_CASE("nominal design under the paper's impact law 0..1: armed, contact invariant holds",
          "[simulator][impact][P1][penetration]") {
  for (int k = 0; k <= 10; ++k) {
    SimulationInput in;
    in.model.restitution = k / 10.0;
    in.model.impact_law = "paper";
    const SimulationResult r = simulate(in);
    INFO("e_r " << in.model.restitution << ": status " << to_string(r.status) << " (" << r.message << "), max depth "
                << r.max_penetration_mm << " mm (tol " << r.penetration_tol_mm << "), end-face impacts "
                << r.end_face_impacts);
    check_regular(r);
    CHECK(r.end_face_impacts == 0);
  }
}

// Guards that the end of a rebound sequence at rest_gap (the plastic limit of its Zeno sequence)
// and the integration tolerance are numerical, not physical: the nominal Newton e_r = 0.3 run arms
// within 1e-5 relative of the default (rest_gap 1 nm, rel_tol 1e-9) with rest_gap 0.1 nm and 10 nm,
// and with rel_tol 1e-7 (measured: -1.1e-6, +3.9e-6, -8e-9).
TEST_CASE("Newton e_r = 0.3: arming time insensitive to rest_gap and rel_tol", "[simulator][impact][zeno]") {
  SimulationInput in;
  in.model.restitution = 0.3;
  in.model.impact_law = "newton";
  const SimulationResult base = simulate(in);
  REQUIRE(base.status == RunStatus::Armed);
  auto check_close = [&](const SimulationInput& v, const char* what) {
    const SimulationResult r = simulate(v);
    const double rel = (r.arming_time_s - base.arming_time_s) / base.arming_time_s;
    INFO(what << ": status " << to_string(r.status) << ", t " << r.arming_time_s << " vs " << base.arming_time_s
              << " (relative " << rel << ")");
    CHECK(r.status == RunStatus::Armed);
    CHECK(std::abs(rel) <= 1e-5);
  };
  for (double gap : {0.1, 10.0}) {
    SimulationInput v = in;
    v.model.rest_gap_nm = gap;
    check_close(v, gap == 0.1 ? "rest_gap 0.1 nm" : "rest_gap 10 nm");
  }
  SimulationInput v = in;
  v.model.rel_tol = 1e-7;
  check_close(v, "rel_tol 1e-7");
}

// A regime found by an adversarial sweep: the wheel advances two pitches per pallet beat, so every
// tooth touches only one of the two working faces (91 impacts for 91 cycles instead of 182) and
// the rotor arms 21 % early. Each tooth must touch both faces (docs/model.md 9.3): the run is a
// tooth skip (stop_on_tooth_skip) or a runaway, never armed.
TEST_CASE("a tooth that passes one arm untouched is a skip (one-face regime)", "[simulator][skip]") {
  SimulationInput in;
  in.design.b_mm = 4.14;
  in.design.lambda_deg = 94.396;
  in.design.L_prime_mm = 2.25;
  REQUIRE(validate(in).empty());
  const SimulationResult stop = simulate(in);
  CHECK(stop.status == RunStatus::ToothSkip);
  CHECK(stop.message.find("without touching the entrance working face") != std::string::npos);
  in.model.stop_on_tooth_skip = false;
  const SimulationResult on = simulate(in);
  CHECK(on.status == RunStatus::Runaway);
  CHECK(on.tooth_skips > 0);
  CHECK(on.impacts < 2 * on.cycles);
  // The regular design next to it (L' 2.30) touches both faces with every tooth.
  in.design.L_prime_mm = 2.30;
  const SimulationResult regular = simulate(in);
  CHECK(regular.status == RunStatus::Armed);
  CHECK(regular.tooth_skips == 0);
}

namespace {

/// The nominal design's run with the given kinetic and (optional) static coefficients.
SimulationResult nominal_with_friction(double mu, double mu1, std::optional<double> mu_s, std::optional<double> mu1_s) {
  SimulationInput in;
  in.model.mu = mu;
  in.model.mu1 = mu1;
  in.model.mu_static = mu_s;
  in.model.mu1_static = mu1_s;
  REQUIRE(validate(in).empty());
  return simulate(in);
}

bool stalls_at_start(const SimulationResult& r) {
  return r.status == RunStatus::Stalled && r.arming_time_s == 0.0 && r.cycles == 0;
}

}  // namespace

// Guards (S1)-(S2), docs/model.md 9.4: static friction decides only whether a body at rest starts;
// once it moves the kinetic coefficients act, so a run that restarts from every stop is the same
// run, bit for bit, and the stall boundary at the start follows the static coefficient alone.
TEST_CASE("static friction: absent equals kinetic, and a run that restarts keeps its trajectory",
          "[simulator][static_friction]") {
  const SimulationResult base = nominal_with_friction(0.1, 0.1, std::nullopt, std::nullopt);
  REQUIRE(base.status == RunStatus::Armed);
  for (const auto& [mu_s, mu1_s] : {std::pair{0.1, 0.1}, std::pair{0.2, 0.1}, std::pair{0.1, 0.25}, std::pair{0.2, 0.15}}) {
    const SimulationResult r = nominal_with_friction(0.1, 0.1, mu_s, mu1_s);
    INFO("mu_s " << mu_s << ", mu1_s " << mu1_s);
    CHECK(r.status == RunStatus::Armed);
    CHECK(r.arming_time_s == base.arming_time_s);
    CHECK(r.events == base.events);
    CHECK(r.energy.friction_loss_J == base.energy.friction_loss_J);
  }
}

TEST_CASE("static friction: the start is decided by the static coefficient, as kinetic friction decided it before",
          "[simulator][static_friction]") {
  // Bisect the start-stall boundary of the old rule (static = kinetic = x), then check that with
  // the kinetic mu at 0.1 the static coefficient alone reproduces it.
  double lo = 0.1, hi = 0.6;
  REQUIRE_FALSE(stalls_at_start(nominal_with_friction(lo, 0.1, std::nullopt, std::nullopt)));
  REQUIRE(stalls_at_start(nominal_with_friction(hi, 0.1, std::nullopt, std::nullopt)));
  for (int i = 0; i < 12; ++i) {
    const double mid = 0.5 * (lo + hi);
    (stalls_at_start(nominal_with_friction(mid, 0.1, std::nullopt, std::nullopt)) ? hi : lo) = mid;
  }
  INFO("start boundary in mu: (" << lo << ", " << hi << "]");
  CHECK_FALSE(stalls_at_start(nominal_with_friction(0.1, 0.1, lo, std::nullopt)));
  CHECK(stalls_at_start(nominal_with_friction(0.1, 0.1, hi, std::nullopt)));
}

TEST_CASE("static friction: a train that stops mid-run restarts only past the static limit",
          "[simulator][static_friction]") {
  // mu1_s 0.26: the start passes, the first stop of the train (3.5 ms) does not restart. The same
  // coefficient as kinetic friction would slow the whole run down instead.
  const SimulationResult held = nominal_with_friction(0.1, 0.1, std::nullopt, 0.26);
  CHECK(held.status == RunStatus::Stalled);
  CHECK(held.arming_time_s > 0.001);
  CHECK(held.message == "the train came to rest and friction holds it");
  CHECK(nominal_with_friction(0.1, 0.1, std::nullopt, 0.25).status == RunStatus::Armed);
}

TEST_CASE("static friction below kinetic is refused", "[simulator][static_friction]") {
  SimulationInput in;
  in.model.mu_static = 0.05;
  CHECK(validate(in) == "model.mu_static: value 0.05: must be in [0.1, 1)");
  in.model.mu_static.reset();
  in.model.mu1_static = 1.0;
  CHECK(validate(in) == "model.mu1_static: value 1: must be in [0.1, 1)");
}

// The cancel flag (RunOptions::cancel): a flag that is never set changes nothing, bit for bit; a
// set one abandons the run, before its first step or in the middle of it, by throwing
// SimulationCancelled, so that a cancelled run never comes back as a result to log or count.
TEST_CASE("a cancelled run throws and has no result, and an unset flag changes nothing", "[simulator][cancel]") {
  SimulationInput in;
  in.model.integrator = "rk4";  // about 1 s: long enough to be cancelled in flight
  const SimulationResult plain = simulate(in);
  std::atomic<bool> flag{false};
  RunOptions opt;
  opt.cancel = &flag;
  const SimulationResult watched = simulate(in, opt);
  CHECK(watched.status == plain.status);
  CHECK(watched.arming_time_s == plain.arming_time_s);
  CHECK(watched.steps == plain.steps);
  CHECK(watched.rhs_evals == plain.rhs_evals);
  flag = true;
  CHECK_THROWS_AS(simulate(in, opt), SimulationCancelled);
  // Set from another thread while the run is under way.
  flag = false;
  std::optional<SimulationResult> result;
  bool cancelled = false;
  std::thread runner([&] {
    try {
      result = simulate(in, opt);
    } catch (const SimulationCancelled&) {
      cancelled = true;
    }
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  flag = true;
  runner.join();
  // The run either ended before the flag was seen (then a physical result, identical to the plain
  // run) or was abandoned without one: never a result of a cut-short run.
  CHECK(cancelled != result.has_value());
  if (result) CHECK(result->arming_time_s == plain.arming_time_s);
  CHECK(cancelled);  // an RK4 run takes far longer than 20 ms
}

// The poll (RunOptions::poll) runs on the run's thread every kPollSteps accepted steps, leaves the
// run as it is, and may cancel it: a binding watches its interpreter there (python/module.cpp).
TEST_CASE("a poll is called every kPollSteps steps, changes nothing, and can cancel the run", "[simulator][cancel]") {
  SimulationInput in;
  in.model.rel_tol = 1e-5;
  const SimulationResult plain = simulate(in);
  long calls = 0;
  RunOptions opt;
  opt.poll = [&calls] { ++calls; };
  const SimulationResult polled = simulate(in, opt);
  CHECK(polled.arming_time_s == plain.arming_time_s);
  CHECK(polled.steps == plain.steps);
  CHECK(calls >= 2);
  CHECK(calls <= plain.steps / RunOptions::kPollSteps);
  std::atomic<bool> flag{false};
  opt.cancel = &flag;
  calls = 0;
  opt.poll = [&] {
    if (++calls == 2) flag = true;
  };
  CHECK_THROWS_AS(simulate(in, opt), SimulationCancelled);
  CHECK(calls == 2);
}
