// NSGA-II (pagmo2's nsga2) over a box, with every generation's population evaluated as one batch by
// the caller (the app hands each batch to the TBB evaluator, optimizer/evaluator). pagmo's own
// threading is not used, so the outcome depends on the seed only, never on the thread count: the
// algorithm is deterministic for a given seed and given fitness values, and each batch's values do
// not depend on how its evaluations were spread over threads.
//
// NSGA-II handles no constraints; a point that breaks one gets the penalised objectives
// f_k = penalty_k + violation (penalty_k a value worse than any feasible point's objective k), so
// every feasible point dominates every infeasible one and infeasible points are ranked by their
// violation (the constrained-domination idea of Deb et al. 2002 with a finite penalty).
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

namespace sadfor::opt {

/// The objectives (all minimised) and the constraint violation (>= 0; 0 = feasible) of one point.
struct MooEvaluation {
  std::vector<double> objectives;
  double violation = 0;
};

/// Evaluates a batch of points; the result has one entry per point, in order.
using MooBatchFn = std::function<std::vector<MooEvaluation>(const std::vector<std::vector<double>>&)>;

struct Nsga2Settings {
  unsigned population = 32;  ///< a multiple of 4, at least 8 (pagmo's rule)
  unsigned generations = 7;  ///< evaluations = population * (1 + generations)
  double crossover = 0.95, eta_c = 10.0;  ///< simulated binary crossover: probability, distribution index
  double mutation = 0.0;                  ///< polynomial mutation probability per variable; 0 = 1 / dimension
  double eta_m = 20.0;                    ///< its distribution index
  std::uint32_t seed = 1;
};

/// Throws std::invalid_argument (the setting, its value, the rule) unless the settings are usable.
void check_nsga2_settings(const Nsga2Settings& s);

/// Runs NSGA-II inside [lower, upper] with n_objectives objectives. penalty has one value per
/// objective (see above). Returns the number of points evaluated (population * (1 + generations));
/// every point is handed to batch exactly once, so the caller's record of the batches is the run's
/// history. Throws std::invalid_argument for bad bounds or settings.
std::size_t nsga2(const std::vector<double>& lower, const std::vector<double>& upper, std::size_t n_objectives,
                  const std::vector<double>& penalty, const MooBatchFn& batch, const Nsga2Settings& s);

}  // namespace sadfor::opt
