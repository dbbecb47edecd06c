// Tests of core/hybrid/mode_system.{h,cpp}: the guard table of a mode (docs/model.md 9.1-9.2) and
// guard values against the escapement's own functions, on the nominal design at its start state.
#include <catch2/catch.hpp>

#include <cmath>
#include <map>
#include <set>
#include <vector>

#include "core/hybrid/mode_system.h"

using namespace sadfor;
using namespace sadfor::hybrid;

namespace {

/// A mode of the nominal design with its own tooth tables (as the run links them).
struct Fixture {
  Model m = make_model(SimulationInput{});
  std::vector<double> cos_t, sin_t;
  double w = 3200 * units::rpm;
  Fixture() {
    for (int j = 0; j < m.esc.n_teeth; ++j) {
      cos_t.push_back(std::cos(j * m.esc.pitch));
      sin_t.push_back(std::sin(j * m.esc.pitch));
    }
  }
  ModeSystem mode(const Branch& br, const State& y) {
    ModeSystem s{};
    s.m = &m;
    s.br = br;
    s.w = w;
    s.phi_ref = y[0];
    s.tooth_cos = cos_t.data();
    s.tooth_sin = sin_t.data();
    add_guards(s, y);
    return s;
  }
  /// The start state: tooth 0 on the entrance face at phi0.
  State start() const {
    State y{};
    y[0] = m.phi0;
    y[2] = solve_constraint(m.esc, Surface::Entrance, m.phi0).psi;
    return y;
  }
};

std::multiset<GuardKind> kinds(const ModeSystem& s) {
  std::multiset<GuardKind> k;
  for (int i = 0; i < s.num_guards(); ++i) k.insert(s.g[i].kind);
  return k;
}

/// The teeth in the candidate sector of arm s at tooth-0 angle phi, by direct scan.
std::vector<int> teeth_in_sector(const EscapementGeometry& E, Surface s, double phi) {
  double lo = 0, hi = 0;
  candidate_sector(s, lo, hi);
  std::vector<int> t;
  for (int j = -3 * E.n_teeth; j <= 3 * E.n_teeth; ++j) {
    const double a = phi + j * E.pitch;
    if (a >= lo && a <= hi) t.push_back(j);
  }
  return t;
}

}  // namespace

TEST_CASE("mode system: a coupled mode's guards", "[mode_system]") {
  Fixture f;
  const State y = f.start();
  Branch br;  // coupled, entrance, tooth 0
  const ModeSystem s = f.mode(br, y);
  const auto k = kinds(s);
  CHECK(k.count(GuardKind::Arming) == 1);
  CHECK(k.count(GuardKind::MeshHandOver) == 2);
  CHECK(k.count(GuardKind::MeshPitch) == 2);
  CHECK(k.count(GuardKind::TrainStop) == 1);
  for (GuardKind c : {GuardKind::FaceEnd, GuardKind::FaceFar, GuardKind::Separation, GuardKind::SlideFlip,
                      GuardKind::LeverFlip, GuardKind::Wedge})
    CHECK(k.count(c) == 1);
  CHECK(k.count(GuardKind::PalletStop) == 0);
  CHECK(k.count(GuardKind::Refresh) == 0);
  // Every candidate tooth of both arms is a Penetration guard, except the engaged one, and the map
  // finds each guard from its tooth.
  for (Surface arm : {Surface::Entrance, Surface::Exit}) {
    for (int j : teeth_in_sector(f.m.esc, arm, y[0])) {
      const int gi = s.penetration_guard_index(arm, j);
      if (arm == Surface::Entrance && j == 0) {
        CHECK(gi == -1);
        continue;
      }
      INFO("arm " << to_string(arm) << ", tooth " << j);
      REQUIRE(gi >= 0);
      CHECK(s.g[gi].kind == GuardKind::Penetration);
      CHECK(s.g[gi].surface == arm);
      CHECK(s.g[gi].tooth == j);
      CHECK(s.g[gi].crossing == Crossing::Falling);
    }
  }
  const int n_pen = static_cast<int>(k.count(GuardKind::Penetration));
  CHECK(n_pen == static_cast<int>(teeth_in_sector(f.m.esc, Surface::Entrance, y[0]).size() +
                                  teeth_in_sector(f.m.esc, Surface::Exit, y[0]).size()) - 1);
  // The train-stop guard watches phi' falling to zero while the train runs forward, rising when back.
  for (int i = 0; i < s.num_guards(); ++i)
    if (s.g[i].kind == GuardKind::TrainStop) CHECK(s.crossing(i) == Crossing::Falling);
  br.dir_train = -1;
  const ModeSystem back = f.mode(br, y);
  for (int i = 0; i < back.num_guards(); ++i)
    if (back.g[i].kind == GuardKind::TrainStop) CHECK(back.crossing(i) == Crossing::Rising);
}

TEST_CASE("mode system: an end-face contact has no far end, a free mode renews its teeth", "[mode_system]") {
  Fixture f;
  const State y = f.start();
  Branch end;
  end.surface = Surface::EntranceEnd;
  CHECK(kinds(f.mode(end, y)).count(GuardKind::FaceFar) == 0);
  Branch free;
  free.coupled = false;
  free.dir_pallet = 0;
  ModeSystem s = f.mode(free, y);
  auto k = kinds(s);
  CHECK(k.count(GuardKind::Refresh) == 1);
  CHECK(k.count(GuardKind::PalletStop) == 0);  // a pallet at rest has no stop to watch
  CHECK(k.count(GuardKind::FaceEnd) == 0);
  CHECK(k.count(GuardKind::Separation) == 0);
  CHECK(s.penetration_guard_index(Surface::Entrance, 0) >= 0);  // no tooth is engaged
  free.dir_pallet = 1;
  k = kinds(f.mode(free, y));
  CHECK(k.count(GuardKind::PalletStop) == 1);
  // Rebuilding a mode object clears its previous table (the run reuses one).
  ModeSystem reused = f.mode(Branch{}, y);
  reused.br = free;
  add_guards(reused, y);
  CHECK(kinds(reused) == k);
}

TEST_CASE("mode system: guard values", "[mode_system]") {
  Fixture f;
  const EscapementGeometry& E = f.m.esc;
  State y = f.start();
  Branch free;
  free.coupled = false;
  free.dir_pallet = 1;
  y[2] += 0.01;  // the pallet turned off the contact
  const ModeSystem s = f.mode(free, y);
  double g[kMaxGuards], c[kMaxGuards * kCompanions];
  s.guards(y, 0, g, c);
  for (int i = 0; i < s.num_guards(); ++i) {
    const GuardSpec& gs = s.g[i];
    INFO("guard " << i << ", tooth " << gs.tooth);
    // Each Penetration guard is escapement.h's penetration guard over b, from the shared
    // directions by angle addition.
    if (gs.kind == GuardKind::Penetration) {
      const double ref = penetration_guard(E, gs.surface, y[0] + gs.tooth * E.pitch, y[2]) / E.b;
      CHECK(g[i] == Approx(ref).margin(1e-12));
      CHECK(s.guard(i, y, 0) == g[i]);
      for (int q = 0; q < kCompanions; ++q) CHECK(s.companion(i, q, y, 0) == c[kCompanions * i + q]);
      CHECK(std::max({c[3 * i], c[3 * i + 1], c[3 * i + 2]}) == g[i]);
    }
    if (gs.kind == GuardKind::Refresh) CHECK(g[i] == Approx(-kRefreshTurn));
    if (gs.kind == GuardKind::Arming) CHECK(g[i] == Approx(-f.m.phi_cut));
    if (gs.kind == GuardKind::PalletStop) CHECK(g[i] == y[3]);
  }
  // The arming guard crosses zero where the wheel has turned PHICUTD.
  State armed = y;
  armed[0] = f.m.phi0 + f.m.phi_cut;
  for (int i = 0; i < s.num_guards(); ++i)
    if (s.g[i].kind == GuardKind::Arming) CHECK(s.guard(i, armed, 0) == Approx(0.0).margin(1e-12));
}
