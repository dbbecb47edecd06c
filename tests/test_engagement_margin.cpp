// Tests of the regulation margin (core/hybrid/engagement_margin.h, docs/model.md 9.7): the
// engagement of a catch (R1) against raw vector geometry and its closed form on a hand-made pallet,
// the skip (R2) and double-contact (R3) bookkeeping on planted samples, the margin of whole runs (a
// regular one checked against its own history, a known skip, a stall) and its variation with b
// across the point where a run's status flips from armed to tooth skip.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "core/escapement.h"
#include "core/hybrid/engagement_margin.h"
#include "core/hybrid/passage_ledger.h"
#include "core/parameters.h"
#include "core/simulator.h"
#include "tests/known_runs.h"

using namespace sadfor;
using namespace sadfor::hybrid;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

struct Vec {
  double x, y;
};
Vec operator-(Vec p, Vec q) { return {p.x - q.x, p.y - q.y}; }
double dot(Vec p, Vec q) { return p.x * q.x + p.y * q.y; }
Vec e_of(double t) { return {std::cos(t), std::sin(t)}; }

/// A pallet made by hand (not by make_escapement): pivots 5 mm apart, tip radius 3 mm, arm tips at
/// 2 mm, working faces at 45 and 30 degrees, faces 1 mm long.
EscapementGeometry hand_made() {
  EscapementGeometry G{};
  G.a = 5e-3;
  G.b = 3e-3;
  G.c = 2e-3;
  G.lambda = 90 * kDeg;
  G.alpha_en = 45 * kDeg;
  G.alpha_ex = 30 * kDeg;
  G.n_teeth = 20;
  G.pitch = 2 * 3.14159265358979323846 / G.n_teeth;
  G.face_en = G.face_ex = 1e-3;
  G.sin_en = std::sin(G.alpha_en);
  G.cos_en = std::cos(G.alpha_en);
  G.sin_ex = std::sin(G.alpha_ex);
  G.cos_ex = std::cos(G.alpha_ex);
  const double dth = G.alpha_ex - G.lambda - G.alpha_en;
  G.sin_dth = std::sin(dth);
  G.cos_dth = std::cos(dth);
  return G;
}

/// Raw geometry of tip phi against the working face of `arm` at pallet angle psi (docs/model.md
/// (M1)-(M3)): the tip T, the arm tip P, the face direction u and normal n.
struct Raw {
  Vec T, P, u, n;
};
Raw raw(const EscapementGeometry& G, Surface arm, double phi, double psi) {
  const double beta = psi + (arm == Surface::Entrance ? 0.0 : -G.lambda);
  const double theta = beta + (arm == Surface::Entrance ? G.alpha_en : G.alpha_ex);
  const Vec T{G.a + G.b * std::cos(phi), G.b * std::sin(phi)};
  const Vec P{G.c * std::cos(beta), G.c * std::sin(beta)};
  return {T, P, e_of(theta), {-std::sin(theta), std::cos(theta)}};
}


}  // namespace

// (R1) on a working face is g of (M6): sigma u.(T - P), for tips anywhere (on or off the face
// line); on an end face it is minus the end face's position, the working face's gap kappa n.(T - P).
TEST_CASE("the engagement of a catch is the position along the face from the arm tip (R1)", "[engagement_margin]") {
  const EscapementGeometry G = hand_made();
  for (Surface arm : {Surface::Entrance, Surface::Exit}) {
    for (double phi : {130.0, 150.0, 200.0, 220.0}) {
      for (double psi : {-10.0, 20.0, 45.0}) {
        const Raw r = raw(G, arm, phi * kDeg, psi * kDeg);
        const double sigma = EscapementGeometry::sigma(arm), kappa = EscapementGeometry::kappa(arm);
        const SurfaceContact kw = surface_contact(G, arm, phi * kDeg, psi * kDeg);
        CHECK(catch_engagement(arm, kw) == Approx(sigma * dot(r.u, r.T - r.P)).margin(1e-15));
        const SurfaceContact ke = surface_contact(G, end_of(arm), phi * kDeg, psi * kDeg);
        CHECK(catch_engagement(end_of(arm), ke) == Approx(kappa * dot(r.n, r.T - r.P)).margin(1e-15));
      }
    }
  }
}

// A tip placed by hand on the entrance face at g = 0.4 mm (psi = 0: arm tip P = (c, 0), face
// direction 45 deg): the catch engages by 0.4 mm, and |T|^2 = c^2 + 2 sigma g c cos(alpha) + g^2
// (the radial form of 9.7): outside the arm-tip circle by about g cos(alpha). A tip on the entrance
// end face 0.3 mm behind the working face (T = P + d n, the end face running along sigma' u' = n)
// engages by -0.3 mm, and |T|^2 = c^2 - 2 d c sin(alpha) + d^2: inside the circle, where the
// entrance radial depth sigma (|T| - c) is negative too.
TEST_CASE("closed forms of (R1) on a hand-made pallet", "[engagement_margin]") {
  EscapementGeometry G = hand_made();
  const double g = 0.4e-3, c = G.c, ca = std::cos(45 * kDeg);
  const Vec T{c + g * ca, g * ca};
  G.b = std::hypot(T.x - G.a, T.y);  // the tip circle through T
  const double phi = std::atan2(T.y, T.x - G.a);
  const SurfaceContact k = surface_contact(G, Surface::Entrance, phi, 0.0);
  CHECK(k.gap == Approx(0).margin(1e-15));
  CHECK(catch_engagement(Surface::Entrance, k) == Approx(g).epsilon(1e-12));
  CHECK(dot(T, T) == Approx(c * c + 2 * g * c * ca + g * g).epsilon(1e-14));
  CHECK(std::sqrt(dot(T, T)) - c == Approx(g * ca).epsilon(0.1));

  // On the end line (g = 0) a depth d behind the working face: T = P + d n, n = (-sin, cos).
  const double d = 0.3e-3, sa = std::sin(45 * kDeg);
  const Vec Te{c - d * sa, d * std::cos(45 * kDeg)};
  G.b = std::hypot(Te.x - G.a, Te.y);
  const double phie = std::atan2(Te.y, Te.x - G.a);
  const SurfaceContact ke = surface_contact(G, Surface::EntranceEnd, phie, 0.0);
  CHECK(ke.gap == Approx(0).margin(1e-15));
  CHECK(catch_engagement(Surface::EntranceEnd, ke) == Approx(-d).epsilon(1e-12));
  CHECK(dot(Te, Te) == Approx(c * c - 2 * d * c * sa + d * d).epsilon(1e-14));
  CHECK(std::sqrt(dot(Te, Te)) - c == Approx(-d * sa).epsilon(0.1));
}

// (R2), (R3) and (R4) on planted catches and samples: the smallest catch is kept with its tooth,
// time and arm; a skip counts minus its closest approach to the arm it passed, at that sample's
// time; a cycle's samples count for nothing; the clearance to a double contact takes only the
// samples of teeth other than the held one; nothing planted is no margin.
TEST_CASE("the margin keeps the smallest catch, minus a skip's closest approach, and the double-contact clearance",
          "[engagement_margin]") {
  EngagementMargin m;
  CHECK_FALSE(m.engagement().has_value());
  CHECK_FALSE(m.double_contact().has_value());
  SurfaceContact k{};
  k.g = 0.5e-3;
  m.catch_at(Surface::Exit, 3, k, 0.01);
  k.g = 0.2e-3;
  m.catch_at(Surface::Entrance, -1, k, 0.02);
  k.g = 0.3e-3;
  m.catch_at(Surface::Exit, -2, k, 0.03);
  REQUIRE(m.engagement().has_value());
  CHECK(m.engagement()->value_m == 0.2e-3);
  CHECK(m.engagement()->tooth == -1);
  CHECK(m.engagement()->t_s == 0.02);
  CHECK(m.engagement()->arm == Surface::Entrance);

  // Tooth -3 comes within 0.05 mm of the exit arm at 0.041 s, then leaves: a cycle, nothing counts.
  m.sample(Surface::Exit, -3, 0.08e-3, 0.040, false);
  m.sample(Surface::Exit, -3, 0.05e-3, 0.041, false);
  m.left(-3, nullptr, 0.05);
  CHECK(m.engagement()->value_m == 0.2e-3);
  // Tooth -4 passes the exit arm untouched, 0.07 mm away at its closest (0.061 s): a skip.
  m.sample(Surface::Exit, -4, 0.09e-3, 0.060, false);
  m.sample(Surface::Exit, -4, 0.07e-3, 0.061, false);
  m.sample(Surface::Entrance, -4, 0.01e-3, 0.062, false);  // the other arm's approach does not count
  m.sample(Surface::Exit, -4, 0.08e-3, 0.062, false);
  const ToothSkip skip{-4, Surface::Exit};
  m.left(-4, &skip, 0.07);
  CHECK(m.engagement()->value_m == Approx(-0.07e-3).epsilon(1e-15));
  CHECK(m.engagement()->tooth == -4);
  CHECK(m.engagement()->t_s == 0.061);
  CHECK(m.engagement()->arm == Surface::Exit);
  // After the first skip nothing counts: a later catch on the end of an arm, a later skip.
  k.g = 0.5e-3;
  m.catch_at(Surface::EntranceEnd, -6, k, 0.075);
  const ToothSkip later{-5, Surface::Entrance};
  m.sample(Surface::Entrance, -5, 0.4e-3, 0.076, false);
  m.left(-5, &later, 0.08);
  CHECK(m.engagement()->value_m == Approx(-0.07e-3).epsilon(1e-15));
  CHECK(m.engagement()->tooth == -4);

  // A skipping tooth that was never sampled sits on the cliff: 0 at its booking time.
  EngagementMargin u;
  const ToothSkip unseen{-5, Surface::Entrance};
  u.left(-5, &unseen, 0.08);
  REQUIRE(u.engagement().has_value());
  CHECK(u.engagement()->value_m == 0.0);
  CHECK(u.engagement()->t_s == 0.08);

  EngagementMargin d;
  CHECK_FALSE(d.double_contact().has_value());
  d.sample(Surface::Exit, 7, 0.12e-3, 0.09, true);
  d.sample(Surface::Exit, 7, 0.02e-3, 0.091, false);  // the held tooth itself
  d.sample(Surface::Entrance, 8, 0.15e-3, 0.092, true);
  REQUIRE(d.double_contact().has_value());
  CHECK(d.double_contact()->value_m == 0.12e-3);
  CHECK(d.double_contact()->tooth == 7);
  CHECK(d.double_contact()->t_s == 0.09);
  CHECK(d.double_contact()->arm == Surface::Exit);
}

// The nominal design regulates: every catch lands on a face (0 < margin < face length), the
// critical catch is a logged impact of that tooth, and the margin equals g recomputed with raw
// vector geometry from the history row at that time; the other arm clears its tooth by a positive
// amount while one arm locks.
TEST_CASE("the margin of a regular run is the g of one of its impacts", "[engagement_margin][simulator]") {
  const SimulationInput in;
  RunOptions opt;
  opt.record_history = true;
  const SimulationResult r = simulate(in, opt);
  REQUIRE(r.status == RunStatus::Armed);
  REQUIRE(r.engagement_margin_mm.has_value());
  INFO("margin " << *r.engagement_margin_mm << " mm, tooth " << r.engagement_margin_tooth << " at "
                 << r.engagement_margin_time_s << " s on the " << r.engagement_margin_arm << " arm; clearance "
                 << r.double_contact_clearance_mm.value_or(-99) << " mm");
  const EscapementGeometry G = make_escapement(in.design);
  const Surface arm = r.engagement_margin_arm == "entrance" ? Surface::Entrance : Surface::Exit;
  CHECK(*r.engagement_margin_mm > 0);
  CHECK(*r.engagement_margin_mm < 1e3 * G.face_length(arm));
  bool logged = false;
  for (const ImpactRecord& i : r.impact_log)
    logged = logged || (i.t_s == r.engagement_margin_time_s && i.tooth == r.engagement_margin_tooth &&
                        i.surface == r.engagement_margin_arm);
  CHECK(logged);
  bool found = false;
  for (const HistoryRow& h : r.history) {
    if (h.t_s != r.engagement_margin_time_s) continue;
    const Raw w = raw(G, arm, h.phi_rad + r.engagement_margin_tooth * G.pitch, h.psi_rad);
    CHECK(1e3 * EscapementGeometry::sigma(arm) * dot(w.u, w.T - w.P) == Approx(*r.engagement_margin_mm).epsilon(1e-9));
    found = true;
    break;
  }
  CHECK(found);
  REQUIRE(r.double_contact_clearance_mm.has_value());
  CHECK(*r.double_contact_clearance_mm > 0);
}

// A known skip (Table 6 row 10 of V2, tests/test_simulator.cpp): the run ends as tooth_skip and its
// margin is <= 0 at the skipping tooth, at or before the skip's booking and within the tooth's
// passage; without stop_on_tooth_skip the runaway's margin is the same (it measures the run up to its
// first skip). A run stalled at the start caught no tooth: no margin at all.
TEST_CASE("the margin is <= 0 at a known skip, and absent for a run that caught no tooth",
          "[engagement_margin][simulator][runaway]") {
  SimulationInput in = sadfor_test::table6_v2_row10();
  REQUIRE(validate(in).empty());
  RunOptions opt;
  opt.record_history = true;
  const SimulationResult r = simulate(in, opt);
  REQUIRE(r.status == RunStatus::ToothSkip);
  REQUIRE(r.engagement_margin_mm.has_value());
  INFO(r.message << "; margin " << *r.engagement_margin_mm << " mm, tooth " << r.engagement_margin_tooth << " at "
                 << r.engagement_margin_time_s << " s (" << r.engagement_margin_arm << "), skip at "
                 << r.first_skip_time_s);
  CHECK(*r.engagement_margin_mm < 0);  // this tooth came no closer than a finite distance
  CHECK(r.message.find(tooth_name(r.engagement_margin_tooth, make_escapement(in.design).n_teeth) + " left") !=
        std::string::npos);
  CHECK(r.engagement_margin_time_s < r.first_skip_time_s);
  const double cycle_s = r.first_skip_time_s / std::max(1, r.cycles);
  CHECK(r.engagement_margin_time_s >= r.first_skip_time_s - 3 * cycle_s);
  // (R2) from raw vector geometry at the history row of that sample: minus max(gap, -g, g - l).
  const EscapementGeometry G = make_escapement(in.design);
  const Surface arm = r.engagement_margin_arm == "entrance" ? Surface::Entrance : Surface::Exit;
  bool found = false;
  for (const HistoryRow& h : r.history) {
    if (h.t_s != r.engagement_margin_time_s) continue;
    const Raw w = raw(G, arm, h.phi_rad + r.engagement_margin_tooth * G.pitch, h.psi_rad);
    const double gap = EscapementGeometry::kappa(arm) * dot(w.n, w.T - w.P);
    const double g = EscapementGeometry::sigma(arm) * dot(w.u, w.T - w.P);
    const double clearance = std::max({gap, -g, g - G.face_length(arm)});
    CHECK(-1e3 * clearance == Approx(*r.engagement_margin_mm).epsilon(1e-9));
    found = true;
    break;
  }
  CHECK(found);

  in.model.stop_on_tooth_skip = false;
  const SimulationResult ra = simulate(in);
  REQUIRE(ra.status == RunStatus::Runaway);
  REQUIRE(ra.engagement_margin_mm.has_value());
  CHECK(*ra.engagement_margin_mm == *r.engagement_margin_mm);
  CHECK(ra.engagement_margin_tooth == r.engagement_margin_tooth);
  CHECK(ra.engagement_margin_time_s == r.engagement_margin_time_s);

  SimulationInput st;
  st.model.mu = 0.99;
  st.model.mu1 = 0.99;
  st.train.rho1_mm = 5;
  const SimulationResult s = simulate(st);
  REQUIRE(s.status == RunStatus::Stalled);
  CHECK_FALSE(s.engagement_margin_mm.has_value());
  CHECK_FALSE(s.double_contact_clearance_mm.has_value());
}

// Across the cliff (the design of the skip above, b varied): bisection finds the b where the run's
// status flips from tooth_skip to armed. On the armed side the margin is a smooth function of b:
// central differences at h = 1 um give a positive slope and a second difference below 5 % of the
// first, and the margin's linear extrapolation reaches 0 within 0.2 h of the flip, where it is 0
// to 1e-6 mm; on the skip side it is <= 0. The status is a step; the margin passes through 0.
TEST_CASE("the margin varies smoothly with b and reaches 0 where the status flips", "[engagement_margin][simulator]") {
  SimulationInput in = sadfor_test::table6_v2_row10();
  auto run = [&in](double b_mm) {
    in.design.b_mm = b_mm;
    return simulate(in);
  };
  double lo = 4.18, hi = 4.19;  // tooth_skip at lo, armed at hi
  REQUIRE(run(lo).status == RunStatus::ToothSkip);
  REQUIRE(run(hi).status == RunStatus::Armed);
  for (int i = 0; i < 30; ++i) {
    const double mid = 0.5 * (lo + hi);
    (run(mid).status == RunStatus::Armed ? hi : lo) = mid;
  }
  const SimulationResult edge = run(hi);
  REQUIRE(edge.engagement_margin_mm.has_value());
  INFO("flip at b = " << hi << " mm, margin there " << *edge.engagement_margin_mm << " mm");
  CHECK(*edge.engagement_margin_mm >= 0);
  CHECK(*edge.engagement_margin_mm < 1e-6);

  const double h = 1e-3, b1 = 4.189;
  const SimulationResult m0 = run(b1 - h), m1 = run(b1), m2 = run(b1 + h);
  for (const SimulationResult* r : {&m0, &m1, &m2}) {
    REQUIRE(r->status == RunStatus::Armed);
    REQUIRE(r->engagement_margin_mm.has_value());
  }
  const double slope = (*m2.engagement_margin_mm - *m0.engagement_margin_mm) / (2 * h);
  const double second = *m2.engagement_margin_mm - 2 * *m1.engagement_margin_mm + *m0.engagement_margin_mm;
  const double zero_at = b1 - *m1.engagement_margin_mm / slope;
  INFO("margins " << *m0.engagement_margin_mm << ", " << *m1.engagement_margin_mm << ", " << *m2.engagement_margin_mm
                  << " mm: slope " << slope << ", second difference " << second << ", zero at b = " << zero_at);
  CHECK(slope > 0);
  CHECK(std::abs(second) < 0.05 * std::abs(*m2.engagement_margin_mm - *m0.engagement_margin_mm));
  CHECK(std::abs(zero_at - hi) < 0.2 * h);

  const SimulationResult skip = run(hi - 2 * h);
  REQUIRE(skip.status == RunStatus::ToothSkip);
  REQUIRE(skip.engagement_margin_mm.has_value());
  CHECK(*skip.engagement_margin_mm <= 0);
}

// The clearance to a double contact across its cliff (the constructed V3 pallet of Figure 5, b 4.25,
// L' 2.3, e_r = 0, 3200 rpm, lambda varied): at small lambda the exit arm strikes tooth 4 while tooth
// 0 is held on the entrance face, a jam (two teeth interfere), and the clearance there is 0 at that
// tooth; bisection finds the lambda where the status flips to armed. On the armed side the clearance
// is smooth in lambda (central differences at h = 0.02 deg: positive slope, second difference below
// 5 % of the first) and its linear extrapolation reaches 0 within 0.2 h of the flip.
TEST_CASE("the clearance to a double contact reaches 0 where a lock of two teeth begins", "[engagement_margin][simulator]") {
  SimulationInput in;
  in.design.variant = "V3";
  in.model.restitution = 0;
  in.launch.spin_rpm = 3200;
  in.launch.muzzle_velocity_mps = 207;
  auto run = [&in](double lambda_deg) {
    in.design.lambda_deg = lambda_deg;
    return simulate(in);
  };
  const SimulationResult jam = run(92.0);
  REQUIRE(jam.status == RunStatus::Jam);
  REQUIRE(jam.double_contact_clearance_mm.has_value());
  INFO(jam.message << "; clearance " << *jam.double_contact_clearance_mm << " mm, tooth "
                   << jam.double_contact_clearance_tooth << " at " << jam.double_contact_clearance_time_s << " s");
  CHECK(std::abs(*jam.double_contact_clearance_mm) < 1e-12);
  CHECK(jam.double_contact_clearance_tooth == 4);
  CHECK(jam.double_contact_clearance_arm == "exit");
  CHECK(jam.double_contact_clearance_time_s == jam.arming_time_s);

  double lo = 92.0, hi = 92.2;  // jam at lo, armed at hi
  REQUIRE(run(hi).status == RunStatus::Armed);
  for (int i = 0; i < 30; ++i) {
    const double mid = 0.5 * (lo + hi);
    (run(mid).status == RunStatus::Armed ? hi : lo) = mid;
  }
  const double h = 0.02, l1 = 92.16;
  const SimulationResult c0 = run(l1 - h), c1 = run(l1), c2 = run(l1 + h);
  for (const SimulationResult* r : {&c0, &c1, &c2}) {
    REQUIRE(r->status == RunStatus::Armed);
    REQUIRE(r->double_contact_clearance_mm.has_value());
  }
  const double d0 = *c0.double_contact_clearance_mm, d1 = *c1.double_contact_clearance_mm,
               d2 = *c2.double_contact_clearance_mm;
  const double slope = (d2 - d0) / (2 * h), zero_at = l1 - d1 / slope;
  INFO("flip at lambda = " << hi << " deg; clearances " << d0 << ", " << d1 << ", " << d2 << " mm: zero at " << zero_at);
  CHECK(slope > 0);
  CHECK(std::abs(d2 - 2 * d1 + d0) < 0.05 * std::abs(d2 - d0));
  CHECK(std::abs(zero_at - hi) < 0.2 * h);
}
