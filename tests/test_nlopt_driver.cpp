// Tests of optimizer/nlopt_driver on smooth analytic problems with known constrained optima, and of
// its checks of algorithm/constraint combinations and its return-code reporting.
#include <catch2/catch.hpp>

#include <cmath>
#include <stdexcept>

#include "optimizer/nlopt_driver.h"

#include <nlopt.h>

using namespace sadfor::opt;

namespace {

/// min (x-1)^2 + (y-2)^2  s.t.  x + y <= 2,  x, y in [-5, 5]. The unconstrained minimum (1, 2)
/// violates the constraint; the optimum is its projection on x + y = 2: (0.5, 1.5), f = 0.5.
struct Projection {
  std::pair<std::vector<double>, std::vector<double>> bounds() const { return {{-5, -5}, {5, 5}}; }
  std::size_t constraint_count() const { return 1; }
  Evaluation evaluate_for_optimizer(const std::vector<double>& x) const {
    return {(x[0] - 1) * (x[0] - 1) + (x[1] - 2) * (x[1] - 2), {x[0] + x[1] - 2}};
  }
};

/// Rosenbrock inside the disc x^2 + y^2 <= 2: the optimum (1, 1) lies on the boundary, f = 0.
struct RosenbrockDisc {
  std::pair<std::vector<double>, std::vector<double>> bounds() const { return {{-1.5, -1.5}, {1.5, 1.5}}; }
  std::size_t constraint_count() const { return 1; }
  Evaluation evaluate_for_optimizer(const std::vector<double>& x) const {
    const double a = 1 - x[0], b = x[1] - x[0] * x[0];
    return {a * a + 100 * b * b, {x[0] * x[0] + x[1] * x[1] - 2}};
  }
};

}  // namespace

TEST_CASE("nlopt driver: COBYLA finds the projection optimum and respects the constraint") {
  NloptSettings s;
  s.max_evaluations = 500;
  s.xtol_rel = 1e-8;
  check_settings(s, 1);
  const NloptRun r = minimize_problem(Projection{}, {-3, 4}, s);
  INFO(r.code_name << " " << r.message);
  CHECK(r.success);
  CHECK(r.best_x[0] == Approx(0.5).margin(1e-4));
  CHECK(r.best_x[1] == Approx(1.5).margin(1e-4));
  CHECK(r.best.objective == Approx(0.5).margin(1e-6));
  CHECK(r.best.violation() == 0.0);  // the reported best point is feasible, not merely within tol
  CHECK(r.history.size() <= 500);
  CHECK(!r.history.empty());
}

TEST_CASE("nlopt driver: AUGLAG around BOBYQA and SBPLX on Rosenbrock in a disc") {
  for (const char* local : {"LN_BOBYQA", "LN_SBPLX"}) {
    NloptSettings s;
    s.algorithm = "AUGLAG";
    s.local_algorithm = local;
    s.max_evaluations = 20000;
    s.xtol_rel = 1e-9;
    s.constraint_tol = 1e-9;
    check_settings(s, 1);
    const NloptRun r = minimize_problem(RosenbrockDisc{}, {-1.2, 1.0}, s);
    INFO(local << ": " << r.code_name << " " << r.message << " x = " << r.best_x[0] << ", " << r.best_x[1]);
    CHECK(r.success);
    CHECK(r.best_x[0] == Approx(1.0).margin(2e-3));
    CHECK(r.best_x[1] == Approx(1.0).margin(4e-3));
    CHECK(r.best.constraints[0] <= 1e-6);
  }
}

TEST_CASE("nlopt driver: settings that cannot work are rejected before running") {
  NloptSettings s;
  s.algorithm = "LN_BOBYQA";  // no constraint support of its own
  CHECK_THROWS_WITH(check_settings(s, 1), Catch::Contains("optimizer.algorithm") && Catch::Contains("inequality"));
  CHECK_NOTHROW(check_settings(s, 0));
  s.algorithm = "LD_MMA";  // needs gradients
  CHECK_THROWS_WITH(check_settings(s, 1), Catch::Contains("gradients"));
  s.algorithm = "AUGLAG";
  CHECK_THROWS_WITH(check_settings(s, 1), Catch::Contains("optimizer.local_algorithm"));
  s.local_algorithm = "LD_LBFGS";
  CHECK_THROWS_WITH(check_settings(s, 1), Catch::Contains("optimizer.local_algorithm"));
  s = NloptSettings{};
  s.algorithm = "NO_SUCH";
  CHECK_THROWS_WITH(check_settings(s, 1), Catch::Contains("not an NLopt algorithm"));
  s = NloptSettings{};
  s.local_algorithm = "LN_BOBYQA";  // only meaningful under AUGLAG
  CHECK_THROWS_AS(check_settings(s, 1), std::invalid_argument);
  s = NloptSettings{};
  s.max_evaluations = 0;
  CHECK_THROWS_WITH(check_settings(s, 1), Catch::Contains("optimizer.max_evaluations"));
  s = NloptSettings{};
  s.initial_step_fraction = 0;
  CHECK_THROWS_WITH(check_settings(s, 1), Catch::Contains("optimizer.initial_step_fraction"));
}

TEST_CASE("nlopt driver: return codes are named and ROUNDOFF_LIMITED counts as success") {
  CHECK(result_name(-4) == "ROUNDOFF_LIMITED");
  CHECK(result_name(4) == "XTOL_REACHED");
  CHECK(result_name(5) == "MAXEVAL_REACHED");
  CHECK(result_is_success(-4));
  CHECK(result_is_success(5));
  CHECK_FALSE(result_is_success(-1));
  CHECK_FALSE(result_is_success(-5));
  // A run stopped by its evaluation budget still reports its best point and code.
  NloptSettings s;
  s.max_evaluations = 7;
  const NloptRun r = minimize_problem(Projection{}, {-3, 4}, s);
  CHECK(r.code_name == "MAXEVAL_REACHED");
  CHECK(r.history.size() == 7);
  CHECK(r.best_x.size() == 2);
}

TEST_CASE("nlopt driver: an infeasible problem reports its least-violating point") {
  // x >= 3 inside [0, 2]: never feasible; the best point is the one closest to feasibility.
  NloptSettings s;
  s.max_evaluations = 200;
  const NloptRun r = minimize([](const std::vector<double>& x) { return Evaluation{x[0], {3 - x[0]}}; }, 1, {0}, {2}, {1}, s);
  CHECK(r.best.violation() > 0);
  CHECK(r.best_x[0] == Approx(2.0).margin(1e-3));
  CHECK(better(Evaluation{5, {0}}, Evaluation{1, {0.1}}));   // feasible beats infeasible
  CHECK(better(Evaluation{1, {-1}}, Evaluation{2, {0}}));    // then objective
  CHECK_FALSE(better(Evaluation{1, {0}}, Evaluation{1, {0}}));  // ties keep the earlier
}

TEST_CASE("nlopt driver: non-finite or empty bounds are refused before NLopt starts") {
  NloptSettings s;
  int calls = 0;
  const EvaluateFn f = [&calls](const std::vector<double>& x) {
    ++calls;
    return Evaluation{x[0] * x[0], {}};
  };
  for (const double hi : {double(INFINITY), double(NAN), -1.0}) {
    const NloptRun r = minimize(f, 0, {0.0}, {hi}, {0.5}, s);
    CHECK(r.code == NLOPT_INVALID_ARGS);
    CHECK_FALSE(r.success);
    CHECK(r.message.find("finite") != std::string::npos);
  }
  CHECK(calls == 0);
  s.max_seconds = 0;
  CHECK_THROWS_AS(check_settings(s, 0), std::invalid_argument);
}

// An evaluation that throws (the evaluation log cannot be written: a full disk) must end the run
// with that exception, not as an NLopt failure whose partial result then looks like an optimum.
TEST_CASE("nlopt driver: an exception from an evaluation stops the run and is rethrown as it was") {
  struct LogFull : std::runtime_error {
    using std::runtime_error::runtime_error;
  };
  for (const char* algorithm : {"LN_COBYLA", "LN_BOBYQA"}) {
    NloptSettings s;
    s.algorithm = algorithm;
    s.max_evaluations = 200;
    int calls = 0;
    const EvaluateFn f = [&calls](const std::vector<double>& x) -> Evaluation {
      if (++calls == 5) throw LogFull("evaluations.log: File too large");
      return {(x[0] - 1) * (x[0] - 1) + (x[1] - 2) * (x[1] - 2), {}};
    };
    INFO(algorithm);
    CHECK_THROWS_AS(minimize(f, 0, {-5, -5}, {5, 5}, {-3, 4}, s), LogFull);
    CHECK(calls == 5);  // stopped at once: no evaluation after the failing one
  }
}
