// Tests of core/hybrid/impact_transition.{h,cpp}: the law a strike gets, the impact input at a
// contact, the end of a Newton rebound sequence (docs/model.md 7) and the rebound count.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

#include "core/hybrid/impact_transition.h"

using namespace sadfor;
using namespace sadfor::hybrid;

TEST_CASE("impact law: Newton rebounds unless plastic or at the rebound limit - the paper's keeps e_r",
          "[impact_transition]") {
  ModelOptions mo;
  mo.max_rebounds = 3;
  mo.restitution = 0.0;
  ImpactLaw law = impact_law_for(mo, 0);
  CHECK_FALSE(law.paper);
  CHECK(law.plastic);
  CHECK(law.e == 0.0);
  mo.restitution = 0.3;
  law = impact_law_for(mo, 2);
  CHECK_FALSE(law.plastic);
  CHECK(law.e == 0.3);
  law = impact_law_for(mo, 3);  // the limit reached: plastic
  CHECK(law.plastic);
  CHECK(law.e == 0.0);
  mo.impact_law = "paper";
  law = impact_law_for(mo, 3);
  CHECK(law.paper);
  CHECK(law.e == 0.3);
  law = impact_law_for(mo, 0);
  CHECK(law.paper);
  CHECK(law.e == 0.3);
}

TEST_CASE("impact input: the contact's moment arms and the rates in rad/s", "[impact_transition]") {
  const Model m = make_model(SimulationInput{});
  SurfaceContact sc{};
  sc.A = 1e-3;
  sc.D = 2e-3;
  sc.Bw = 3e-3;
  sc.Cp = 4e-3;
  const State y{0.5, 0.25, 0.1, -0.125, 0.0};
  const double w = 300.0;
  for (Surface s : {Surface::Entrance, Surface::Exit, Surface::EntranceEnd, Surface::ExitEnd}) {
    const ImpactInput ii = impact_input(m, s, sc, y, w, 0.2);
    CHECK(ii.J == m.J_train);
    CHECK(ii.Ip == m.mass.Ip);
    CHECK(ii.A == sc.A);
    CHECK(ii.D == sc.D);
    CHECK(ii.Bw == sc.Bw);
    CHECK(ii.Cp == sc.Cp);
    CHECK(ii.kappa == (arm_of(s) == Surface::Entrance ? -1.0 : 1.0));
    CHECK(ii.phidot == 75.0);
    CHECK(ii.psidot == -37.5);
    CHECK(ii.mu1 == 0.2);
    CHECK(ii.e == 0.0);
  }
}

TEST_CASE("rebound sequences: which flights end the sequence", "[impact_transition]") {
  ModelOptions mo;  // rest_gap 1 nm, dopri5
  const double b = 4e-3;
  // A returning flight with apex 1e-6 b = 4 nm: resolved.
  ReboundFlight f = predict_rebound_flight(2e-3, -2.0, 0.3);
  REQUIRE(f.returns);
  REQUIRE(f.apex == Approx(1e-6));
  CHECK_FALSE(rebound_sequence_over(2e-3, f, b, mo));
  // The same flight under 5 nm of rest gap: over.
  mo.rest_gap_nm = 5.0;
  CHECK(rebound_sequence_over(2e-3, f, b, mo));
  mo.rest_gap_nm = 1.0;
  // No separating gap rate (or none at all): over, whatever the flight.
  CHECK(rebound_sequence_over(0.0, f, b, mo));
  CHECK(rebound_sequence_over(-1e-3, f, b, mo));
  CHECK(rebound_sequence_over(std::numeric_limits<double>::quiet_NaN(), f, b, mo));
  // A flight that does not return is resolved however low its rate.
  const ReboundFlight away = predict_rebound_flight(1e-9, 1.0, 0.3);
  REQUIRE_FALSE(away.returns);
  CHECK_FALSE(rebound_sequence_over(1e-9, away, b, mo));
  // RK4 needs kRk4FlightSteps steps of flight: f.flight = 2e-3 is one step of 2e-3.
  REQUIRE(f.flight == Approx(2e-3));
  mo.integrator = "rk4";
  mo.rk4_step = 2e-3;
  CHECK(rebound_sequence_over(2e-3, f, b, mo));
  mo.rk4_step = f.flight / (kRk4FlightSteps * 1.01);
  CHECK_FALSE(rebound_sequence_over(2e-3, f, b, mo));
}

TEST_CASE("rebound count: per contact, ended by an impact that keeps the contact", "[impact_transition]") {
  ReboundCount c;
  c.strike(Surface::Entrance, 0);
  c.rebounded();
  c.strike(Surface::Entrance, 0);
  c.rebounded();
  CHECK(c.count() == 2);
  c.strike(Surface::Entrance, 0);
  CHECK(c.count() == 2);
  c.strike(Surface::EntranceEnd, 0);  // the same tooth on another surface: a new contact
  CHECK(c.count() == 0);
  c.rebounded();
  c.strike(Surface::EntranceEnd, -1);  // another tooth
  CHECK(c.count() == 0);
  c.rebounded();
  c.rebounded();
  c.settled();
  CHECK(c.count() == 0);
}

TEST_CASE("snap_zero: rates within round-off of zero are zero", "[impact_transition]") {
  CHECK(snap_zero(1e-13) == 0.0);
  CHECK(snap_zero(-9e-13) == 0.0);
  CHECK(snap_zero(1e-12) == 1e-12);
  CHECK(snap_zero(-0.5) == -0.5);
}
