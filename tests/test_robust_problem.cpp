// Tests of optimizer/robust_problem: the objective and constraints follow their definitions from
// the scenario outcomes, a design that cannot be built is infeasible without throwing, and the
// evaluation is pure (the same x gives the same numbers).
#include <catch2/catch.hpp>

#include <cmath>

#include "optimizer/robust_problem.h"

using namespace sadfor;
using namespace sadfor::opt;

namespace {

RobustSpec spec_76mm() {
  RobustSpec s;
  s.base.model.rel_tol = 1e-6;
  s.base.model.stop_on_tooth_skip = false;
  LaunchConditions lo{7000, 222, 76};
  LaunchConditions hi{21440, 680, 76};
  s.scenarios = {{"min", lo, 0.0}, {"max", hi, 0.0}};
  s.caliber_mm = 76;
  s.margin_m = 3.0;
  s.target_distance_m = 38.0;
  s.max_force_N = 2.0;
  return s;
}

}  // namespace

TEST_CASE("robust problem: spec validation names the field") {
  RobustSpec s = spec_76mm();
  s.target_distance_m = 20;  // below 400 calibres + margin
  CHECK_THROWS_WITH(RobustPalletProblem(s), Catch::Contains("target_distance_m"));
  s = spec_76mm();
  s.max_force_N = 0;
  CHECK_THROWS_WITH(RobustPalletProblem(s), Catch::Contains("max_force_N"));
  s = spec_76mm();
  s.upper[1] = s.lower[1];
  CHECK_THROWS_WITH(RobustPalletProblem(s), Catch::Contains("lambda_deg"));
  s = spec_76mm();
  s.scenarios.clear();
  CHECK_THROWS_AS(RobustPalletProblem(s), std::invalid_argument);
  CHECK(spec_76mm().required_distance_m() == Approx(33.4));
}

TEST_CASE("robust problem: objective and constraints from the scenario outcomes") {
  const RobustPalletProblem p(spec_76mm());
  const std::vector<double> x = {4.25, 94.574, 2.30};
  const RobustOutcome o = p.evaluate(x);
  REQUIRE(o.scenarios.size() == 2);
  double smin = 1e9, smax = 0, fmax = 0, dev = 0;
  for (const ScenarioOutcome& so : o.scenarios) {
    REQUIRE(so.armed());
    // s = v0 * t for each launch case
    CHECK(so.safety_distance_m > 30);
    smin = std::min(smin, so.safety_distance_m);
    smax = std::max(smax, so.safety_distance_m);
    fmax = std::max(fmax, so.max_Pn_N);
    CHECK(so.peak_force_N == so.max_Pn_N);  // force measure Pn by default
    dev = std::max(dev, std::abs(so.safety_distance_m - 38.0) / 38.0);
  }
  // Spin invariance: the same gun (same twist) arms at the same distance in both launch cases.
  CHECK(o.scenarios[0].revolutions_to_arm == Approx(o.scenarios[1].revolutions_to_arm).epsilon(1e-6));
  CHECK(o.s_min_m == smin);
  CHECK(o.s_max_m == smax);
  CHECK(o.peak_force_N == fmax);
  CHECK(o.objective == Approx(dev));
  REQUIRE(o.constraints.size() == 3);
  CHECK(o.constraints[0] == Approx((33.4 - smin) / 33.4));
  CHECK(o.constraints[1] == Approx((fmax - 2.0) / 2.0));
  CHECK(o.constraints[2] == 0.0);
  CHECK(o.feasible() == (o.constraints[0] <= 0 && o.constraints[1] <= 0));
  // Pure: the same x again gives the same numbers.
  const RobustOutcome again = p.evaluate(x);
  CHECK(again.objective == o.objective);
  CHECK(again.constraints == o.constraints);
  // Each scenario carries its run's regulation margin (docs/model.md 9.7), the simulate result's.
  for (std::size_t k = 0; k < o.scenarios.size(); ++k) {
    const SimulationResult r = simulate(p.input_for(x, k));
    REQUIRE(r.engagement_margin_mm.has_value());
    CHECK(o.scenarios[k].engagement_margin_mm == r.engagement_margin_mm);
    CHECK(o.scenarios[k].double_contact_clearance_mm == r.double_contact_clearance_mm);
  }
  // The inputs carry x and the constructed pallet.
  const SimulationInput in = p.input_for(x, 1);
  CHECK(in.design.b_mm == 4.25);
  CHECK_FALSE(in.design.has_pallet_angles);
  CHECK(in.launch.spin_rpm == 21440);
}

TEST_CASE("robust problem: a geometry that fails validation is infeasible, not an exception") {
  RobustSpec s = spec_76mm();
  s.lower = {1.0, 92.0, 2.25};  // b far too small: the wheel cannot reach the pallet
  const RobustPalletProblem p(s);
  const RobustOutcome o = p.evaluate({1.0, 94.0, 2.3});
  CHECK(o.not_armed == 2);
  CHECK_FALSE(o.scenarios[0].valid);
  CHECK_FALSE(o.scenarios[0].message.empty());
  CHECK(o.constraints[0] == Approx(1.0));  // no safety distance at all
  CHECK(o.constraints[2] == Approx(1.0));
  CHECK(o.objective == Approx(2.0));
  CHECK_FALSE(o.feasible());
  ForceMeasure m;
  CHECK(parse_force_measure("largest", m));
  CHECK(m == ForceMeasure::Largest);
  CHECK_FALSE(parse_force_measure("pn", m));
}

TEST_CASE("robust problem: the window's upper end is a constraint of its own, reported with its value and limit") {
  RobustSpec s = spec_76mm();
  const RobustPalletProblem open(s);
  CHECK(open.constraint_names() == std::vector<std::string>{"min_distance", "force", "not_armed"});
  s.max_calibers = 480;  // 36.48 m
  s.target_distance_m = 35;
  const RobustPalletProblem p(s);
  REQUIRE(p.constraint_names() == std::vector<std::string>{"min_distance", "max_distance", "force", "not_armed"});
  const std::vector<double> x{4.25, 94.0, 2.3};
  const RobustOutcome a = open.evaluate(x), o = p.evaluate(x);
  REQUIRE(o.not_armed == 0);
  REQUIRE(o.constraints.size() == 4);
  // The other constraints are unchanged by the window's upper end.
  CHECK(o.constraints[0] == a.constraints[0]);
  CHECK(o.constraints[2] == a.constraints[1]);
  CHECK(o.constraints[3] == a.constraints[2]);
  const double allowed = 480 * 0.076;
  CHECK(o.constraints[1] == Approx((o.s_max_m - allowed) / allowed));
  const std::vector<ConstraintValue> cv = p.constraint_values(o);
  REQUIRE(cv.size() == 4);
  CHECK(cv[1].name == "max_distance");
  CHECK(cv[1].value == o.s_max_m);
  CHECK(cv[1].limit == Approx(allowed));
  CHECK(cv[1].satisfied() == (o.s_max_m <= allowed));
  // The active constraint is the one nearest to (or furthest past) its limit; not_armed only when violated.
  std::string expect = "min_distance";
  double worst = o.constraints[0];
  if (o.constraints[1] > worst) expect = "max_distance", worst = o.constraints[1];
  if (o.constraints[2] > worst) expect = "force";
  CHECK(RobustPalletProblem::active_constraint(cv) == expect);
  CHECK(o.feasible() == (o.s_min_m >= 33.4 && o.s_max_m <= allowed && o.peak_force_N <= 2.0));
  s.max_calibers = 400;  // the window would be empty
  CHECK_THROWS_WITH(RobustPalletProblem(s), Catch::Contains("requirement.max_calibers"));
}

TEST_CASE("robust problem: undeclared design variables keep base's value") {
  RobustSpec s = spec_76mm();
  s.base.design.L_prime_mm = 2.3;
  s.base.design.lambda_deg = 93.5;
  s.variables = {"b_mm"};
  s.lower = {4.15};
  s.upper = {4.3};
  const RobustPalletProblem p(s);
  CHECK(p.dimension() == 1);
  const SimulationInput in = p.input_for({4.2}, 0);
  CHECK(in.design.b_mm == 4.2);
  CHECK(in.design.L_prime_mm == 2.3);
  CHECK(in.design.lambda_deg == 93.5);
  s.variables = {"b_mm", "mu"};
  s.lower = {4.15, 0};
  s.upper = {4.3, 1};
  CHECK_THROWS_WITH(RobustPalletProblem(s), Catch::Contains("bounds.mu"));
}

TEST_CASE("robust problem: a scenario's own model options replace base.model, its restitution kept") {
  RobustSpec s = spec_76mm();
  ModelOptions rough = s.base.model;
  rough.mu1 = 0.2;
  rough.restitution = 0.9;  // replaced by the scenario's restitution
  s.scenarios.push_back({"min, rough pallet", s.scenarios[0].launch, 0.0, rough});
  const RobustPalletProblem p(s);
  const std::vector<double> x{4.25, 94.0, 2.3};
  const SimulationInput plain = p.input_for(x, 0), own = p.input_for(x, 2);
  CHECK(plain.model.mu1 == s.base.model.mu1);
  CHECK(own.model.mu1 == 0.2);
  CHECK(own.model.restitution == 0.0);
  CHECK(own.model.rel_tol == s.base.model.rel_tol);
  const RobustOutcome o = p.evaluate(x);
  REQUIRE(o.scenarios.size() == 3);
  const SimulationResult direct = simulate(own);
  CHECK(o.scenarios[2].arming_time_s == direct.arming_time_s);
  CHECK(o.scenarios[2].arming_time_s != o.scenarios[0].arming_time_s);  // more pallet friction changes the run
}
