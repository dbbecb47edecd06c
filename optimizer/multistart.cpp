#include "optimizer/multistart.h"

#include "optimizer/evaluator.h"
#include "optimizer/sampling.h"

namespace sadfor::opt {

std::vector<std::vector<double>> start_points(const BoxProblem& p, int starts, std::uint64_t seed, std::size_t problem_index) {
  const std::size_t n = p.lower.size();
  std::vector<std::vector<double>> pts;
  std::vector<double> centre(n);
  for (std::size_t i = 0; i < n; ++i) centre[i] = 0.5 * (p.lower[i] + p.upper[i]);
  pts.push_back(centre);
  if (starts > 1) {
    // A distinct stream per problem, so adding a variant does not move the others' starts.
    const auto unit = latin_hypercube(static_cast<std::size_t>(starts - 1), n, seed + 0x9E3779B97F4A7C15ull * (problem_index + 1));
    for (const auto& u : unit) {
      std::vector<double> x(n);
      for (std::size_t i = 0; i < n; ++i) x[i] = scale(u[i], p.lower[i], p.upper[i]);
      pts.push_back(x);
    }
  }
  return pts;
}

std::vector<StartResult> plan_starts(const std::vector<BoxProblem>& problems, const MultistartSettings& s) {
  std::vector<StartResult> out;
  for (std::size_t p = 0; p < problems.size(); ++p) {
    const auto pts = start_points(problems[p], s.starts, s.seed, p);
    for (std::size_t k = 0; k < pts.size(); ++k) out.push_back({p, k, pts[k], {}, false});
  }
  return out;
}

void run_start(const EvaluateFn& f, const BoxProblem& p, StartResult& r, const MultistartSettings& s) {
  NloptSettings ns = s.nlopt;
  ns.cancel = s.cancel;
  // One seed per (problem, start) from the study seed, so each run is reproducible on its own.
  ns.random_seed = static_cast<unsigned long>(s.seed * 1000003ull + r.problem * 7919ull + r.start + 1);
  r.run = minimize(f, p.n_constraints, p.lower, p.upper, r.x0, ns);
  r.ran = true;
}

std::vector<StartResult> multistart(const std::vector<BoxProblem>& problems, const MultistartSettings& s) {
  std::vector<StartResult> out = plan_starts(problems, s);
  EvaluatorOptions eo;
  eo.threads = s.threads;
  eo.cancel = s.cancel;
  for_each_index(out.size(), eo, [&](std::size_t i) {
    const BoxProblem& p = problems[out[i].problem];
    run_start(p.f, p, out[i], s);
  });
  return out;
}

std::size_t best_start(const std::vector<StartResult>& results) {
  std::size_t best = results.size();
  for (std::size_t i = 0; i < results.size(); ++i) {
    const StartResult& r = results[i];
    if (!r.ran || r.run.best_x.empty()) continue;
    if (best == results.size()) {
      best = i;
      continue;
    }
    if (better(r.run.best, results[best].run.best)) best = i;
  }
  return best;
}

}  // namespace sadfor::opt
