// The pagmo module (libsadfor_pagmo.so): pagmo2's NSGA-II and hypervolume behind PagmoApi
// (optimizer/pagmo_api.h). The arguments were checked by optimizer/nsga2.cpp and
// optimizer/hypervolume.cpp before they get here.
#include <stdexcept>

#include <pagmo/algorithm.hpp>
#include <pagmo/algorithms/nsga2.hpp>
#include <pagmo/bfe.hpp>
#include <pagmo/population.hpp>
#include <pagmo/problem.hpp>
#include <pagmo/threading.hpp>
#include <pagmo/types.hpp>
#include <pagmo/utils/hypervolume.hpp>

#include "optimizer/pagmo_api.h"

namespace sadfor::opt {

namespace {

/// What the pagmo wrappers share: bounds, objective count, penalty and the caller's batch function.
struct Context {
  std::vector<double> lower, upper, penalty;
  std::size_t n_objectives = 0;
  const MooBatchFn* batch = nullptr;

  pagmo::vector_double fitness_of(const MooEvaluation& e) const {
    if (e.objectives.size() != n_objectives) throw std::runtime_error("nsga2: a batch returned the wrong number of objectives");
    if (!(e.violation > 0)) return e.objectives;
    pagmo::vector_double f(n_objectives);
    for (std::size_t k = 0; k < n_objectives; ++k) f[k] = penalty[k] + e.violation;
    return f;
  }
};

// pagmo's user-defined problem: default-constructible, so it holds a pointer to the context that
// outlives the run.
struct Udp {
  const Context* c = nullptr;
  pagmo::vector_double fitness(const pagmo::vector_double& x) const { return c->fitness_of((*c->batch)({x}).at(0)); }
  std::pair<pagmo::vector_double, pagmo::vector_double> get_bounds() const { return {c->lower, c->upper}; }
  pagmo::vector_double::size_type get_nobj() const { return c->n_objectives; }
  pagmo::thread_safety get_thread_safety() const { return pagmo::thread_safety::none; }
};

// pagmo's user-defined batch fitness evaluator: hands the whole population to the caller's batch.
struct Bfe {
  const Context* c = nullptr;
  pagmo::vector_double operator()(const pagmo::problem& p, const pagmo::vector_double& dvs) const {
    const std::size_t n = p.get_nx();
    std::vector<std::vector<double>> xs;
    for (std::size_t i = 0; i + n <= dvs.size(); i += n) xs.emplace_back(dvs.begin() + static_cast<std::ptrdiff_t>(i),
                                                                         dvs.begin() + static_cast<std::ptrdiff_t>(i + n));
    const std::vector<MooEvaluation> es = (*c->batch)(xs);
    if (es.size() != xs.size()) throw std::runtime_error("nsga2: a batch returned the wrong number of points");
    pagmo::vector_double out;
    for (const MooEvaluation& e : es) {
      const pagmo::vector_double f = c->fitness_of(e);
      out.insert(out.end(), f.begin(), f.end());
    }
    return out;
  }
};

std::size_t run_nsga2(const std::vector<double>& lower, const std::vector<double>& upper, std::size_t n_objectives,
                      const std::vector<double>& penalty, const MooBatchFn& batch, const Nsga2Settings& s) {
  Context c{lower, upper, penalty, n_objectives, &batch};
  const pagmo::problem prob{Udp{&c}};
  const pagmo::bfe bfe{Bfe{&c}};
  // The population's random generator and the algorithm's are seeded apart from one seed.
  pagmo::population pop{prob, bfe, s.population, s.seed};
  const double m = s.mutation > 0 ? s.mutation : 1.0 / static_cast<double>(lower.size());
  pagmo::nsga2 uda{s.generations, s.crossover, s.eta_c, m, s.eta_m, s.seed + 1u};
  uda.set_bfe(bfe);
  pagmo::algorithm algo{uda};
  pop = algo.evolve(pop);
  return static_cast<std::size_t>(s.population) * (1 + s.generations);
}

double run_hypervolume(const std::vector<std::vector<double>>& points, const std::vector<double>& reference) {
  return pagmo::hypervolume(points, true).compute(reference);
}

constexpr PagmoApi kApi{kPagmoApiVersion, &run_nsga2, &run_hypervolume};

}  // namespace

}  // namespace sadfor::opt

extern "C" __attribute__((visibility("default"))) const sadfor::opt::PagmoApi* sadfor_pagmo_api() { return &sadfor::opt::kApi; }
