// Tests of core/hybrid/passage_ledger.{h,cpp}: the tooth-passage ledger (docs/model.md 9.3) on a
// made-up wheel (pitch 0.1 rad, exit crossing at 3 rad), and the names of teeth in messages.
#include <catch2/catch.hpp>

#include <vector>

#include "core/hybrid/passage_ledger.h"

using namespace sadfor;
using namespace sadfor::hybrid;

namespace {
constexpr double kPitch = 0.1, kExit = 3.0;
}  // namespace

// Teeth 2, 1, 0 are inside the pallet at phi = 2.75 (tip angles 2.95, 2.85, 2.75 below the exit
// crossing, tooth 3 beyond it): exempt, they leave as cycles without any touch.
TEST_CASE("passage ledger: the teeth inside the pallet at the start are exempt", "[passage_ledger]") {
  PassageLedger l(kPitch, kExit, 2.75);
  CHECK(l.next_to_leave() == 2);
  CHECK_FALSE(l.advance(2.76, 0.0, true));  // tooth 2 at 2.96: still inside
  CHECK(l.cycles() == 0);
  CHECK_FALSE(l.advance(3.005, 0.0, true));  // teeth 2, 1, 0 at 3.205, 3.105, 3.005 have left
  CHECK(l.cycles() == 3);
  CHECK(l.skips() == 0);
  CHECK(l.next_to_leave() == -1);
  CHECK(l.first_skip_time_s() == -1);
  CHECK(l.first_skip_cycle() == -1);
}

TEST_CASE("passage ledger: a tooth must touch both working faces before it leaves", "[passage_ledger]") {
  PassageLedger l(kPitch, kExit, 2.75);
  l.touch(Surface::Entrance, -1);  // tooth -1 touches only the entrance face
  l.touch(Surface::Entrance, -2);
  l.touch(Surface::Exit, -2);      // tooth -2 both; tooth -3 neither
  // Going on after skips: every tooth that leaves is a cycle, the untouched ones also skips.
  CHECK_FALSE(l.advance(3.155, 0.5, false));  // teeth 2, 1, 0, -1 leave; -2 at 2.955 not yet
  CHECK(l.cycles() == 4);
  CHECK(l.skips() == 1);
  CHECK(l.first_skip_cycle() == 3);
  CHECK(l.first_skip_time_s() == 0.5);
  CHECK_FALSE(l.advance(3.25, 0.6, false));  // tooth -2 (both faces) leaves regularly
  CHECK(l.cycles() == 5);
  CHECK(l.skips() == 1);
  CHECK_FALSE(l.advance(3.36, 0.7, false));  // tooth -3 (no face) leaves: a second skip
  CHECK(l.cycles() == 6);
  CHECK(l.skips() == 2);
  CHECK(l.first_skip_cycle() == 3);  // the first skip is kept
  CHECK(l.first_skip_time_s() == 0.5);
}

namespace {
/// Records what the ledger reports of each tooth that leaves.
struct Recorder final : PassageObserver {
  struct Left {
    int tooth;
    bool skipped;
    Surface untouched;
    double t_s;
  };
  std::vector<Left> seen;
  void left(int j, const ToothSkip* skip, double t_s) override {
    seen.push_back({j, skip != nullptr, skip ? skip->untouched : Surface::Entrance, t_s});
  }
};
}  // namespace

// The observer (the regulation margin, docs/model.md 9.7) hears of every tooth the ledger books, in
// the order they leave, the skips with their untouched face; under stop_on_skip the returned skip
// too, and nothing after it.
TEST_CASE("passage ledger: an observer is told of every tooth that leaves", "[passage_ledger]") {
  PassageLedger l(kPitch, kExit, 2.75);
  l.touch(Surface::Entrance, -1);
  l.touch(Surface::Entrance, -2);
  l.touch(Surface::Exit, -2);
  Recorder r;
  CHECK_FALSE(l.advance(3.25, 0.5, false, &r));  // teeth 2, 1, 0 (exempt), -1 (exit untouched), -2
  REQUIRE(r.seen.size() == 5);
  for (int k = 0; k < 5; ++k) CHECK(r.seen[k].tooth == 2 - k);
  CHECK_FALSE(r.seen[2].skipped);
  CHECK(r.seen[3].skipped);
  CHECK(r.seen[3].untouched == Surface::Exit);
  CHECK(r.seen[3].t_s == 0.5);
  CHECK_FALSE(r.seen[4].skipped);

  PassageLedger s(kPitch, kExit, 2.75);
  Recorder rs;
  const auto skip = s.advance(3.36, 0.25, true, &rs);  // tooth -1 (neither face) stops the run
  REQUIRE(skip);
  REQUIRE(rs.seen.size() == 4);
  CHECK(rs.seen.back().tooth == -1);
  CHECK(rs.seen.back().skipped);
  CHECK(rs.seen.back().untouched == Surface::Entrance);
}

TEST_CASE("passage ledger: with stop_on_skip the first skip is returned with its untouched face",
          "[passage_ledger]") {
  SECTION("touched the entrance face only: the exit face was passed untouched") {
    PassageLedger l(kPitch, kExit, 2.75);
    l.touch(Surface::Entrance, -1);
    const auto skip = l.advance(3.155, 0.25, true);
    REQUIRE(skip);
    CHECK(skip->tooth == -1);
    CHECK(skip->untouched == Surface::Exit);
    CHECK(l.cycles() == 3);  // the skipped tooth is not a cycle
    CHECK(l.skips() == 1);
    CHECK(l.first_skip_cycle() == 3);
    CHECK(l.first_skip_time_s() == 0.25);
  }
  SECTION("touched the exit face only, or neither: the entrance face is reported") {
    PassageLedger l(kPitch, kExit, 2.75);
    l.touch(Surface::Exit, -1);
    const auto skip = l.advance(3.155, 0.25, true);
    REQUIRE(skip);
    CHECK(skip->untouched == Surface::Entrance);
    PassageLedger n(kPitch, kExit, 2.75);
    const auto none = n.advance(3.155, 0.25, true);
    REQUIRE(none);
    CHECK(none->tooth == -1);
    CHECK(none->untouched == Surface::Entrance);
  }
  SECTION("a regular tooth's flags are cleared when it leaves: the tooth 64 pitches later starts untouched") {
    PassageLedger l(kPitch, kExit, 2.75);
    l.touch(Surface::Entrance, -1);
    l.touch(Surface::Exit, -1);
    CHECK_FALSE(l.advance(3.155, 0.0, true));
    CHECK(l.cycles() == 4);
    // Tooth -65 shares tooth -1's slot in the ring of 64; teeth -2 .. -64 touch both faces.
    for (int j = -2; j >= -64; --j) {
      l.touch(Surface::Entrance, j);
      l.touch(Surface::Exit, j);
    }
    const auto skip = l.advance(3.155 + 6.4, 1.0, true);
    REQUIRE(skip);
    CHECK(skip->tooth == -65);
    CHECK(l.cycles() == 4 + 63);
  }
}

TEST_CASE("tooth names: physical tooth and place in the run", "[passage_ledger]") {
  CHECK(tooth_name(0, 22) == "tooth 0 of 22 (the 1st to reach the pallet)");
  CHECK(tooth_name(-1, 22) == "tooth 1 of 22 (the 2nd to reach the pallet)");
  CHECK(tooth_name(-2, 22) == "tooth 2 of 22 (the 3rd to reach the pallet)");
  CHECK(tooth_name(-10, 22) == "tooth 10 of 22 (the 11th to reach the pallet)");
  CHECK(tooth_name(-11, 22) == "tooth 11 of 22 (the 12th to reach the pallet)");
  CHECK(tooth_name(-12, 22) == "tooth 12 of 22 (the 13th to reach the pallet)");
  CHECK(tooth_name(-20, 22) == "tooth 20 of 22 (the 21st to reach the pallet)");
  CHECK(tooth_name(-22, 22) == "tooth 0 of 22 (the 23rd to reach the pallet)");
  CHECK(tooth_name(-110, 22) == "tooth 0 of 22 (the 111th to reach the pallet)");
  CHECK(tooth_name(4, 22) == "tooth 18 of 22 (4 ahead of the starting tooth)");
}
