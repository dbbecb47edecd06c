// Tests of commands/common/outcome_memo: outcomes are kept per problem and point, the first one of
// a point met twice stays, and the memoised objective records, counts and maps each evaluation.
#include <catch2/catch.hpp>

#include <vector>

#include "commands/common/outcome_memo.h"

using namespace sadfor::app;

TEST_CASE("OutcomeMemo: per problem and x, the first outcome is kept") {
  OutcomeMemo<int> memo(2);
  memo.record(0, {1.0}, 10);
  memo.record(0, {1.0}, 11);
  memo.record(1, {1.0}, 20);
  CHECK(memo.at(0, {1.0}) == 10);
  CHECK(memo.at(1, {1.0}) == 20);
  CHECK_FALSE(memo.contains(0, {2.0}));
}

TEST_CASE("memoised_objective: records the outcome and returns its evaluation") {
  OutcomeMemo<double> memo(1);
  Progress progress("memo", 0, false);
  const sadfor::opt::EvaluateFn f = memoised_objective(
      0, [](const std::vector<double>& x) { return 2 * x[0]; },
      [](double o) {
        sadfor::opt::Evaluation e;
        e.objective = o + 1;
        return e;
      },
      memo, progress);
  CHECK(f({3.0}).objective == 7.0);
  CHECK(memo.at(0, {3.0}) == 6.0);
}
