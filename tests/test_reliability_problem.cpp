#include <catch2/catch.hpp>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "optimizer/nlopt_driver.h"
#include "uq/reliability_problem.h"

using namespace sadfor::uq;
using sadfor::RunStatus;

namespace {

// Standard normal quantile by bisection on erfc, independent of the Boost route the code takes.
double phi_inv(double p) {
  double lo = -10, hi = 10;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

ReliabilitySpec spec_1d(std::size_t n, TailEstimator e) {
  ReliabilitySpec s;
  s.lower = {0.0};
  s.upper = {1.0};
  s.samples = n;
  s.threshold_calibers = 400;
  s.early_max = 1e-3;
  s.estimator = e;
  return s;
}

// A stub mechanism with a fixed sample e_j (the common random numbers): s_j(x) = 400 + 100 x + 10 e_j,
// e_j the normal scores Phi^-1((j + 0.5) / N). Its exact normal-tail optimum is where
// mean - z std = 400, i.e. x* = (z std_s - 10 mean_e) / 100.
struct Stub {
  std::vector<double> e;
  explicit Stub(std::size_t n) {
    for (std::size_t j = 0; j < n; ++j) e.push_back(phi_inv((j + 0.5) / static_cast<double>(n)));
  }
  std::vector<SampleRun> operator()(const std::vector<double>& x) const {
    std::vector<SampleRun> r;
    for (double ej : e) r.push_back({RunStatus::Armed, 400 + 100 * x[0] + 10 * ej, 1.0});
    return r;
  }
};

double mean_of(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s / v.size();
}
double std_of(const std::vector<double>& v) {
  const double m = mean_of(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / (v.size() - 1));
}

}  // namespace

TEST_CASE("normal tail: quantile and probability of a hand-computed sample", "[reliability_problem]") {
  const ReliabilitySpec s = spec_1d(4, TailEstimator::Normal);
  const std::vector<SampleRun> runs = {{RunStatus::Armed, 420, 0.5}, {RunStatus::Armed, 430, 2.0}, {RunStatus::Armed, 440, 1.0}, {RunStatus::Armed, 450, 0.1}};
  const CaseTail t = case_tail(runs, s);
  const double sd = std::sqrt((225.0 + 25 + 25 + 225) / 3.0);
  CHECK(t.mean_calibers == Approx(435));
  CHECK(t.std_calibers == Approx(sd));
  CHECK(t.median_calibers == Approx(435));
  CHECK(t.q_low_calibers == Approx(435 - phi_inv(1 - 1e-3) * sd).epsilon(1e-9));
  CHECK(t.p_early_model == Approx(0.5 * std::erfc((435 - 400) / sd / std::sqrt(2.0))).epsilon(1e-9));
  CHECK(t.peak_force_N == 2.0);
  CHECK(t.early == 0);
}

TEST_CASE("lognormal tail: the normal form in log s", "[reliability_problem]") {
  const std::vector<SampleRun> runs = {{RunStatus::Armed, 400, 0}, {RunStatus::Armed, 500, 0}, {RunStatus::Armed, 625, 0}};
  const CaseTail t = case_tail(runs, spec_1d(3, TailEstimator::Lognormal));
  // log s = log 500 + (-1, 0, 1) log 1.25: mean log 500, std log 1.25.
  const double z = phi_inv(1 - 1e-3);
  CHECK(t.q_low_calibers == Approx(500 * std::pow(1.25, -z)).epsilon(1e-9));
  CHECK(t.q_high_calibers == Approx(500 * std::pow(1.25, z)).epsilon(1e-9));
  CHECK(t.p_early_model == Approx(0.5 * std::erfc(1.0 / std::sqrt(2.0))).epsilon(1e-9));  // Phi(-1)
}

TEST_CASE("lower_normal tail: read from the median and the 10 % quantile only", "[reliability_problem]") {
  // s = 400 + j for j = 0..10 and one far upper outlier: type-7 q_0.5 = 405.5, q_0.1 = 401.1 (h = 1.1).
  std::vector<SampleRun> runs;
  for (int j = 0; j <= 10; ++j) runs.push_back({RunStatus::Armed, 400.0 + j, 0});
  runs.push_back({RunStatus::Armed, 5000.0, 0});
  const ReliabilitySpec s = spec_1d(runs.size(), TailEstimator::LowerNormal);
  const CaseTail t = case_tail(runs, s);
  const double sigma = (405.5 - 401.1) / phi_inv(0.9);
  CHECK(t.q_low_calibers == Approx(405.5 - phi_inv(1 - 1e-3) * sigma).epsilon(1e-9));
  // The outlier widens the plain normal fit (std > 1000) but not this one.
  CHECK(case_tail(runs, spec_1d(runs.size(), TailEstimator::Normal)).q_low_calibers < 0);
}

TEST_CASE("each run counts in its failure mode: a dud is no early arming, a runaway is early whatever its s", "[reliability_problem]") {
  for (TailEstimator e : {TailEstimator::Normal, TailEstimator::Lognormal, TailEstimator::LowerNormal, TailEstimator::Empirical, TailEstimator::Count}) {
    INFO(to_string(e));
    ReliabilitySpec s = spec_1d(8, e);
    s.max_calibers = 600;
    // A stall, a jam, a runaway beyond the maximum, a refused input, a regular arming below the
    // minimum and one beyond the maximum, two regular armings inside the window.
    const ReliabilityProblem p(s, [](const std::vector<double>&) {
      return std::vector<SampleRun>{{RunStatus::Stalled, 900, 0},  {RunStatus::Jam, 0, 0},        {RunStatus::Runaway, 700, 0},
                                    {std::nullopt, 0, 0},          {RunStatus::Armed, 390, 0},    {RunStatus::Armed, 650, 0},
                                    {RunStatus::Armed, 500, 0},    {RunStatus::Armed, 510, 0}};
    });
    const ReliabilityOutcome o = p.evaluate({0.5});
    const CaseTail& t = o.cases[0];
    CHECK(t.failed == 4);
    CHECK(t.dud == 2);
    CHECK(t.early == 2);         // the runaway (whatever its s = 700) and the arming at 390
    CHECK(t.early_failed == 1);  // the runaway
    CHECK(t.late == 1);          // the regular arming at 650, never the stall's or the runaway's s
    CHECK(t.invalid == 1);
    REQUIRE(p.constraint_names() == std::vector<std::string>{"early", "late", "early_failures", "dud"});
    // The runaway and the refused input against early_max, the two duds against dud_max.
    CHECK(o.constraints[2] == Approx((2.0 / 8 - 1e-3) / 1e-3));
    CHECK(o.constraints[3] == Approx((2.0 / 8 - 1e-2) / 1e-2));
    CHECK_FALSE(o.feasible());
    CHECK(o.objective == Approx(505.0 / 400));  // median of the four regular armings
    CHECK(t.p_early_model >= 2.0 / 8);          // the runaway and the invalid run at least
  }
}

TEST_CASE("a design whose every run is a dud has no early arming and fails on the duds", "[reliability_problem]") {
  for (TailEstimator e : {TailEstimator::Normal, TailEstimator::Lognormal, TailEstimator::LowerNormal, TailEstimator::Empirical, TailEstimator::Count}) {
    INFO(to_string(e));
    const ReliabilityProblem p(spec_1d(4, e), [](const std::vector<double>&) {
      return std::vector<SampleRun>{{RunStatus::Jam, 0, 0}, {RunStatus::Stalled, 0, 0}, {RunStatus::TimeLimit, 0, 0}, {RunStatus::EventLimit, 0, 0}};
    });
    const ReliabilityOutcome o = p.evaluate({0.5});
    CHECK(o.cases[0].dud == 4);
    CHECK(o.cases[0].early == 0);
    CHECK(o.cases[0].p_early_model == 0);
    CHECK(o.constraints[2] == Approx((1.0 - 1e-2) / 1e-2));  // dud
    CHECK(o.objective == 10.0);                                // no arming at all: far above any median
    CHECK_FALSE(o.feasible());
  }
}

TEST_CASE("duds are held at dud_max, not at early_max", "[reliability_problem]") {
  // One jam in 200 runs, every other run arms well inside the window: 5e-3 duds, under dud_max
  // 1e-2 but five times early_max 1e-3. No early run.
  ReliabilitySpec s = spec_1d(200, TailEstimator::Count);
  const ReliabilityProblem p(s, [](const std::vector<double>&) {
    std::vector<SampleRun> r(200, SampleRun{RunStatus::Armed, 500, 0});
    r[17] = {RunStatus::Jam, 0, 0};
    return r;
  });
  const ReliabilityOutcome o = p.evaluate({0.5});
  CHECK(o.cases[0].early == 0);
  CHECK(o.cases[0].dud == 1);
  CHECK(o.cases[0].p_early_model == 0);
  CHECK(o.constraints[0] < 0);  // early
  CHECK(o.constraints[1] < 0);  // early_failures
  CHECK(o.constraints[2] == Approx((1.0 / 200 - 1e-2) / 1e-2));
  CHECK(o.feasible());
  s.dud_max = 1e-3;
  CHECK_FALSE(ReliabilityProblem(s, [](const std::vector<double>&) {
                std::vector<SampleRun> r(200, SampleRun{RunStatus::Armed, 500, 0});
                r[17] = {RunStatus::Jam, 0, 0};
                return r;
              }).evaluate({0.5}).feasible());
}

TEST_CASE("count estimator: k/N and a constraint that is flat between sample crossings", "[reliability_problem]") {
  const Stub stub(64);
  const ReliabilityProblem p(spec_1d(64, TailEstimator::Count), stub);
  // At x = 0.2 the points with e_j < -2 fall below 400: count them by hand.
  std::size_t k = 0;
  for (double e : stub.e) k += 400 + 100 * 0.2 + 10 * e < 400;
  const ReliabilityOutcome o = p.evaluate({0.2});
  CHECK(o.cases[0].early == k);
  CHECK(o.constraints[0] == Approx((k / 64.0 - 1e-3) / 1e-3));
  // A small move that crosses no sample point leaves the constraint unchanged: no slope for COBYLA.
  CHECK(p.evaluate({0.2001}).constraints[0] == o.constraints[0]);
}

TEST_CASE("COBYLA on the normal-tail constraint finds the analytic reliability optimum of the stub", "[reliability_problem]") {
  const std::size_t n = 128;
  const Stub stub(n);
  const ReliabilityProblem p(spec_1d(n, TailEstimator::Normal), stub);
  sadfor::opt::NloptSettings s;
  s.max_evaluations = 200;
  s.xtol_rel = 1e-8;
  const sadfor::opt::NloptRun r = sadfor::opt::minimize_problem(p, {0.9}, s);
  std::vector<double> sv;
  for (double e : stub.e) sv.push_back(10 * e);
  const double x_star = (phi_inv(1 - 1e-3) * std_of(sv) - mean_of(sv)) / 100;
  REQUIRE(r.success);
  CHECK(r.best_x[0] == Approx(x_star).margin(1e-4));
  CHECK(x_star == Approx(0.30).margin(0.02));  // z_0.999 = 3.09 times the spread 10 over the slope 100
}

TEST_CASE("judge refuses a batch of the wrong size, and the spec a bad target", "[reliability_problem]") {
  const ReliabilityProblem p(spec_1d(4, TailEstimator::Normal), [](const std::vector<double>&) { return std::vector<SampleRun>(3); });
  CHECK_THROWS_AS(p.evaluate({0.5}), std::runtime_error);
  ReliabilitySpec bad = spec_1d(4, TailEstimator::Normal);
  bad.early_max = 0.7;
  CHECK_THROWS_WITH(bad.validate(), Catch::Contains("early_max"));
  bad.early_max = 1e-3;
  bad.dud_max = 0;
  CHECK_THROWS_WITH(bad.validate(), Catch::Contains("dud_max"));
}

TEST_CASE("reliability: the engagement-margin constraint reads the margin's normal-tail quantile over the sample") {
  const std::size_t n = 64;
  ReliabilitySpec spec = spec_1d(n, TailEstimator::Normal);
  std::vector<SampleRun> runs;
  std::vector<double> margins;
  for (std::size_t j = 0; j < n; ++j) {
    const double e = phi_inv((j + 0.5) / static_cast<double>(n));
    SampleRun r{RunStatus::Armed, 500 + 10 * e, 1.0};
    r.engagement_margin_mm = 0.02 + 0.004 * e;
    margins.push_back(*r.engagement_margin_mm);
    runs.push_back(r);
  }
  const auto batch = [&](const std::vector<double>&) { return runs; };
  // Without the key: no margin constraint.
  CHECK(ReliabilityProblem(spec, batch).constraint_names().back() == "dud");
  spec.min_engagement_margin_mm = 0.002;
  const ReliabilityProblem p(spec, batch);
  REQUIRE(p.constraint_names().back() == "engagement_margin");
  const ReliabilityOutcome o = p.evaluate({0.5});
  const double q = mean_of(margins) - phi_inv(1 - 1e-3) * std_of(margins);
  CHECK(o.cases[0].margin_runs == n);
  CHECK(o.cases[0].q_margin_mm == Approx(q).epsilon(1e-9));
  CHECK(o.constraints.back() == Approx((0.002 - q) / 0.01).epsilon(1e-9));
  CHECK(o.constraints.back() < 0);  // q is near 0.02 - 3.09 x 0.004 = 0.0076 mm, above 0.002
  // A run that caught no tooth has no margin and is left out; a case without any margin is a
  // finite violation (a millimetre on the losing side).
  std::vector<SampleRun> none(n, SampleRun{RunStatus::Stalled, 0, 0});
  const ReliabilityOutcome stalled = ReliabilityProblem(spec, [&](const std::vector<double>&) { return none; }).evaluate({0.5});
  CHECK(stalled.cases[0].margin_runs == 0);
  CHECK(stalled.constraints.back() == Approx((0.002 + 1.0) / 0.01));
  spec.min_engagement_margin_mm = -0.1;
  CHECK_THROWS_WITH(ReliabilityProblem(spec, batch), Catch::Contains("requirement.probability.min_engagement_margin_mm: value -0.1"));
}

TEST_CASE("reliability: the double-contact clearance constraint reads the clearance's dud_max quantile over the sample") {
  const std::size_t n = 64;
  ReliabilitySpec spec = spec_1d(n, TailEstimator::Normal);
  spec.dud_max = 1e-2;
  spec.min_engagement_margin_mm = 0.0;
  std::vector<SampleRun> runs;
  std::vector<double> clearances;
  for (std::size_t j = 0; j < n; ++j) {
    const double e = phi_inv((j + 0.5) / static_cast<double>(n));
    SampleRun r{RunStatus::Armed, 500 + 10 * e, 1.0};
    r.engagement_margin_mm = 0.3;
    // Every fourth run without a clearance (it had no coupled sample): left out of the fit.
    if (j % 4 != 3) {
      r.double_contact_clearance_mm = 0.03 + 0.01 * e;
      clearances.push_back(*r.double_contact_clearance_mm);
    }
    runs.push_back(r);
  }
  const auto batch = [&](const std::vector<double>&) { return runs; };
  // Without the key: no clearance constraint, the margin's stays last.
  CHECK(ReliabilityProblem(spec, batch).constraint_names().back() == "engagement_margin");
  spec.min_double_contact_clearance_mm = 0.005;
  const ReliabilityProblem p(spec, batch);
  REQUIRE(p.constraint_names().back() == "double_contact_clearance");
  REQUIRE(p.constraint_count() == p.evaluate({0.5}).constraints.size());
  const ReliabilityOutcome o = p.evaluate({0.5});
  // The quantile is taken at dud_max (z = 2.326), not at early_max (z = 3.09): the clearance guards the dud side.
  const double q = mean_of(clearances) - phi_inv(1 - 1e-2) * std_of(clearances);
  CHECK(o.cases[0].clearance_runs == clearances.size());
  CHECK(o.cases[0].q_clearance_mm == Approx(q).epsilon(1e-9));
  CHECK(o.constraints.back() == Approx((0.005 - q) / 0.01).epsilon(1e-9));
  CHECK(o.constraints.back() < 0);  // q is near 0.03 - 2.33 x 0.01 = 0.0067 mm, above 0.005
  spec.min_double_contact_clearance_mm = 0.01;
  CHECK(ReliabilityProblem(spec, batch).evaluate({0.5}).constraints.back() > 0);
  // A case without any clearance is a finite violation, as for the margin.
  std::vector<SampleRun> none(n, SampleRun{RunStatus::Stalled, 0, 0});
  const ReliabilityOutcome stalled = ReliabilityProblem(spec, [&](const std::vector<double>&) { return none; }).evaluate({0.5});
  CHECK(stalled.cases[0].clearance_runs == 0);
  CHECK(stalled.constraints.back() == Approx((0.01 + 1.0) / 0.01));
  spec.min_double_contact_clearance_mm = 1.0;
  CHECK_THROWS_WITH(ReliabilityProblem(spec, batch), Catch::Contains("requirement.probability.min_double_contact_clearance_mm: value 1"));
}
