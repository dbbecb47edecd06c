// The outcomes of an optimizer's evaluations by (problem, x), and the objective that records them:
// the optimizer sees only opt::Evaluation, the reports need each evaluation's whole outcome.
#pragma once

#include <cstddef>
#include <map>
#include <mutex>
#include <utility>
#include <vector>

#include "commands/common/progress.h"
#include "optimizer/multistart.h"

namespace sadfor::app {

/// The outcome of every evaluation of a multistart by (problem, x), recorded from several threads,
/// so that history.csv and best.json can show each evaluation's scenarios; an x met twice is the
/// same deterministic outcome (the first one is kept).
template <class Outcome>
class OutcomeMemo {
 public:
  explicit OutcomeMemo(std::size_t problems) : by_problem_(problems) {}
  void record(std::size_t problem, const std::vector<double>& x, Outcome o) {
    std::lock_guard<std::mutex> lk(mutex_);
    by_problem_[problem].emplace(x, std::move(o));
  }
  bool contains(std::size_t problem, const std::vector<double>& x) const { return by_problem_[problem].count(x) > 0; }
  const Outcome& at(std::size_t problem, const std::vector<double>& x) const { return by_problem_[problem].at(x); }

 private:
  std::mutex mutex_;
  std::vector<std::map<std::vector<double>, Outcome>> by_problem_;
};

/// The function NLopt minimises for problem `problem`: evaluate(x) gives the outcome, which is
/// recorded in memo, counted on progress and mapped to the optimizer's Evaluation by to_evaluation.
template <class Outcome, class Evaluate, class ToEvaluation>
opt::EvaluateFn memoised_objective(std::size_t problem, Evaluate evaluate, ToEvaluation to_evaluation, OutcomeMemo<Outcome>& memo,
                                   Progress& progress) {
  return [problem, evaluate, to_evaluation, &memo, &progress](const std::vector<double>& x) {
    Outcome o = evaluate(x);
    const opt::Evaluation e = to_evaluation(o);
    memo.record(problem, x, std::move(o));
    progress.tick();
    return e;
  };
}

}  // namespace sadfor::app
