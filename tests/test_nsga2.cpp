// Tests of optimizer/nsga2 on ZDT1 (Zitzler, Deb, Thiele 2000) in two variables, whose front
// f2 = 1 - sqrt(f1) (x2 = 0) and its hypervolume are known in closed form: the run approaches the
// front, hands whole populations to the batch, depends on the seed only, and keeps the infeasible
// points behind the feasible ones.
#include <catch2/catch.hpp>

#include <cmath>

#include "optimizer/hypervolume.h"
#include "optimizer/nsga2.h"
#include "optimizer/pareto.h"
#include "optimizer/sampling.h"

using namespace sadfor::opt;

namespace {

std::vector<double> zdt1(const std::vector<double>& x) {
  const double g = 1 + 9 * x[1];
  return {x[0], g * (1 - std::sqrt(x[0] / g))};
}

struct Recorder {
  std::vector<std::vector<double>> xs, fs;
  std::vector<std::size_t> batch_sizes;
  double min_x0 = 0;  ///< constraint x0 >= min_x0
  MooBatchFn fn() {
    return [this](const std::vector<std::vector<double>>& batch) {
      batch_sizes.push_back(batch.size());
      std::vector<MooEvaluation> out;
      for (const auto& x : batch) {
        xs.push_back(x);
        fs.push_back(zdt1(x));
        out.push_back({fs.back(), std::max(0.0, min_x0 - x[0])});
      }
      return out;
    };
  }
  double front_hypervolume() const {
    std::vector<std::vector<double>> feasible;
    for (std::size_t i = 0; i < xs.size(); ++i)
      if (xs[i][0] >= min_x0) feasible.push_back(fs[i]);
    std::vector<std::vector<double>> front;
    for (std::size_t i : non_dominated(feasible, {Sense::Minimize, Sense::Minimize})) front.push_back(feasible[i]);
    return hypervolume(front, {1.1, 1.1});
  }
};

}  // namespace

TEST_CASE("nsga2: on ZDT1 the front approaches the true one and beats a Sobol sample of the same size") {
  Nsga2Settings s;
  s.population = 32;
  s.generations = 40;
  Recorder r;
  const std::size_t n = nsga2({0, 0}, {1, 1}, 2, {10, 10}, r.fn(), s);
  CHECK(n == 32 * 41);
  CHECK(r.xs.size() == n);
  for (std::size_t b : r.batch_sizes) CHECK(b == 32);  // one batch per generation, none point by point
  // The true front's hypervolume at (1.1, 1.1): int_0^1 (0.1 + sqrt f1) df1 + 0.1 * 1.1 = 0.1 + 2/3 + 0.11.
  const double exact = 0.1 + 2.0 / 3.0 + 0.11;
  const double hv = r.front_hypervolume();
  INFO("NSGA-II hypervolume " << hv << " of " << exact);
  CHECK(hv <= exact + 1e-12);
  CHECK(hv >= 0.97 * exact);
  Recorder sample;
  std::vector<MooEvaluation> unused = sample.fn()(sobol(n, 2, 0, 1));
  INFO("Sobol hypervolume " << sample.front_hypervolume());
  CHECK(hv > sample.front_hypervolume());
}

TEST_CASE("nsga2: the same seed gives the same run - constraint violators stay behind the feasible points") {
  Nsga2Settings s;
  s.population = 16;
  s.generations = 10;
  s.seed = 7;
  Recorder a, b, c;
  a.min_x0 = b.min_x0 = c.min_x0 = 0.5;
  nsga2({0, 0}, {1, 1}, 2, {10, 10}, a.fn(), s);
  nsga2({0, 0}, {1, 1}, 2, {10, 10}, b.fn(), s);
  CHECK(a.xs == b.xs);
  s.seed = 8;
  nsga2({0, 0}, {1, 1}, 2, {10, 10}, c.fn(), s);
  CHECK(a.xs != c.xs);
  // The offspring of the last five generations are mostly feasible: the penalty drives the search
  // there, against f1 = x0, which alone would pull it to x0 = 0 (a uniform sample is half feasible).
  // Over seeds 1-60 this count is 66-80 of 80; one generation alone (16 points) is too few to test.
  std::size_t feasible_late = 0;
  for (std::size_t i = a.xs.size() - 5 * 16; i < a.xs.size(); ++i) feasible_late += a.xs[i][0] >= 0.5;
  CHECK(feasible_late >= 60);
  Nsga2Settings bad;
  bad.population = 10;
  CHECK_THROWS_WITH(check_nsga2_settings(bad), Catch::Contains("nsga2.population"));
}

TEST_CASE("nsga2: a bad setting is named with its value as given: integers as integers, reals in shortest form") {
  auto message = [](const Nsga2Settings& s) {
    try {
      check_nsga2_settings(s);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  Nsga2Settings s;
  s.population = 10;
  CHECK(message(s) == "nsga2.population: value 10: must be a multiple of 4 from 8 to 10000");
  s = Nsga2Settings{};
  s.generations = 0;
  CHECK(message(s) == "nsga2.generations: value 0: must be an integer from 1 to 10000");
  s = Nsga2Settings{};
  s.eta_c = 1e-7;
  CHECK(message(s) == "nsga2.eta_c: value 1e-07: must be in [1, 100)");
  s = Nsga2Settings{};
  s.crossover = 1.5;
  CHECK(message(s) == "nsga2.crossover: value 1.5: must be in [0, 1)");
  CHECK(message(Nsga2Settings{}) == "accepted");
}
