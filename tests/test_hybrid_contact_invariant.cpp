// Tests of core/hybrid/contact_invariant.{h,cpp}, the simulator's own contact invariant (docs/model.md
// 9.6): its tolerance, the deepest depth and first violation it keeps, and deepest_penetration
// against escapement.h's penetration_depth. (tests/test_contact_invariant.cpp checks the simulator's
// output from the outside, with an independent checker.)
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/hybrid/contact_invariant.h"

using namespace sadfor;
using namespace sadfor::hybrid;

TEST_CASE("contact invariant: the tolerance", "[contact_invariant]") {
  const double b = 4.25e-3;
  ModelOptions mo;  // rel 1e-9, abs 1e-12
  CHECK(penetration_tolerance(b, mo, Rk4EventLocation::RootFind) == Approx(b * 100 * (1e-9 + 1e-12)));
  mo.rel_tol = 1e-14;
  mo.abs_tol = 1e-14;
  CHECK(penetration_tolerance(b, mo, Rk4EventLocation::RootFind) == Approx(b * 1e-9));  // clamped below
  mo.rel_tol = 1e-3;
  CHECK(penetration_tolerance(b, mo, Rk4EventLocation::RootFind) == Approx(b * 1e-6));  // clamped above
  mo = ModelOptions{};
  // Only RK4 with a weaker event location widens it, to 10 steps of tip travel.
  CHECK(penetration_tolerance(b, mo, Rk4EventLocation::StepEnd) == Approx(b * 1.001e-7));
  mo.integrator = "rk4";
  CHECK(penetration_tolerance(b, mo, Rk4EventLocation::RootFind) == Approx(b * 1.001e-7));
  CHECK(penetration_tolerance(b, mo, Rk4EventLocation::Linear) == Approx(10 * mo.rk4_step * b));
  CHECK(penetration_tolerance(b, mo, Rk4EventLocation::StepEnd) == Approx(10 * mo.rk4_step * b));
}

TEST_CASE("contact invariant: deepest depth and the first violation", "[contact_invariant]") {
  ContactInvariant c(1e-9);
  c.record(0.1, 0.0, 0, Surface::Entrance);
  c.record(0.2, 1e-9, 3, Surface::Exit);  // at the tolerance: not beyond it
  CHECK_FALSE(c.violated());
  CHECK(c.max_depth_mm() == Approx(1e-6));
  c.record(0.3, 2e-9, -4, Surface::Exit);
  REQUIRE(c.violated());
  c.record(0.4, 5e-9, -5, Surface::Entrance);  // deeper, later: the first one is reported
  c.record(0.5, 0.0, 0, Surface::Entrance);
  CHECK(c.violation().tau == 0.3);
  CHECK(c.violation().depth_m == 2e-9);
  CHECK(c.violation().tooth == -4);
  CHECK(c.violation().arm == Surface::Exit);
  CHECK(c.max_depth_mm() == Approx(5e-6));
  const std::string msg = c.message(22, 2.0);
  CHECK(msg.find("tooth 4 of 22 (the 5th to reach the pallet)") != std::string::npos);
  CHECK(msg.find("0.002 um inside the exit arm at t = 0.15 s (tolerance 0.001 um)") != std::string::npos);
}

namespace {

struct Fixture {
  Model m = make_model(SimulationInput{});
  std::vector<double> cos_t, sin_t;
  Fixture() {
    for (int j = 0; j < m.esc.n_teeth; ++j) {
      cos_t.push_back(std::cos(j * m.esc.pitch));
      sin_t.push_back(std::sin(j * m.esc.pitch));
    }
  }
  ModeSystem mode(const Branch& br, const State& y, long id) {
    ModeSystem s{};
    s.m = &m;
    s.br = br;
    s.w = 300;
    s.phi_ref = y[0];
    s.tooth_cos = cos_t.data();
    s.tooth_sin = sin_t.data();
    s.mode_id = id;
    add_guards(s, y);
    return s;
  }
};

/// The deepest tip by escapement.h alone: every tooth against both arms.
double reference_depth(const EscapementGeometry& E, const State& y, int& tooth, Surface& arm) {
  double deepest = 0;
  for (Surface s : {Surface::Entrance, Surface::Exit})
    for (int j = -E.n_teeth; j <= E.n_teeth; ++j) {
      const double d = penetration_depth(E, s, y[0] + j * E.pitch, y[2]);
      if (d > deepest) {
        deepest = d;
        tooth = j;
        arm = s;
      }
    }
  return deepest;
}

}  // namespace

TEST_CASE("contact invariant: deepest_penetration finds the tip inside a pallet solid", "[contact_invariant]") {
  Fixture f;
  const EscapementGeometry& E = f.m.esc;
  Branch free;
  free.coupled = false;
  State y{};
  y[0] = f.m.phi0;
  const double psi_contact = solve_constraint(E, Surface::Entrance, f.m.phi0).psi;
  const ModeSystem probe = f.mode(free, y, 0);
  const GuardMemo none;
  int deepest_sign = 0;
  for (double dpsi : {-2e-3, -1e-4, 0.0, 1e-4, 2e-3}) {
    y[2] = psi_contact + dpsi;
    int tooth = 99, ref_tooth = 99;
    Surface arm = Surface::ExitEnd, ref_arm = Surface::ExitEnd;
    const double d = deepest_penetration(probe, nullptr, none, y, tooth, arm);
    const double ref = reference_depth(E, y, ref_tooth, ref_arm);
    INFO("dpsi " << dpsi << ": depth " << d << ", reference " << ref);
    CHECK(d == Approx(ref).margin(1e-15));
    if (ref > 1e-12) {
      CHECK((tooth - ref_tooth) % E.n_teeth == 0);  // the same tooth (the reference scans two turns)
      CHECK(arm == ref_arm);
      if (std::abs(dpsi) == 1e-4) deepest_sign += dpsi > 0 ? 1 : -1;
    }
    if (dpsi == 0.0) CHECK(d < 1e-15);  // tooth 0 sits on the face
  }
  CHECK(std::abs(deepest_sign) == 1);  // turning the pallet one way presses tooth 0 into its arm
}

TEST_CASE("contact invariant: deepest_penetration takes the memo's guard values only for its state and mode",
          "[contact_invariant]") {
  Fixture f;
  const EscapementGeometry& E = f.m.esc;
  Branch free;
  free.coupled = false;
  State y{};
  y[0] = f.m.phi0;
  y[2] = solve_constraint(E, Surface::Entrance, f.m.phi0).psi + 0.05;  // clear of both arms
  const ModeSystem current = f.mode(free, y, 7);
  const ModeSystem probe = f.mode(free, y, 0);
  int tooth = 0;
  Surface arm = Surface::Entrance;
  const GuardMemo none;
  REQUIRE(deepest_penetration(probe, &current, none, y, tooth, arm) == 0.0);
  // A memo of mode 7 at y whose guard of the first exit candidate tooth says 1e-3 b deep.
  int j = 0;
  while (j < E.n_teeth && current.penetration_guard_index(Surface::Exit, j) < 0) ++j;
  const int gi = current.penetration_guard_index(Surface::Exit, j);
  REQUIRE(gi >= 0);
  GuardMemo memo;
  memo.valid = true;
  memo.mode = 7;
  memo.y = y;
  memo.sh = current.shared(y);
  for (int i = 0; i < current.num_guards(); ++i) memo.g[i] = 1.0;
  memo.g[gi] = -1e-3;
  CHECK(deepest_penetration(probe, &current, memo, y, tooth, arm) == Approx(1e-3 * E.b));
  CHECK(tooth == j);
  CHECK(arm == Surface::Exit);
  // Another mode, another state or no mode: the memo is not used.
  memo.mode = 8;
  CHECK(deepest_penetration(probe, &current, memo, y, tooth, arm) == 0.0);
  memo.mode = 7;
  State other = y;
  other[1] = 1e-3;
  memo.y = other;
  CHECK(deepest_penetration(probe, &current, memo, y, tooth, arm) == 0.0);
  memo.y = y;
  CHECK(deepest_penetration(probe, nullptr, memo, y, tooth, arm) == 0.0);
}
