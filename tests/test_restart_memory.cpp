// Tests of core/hybrid/restart_memory.h: the first step of a segment after an impact or a train
// stop is the proposal the last segment of the same class and surface ended with.
#include <catch2/catch.hpp>

#include <vector>

#include "core/hybrid/restart_memory.h"

using namespace sadfor;
using namespace sadfor::hybrid;

namespace {
constexpr Surface kSurfaces[] = {Surface::Entrance, Surface::Exit, Surface::EntranceEnd, Surface::ExitEnd};
constexpr SegmentClass kPerSurface[] = {SegmentClass::ImpactThenCoupled, SegmentClass::ImpactThenFree,
                                        SegmentClass::TrainStopCoupled};
}  // namespace

TEST_CASE("restart memory: nothing known at first, then the last proposal of the same class", "[restart_memory]") {
  RestartMemory r;
  CHECK(r.begin(SegmentClass::ImpactThenCoupled, Surface::Exit) == 0);
  r.end(0.25);
  CHECK(r.begin(SegmentClass::ImpactThenCoupled, Surface::Entrance) == 0);  // another surface
  r.end(0.5);
  CHECK(r.begin(SegmentClass::ImpactThenFree, Surface::Exit) == 0);  // another class
  r.end(0.125);
  CHECK(r.begin(SegmentClass::ImpactThenCoupled, Surface::Exit) == 0.25);
  r.end(0.375);
  CHECK(r.begin(SegmentClass::ImpactThenCoupled, Surface::Exit) == 0.375);  // the latest one
  r.end(0.375);
  CHECK(r.begin(SegmentClass::ImpactThenCoupled, Surface::Entrance) == 0.5);
  r.end(0.5);
  CHECK(r.begin(SegmentClass::ImpactThenFree, Surface::Exit) == 0.125);
}

TEST_CASE("restart memory: a segment without a class records nothing", "[restart_memory]") {
  RestartMemory r;
  r.begin(SegmentClass::TrainStopCoupled, Surface::Entrance);
  r.end(0.75);
  r.end(9.0);  // the segment after it has no class
  r.end(8.0);
  CHECK(r.begin(SegmentClass::TrainStopCoupled, Surface::Entrance) == 0.75);
}

TEST_CASE("restart memory: the free train stop is one class, the others one per surface", "[restart_memory]") {
  RestartMemory r;
  r.begin(SegmentClass::TrainStopFree, Surface::Entrance);
  r.end(0.0625);
  for (Surface s : kSurfaces) {
    CHECK(r.begin(SegmentClass::TrainStopFree, s) == 0.0625);
    r.end(0.0625);
  }
  // Thirteen distinct slots: each keeps its own value.
  double v = 1;
  for (SegmentClass c : kPerSurface)
    for (Surface s : kSurfaces) {
      r.begin(c, s);
      r.end(v++);
    }
  v = 1;
  for (SegmentClass c : kPerSurface)
    for (Surface s : kSurfaces) {
      CHECK(r.begin(c, s) == v);
      r.end(v++);
    }
  CHECK(r.begin(SegmentClass::TrainStopFree, Surface::Exit) == 0.0625);
}
