#include "optimizer/nsga2.h"

#include <charconv>
#include <cmath>
#include <stdexcept>
#include <string>

#include <pagmo/algorithm.hpp>
#include <pagmo/algorithms/nsga2.hpp>
#include <pagmo/bfe.hpp>
#include <pagmo/population.hpp>
#include <pagmo/problem.hpp>
#include <pagmo/threading.hpp>
#include <pagmo/types.hpp>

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

}  // namespace

void check_nsga2_settings(const Nsga2Settings& s) {
  // The value as the file gave it: an integer setting as an integer, a real one in the shortest
  // form that reads back to the same double (as io/text_format's shortest; "%f" would show 10 as
  // "10.000000" and 1e-7 as "0.000000").
  auto bad = [](const std::string& k, const std::string& value, const std::string& rule) {
    throw std::invalid_argument("nsga2." + k + ": value " + value + ": " + rule);
  };
  auto real = [](double v) {
    char buf[32];
    const auto res = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, res.ptr);
  };
  if (s.population < 8 || s.population % 4 != 0 || s.population > 10000)
    bad("population", std::to_string(s.population), "must be a multiple of 4 from 8 to 10000");
  if (s.generations < 1 || s.generations > 10000) bad("generations", std::to_string(s.generations), "must be an integer from 1 to 10000");
  if (!(s.crossover >= 0 && s.crossover < 1)) bad("crossover", real(s.crossover), "must be in [0, 1)");
  if (!(s.eta_c >= 1 && s.eta_c < 100)) bad("eta_c", real(s.eta_c), "must be in [1, 100)");
  if (!(s.mutation >= 0 && s.mutation <= 1)) bad("mutation", real(s.mutation), "must be in [0, 1] (0: 1 / dimension)");
  if (!(s.eta_m >= 1 && s.eta_m < 100)) bad("eta_m", real(s.eta_m), "must be in [1, 100)");
}

std::size_t nsga2(const std::vector<double>& lower, const std::vector<double>& upper, std::size_t n_objectives,
                  const std::vector<double>& penalty, const MooBatchFn& batch, const Nsga2Settings& s) {
  check_nsga2_settings(s);
  if (lower.empty() || lower.size() != upper.size()) throw std::invalid_argument("nsga2: bounds of unequal or zero size");
  for (std::size_t i = 0; i < lower.size(); ++i)
    if (!(upper[i] > lower[i]) || !std::isfinite(lower[i]) || !std::isfinite(upper[i]))
      throw std::invalid_argument("nsga2: bounds must be finite with lower < upper");
  if (n_objectives < 2 || penalty.size() != n_objectives) throw std::invalid_argument("nsga2: two or more objectives, one penalty each");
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

}  // namespace sadfor::opt
