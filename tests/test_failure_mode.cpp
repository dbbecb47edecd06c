// Tests of uq/failure_mode: every run status maps to the failure mode the safety rules give it
// (a runaway or a skip is early at any s, a stall is a dud and never early, a penetration is
// invalid), and the window's ends belong to the window.
#include <catch2/catch.hpp>

#include <string>

#include "uq/failure_mode.h"

using namespace sadfor;
using namespace sadfor::uq;

TEST_CASE("failure_mode: a regular arming is early below min, late beyond max, none inside") {
  const ArmingWindow w{30.4, 91.2};
  CHECK(failure_mode(RunStatus::Armed, 30.39, w) == FailureMode::Early);
  CHECK(failure_mode(RunStatus::Armed, 30.4, w) == FailureMode::None);
  CHECK(failure_mode(RunStatus::Armed, 60.0, w) == FailureMode::None);
  CHECK(failure_mode(RunStatus::Armed, 91.2, w) == FailureMode::None);
  CHECK(failure_mode(RunStatus::Armed, 91.21, w) == FailureMode::Late);
  const ArmingWindow open{30.4, std::nullopt};
  CHECK(failure_mode(RunStatus::Armed, 1e9, open) == FailureMode::None);
}

TEST_CASE("failure_mode: the escapement failing is early at any s, beyond the maximum too") {
  const ArmingWindow w{30.4, 91.2};
  for (double s : {1.0, 50.0, 500.0}) {
    CHECK(failure_mode(RunStatus::Runaway, s, w) == FailureMode::Early);
    CHECK(failure_mode(RunStatus::ToothSkip, s, w) == FailureMode::Early);
  }
}

TEST_CASE("failure_mode: a run that never arms is a dud, never early, whatever its end time") {
  const ArmingWindow w{30.4, 91.2};
  for (RunStatus st : {RunStatus::Stalled, RunStatus::Jam, RunStatus::EventLimit, RunStatus::TimeLimit}) {
    CHECK(failure_mode(st, 0.0, w) == FailureMode::Dud);
    CHECK(failure_mode(st, 10.0, w) == FailureMode::Dud);
  }
  CHECK(failure_mode(RunStatus::Penetration, 10.0, w) == FailureMode::Invalid);
}

TEST_CASE("failure_mode: every status is classified and named") {
  const ArmingWindow w{30.4, 91.2};
  for (RunStatus st : kAllRunStatuses) {
    const FailureMode m = failure_mode(st, 50.0, w);
    CHECK(std::string(to_string(m)) != "unknown");
    CHECK(is_failure(m) == (st != RunStatus::Armed));
  }
  CHECK(std::string(to_string(FailureMode::Early)) == "early");
  CHECK(std::string(to_string(FailureMode::Dud)) == "dud");
}
