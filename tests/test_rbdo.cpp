// End-to-end tests of the reliability requirement of `sadfor optimize` (commands/optimize/rbdo): a tiny
// reliability optimization reports the in-sample and the fresh probability per failure mode with
// their seeds and intervals, gives the same files on 1 and 2 threads and after --resume; a design
// its verification refutes (or cannot confirm) is reported infeasible with exit 3 and every output,
// one it confirms exits 0; duds count as duds, not as early armings; bad reliability input exits 2
// naming the key path.
#include <catch2/catch.hpp>

#include <cmath>

#include <nlohmann/json.hpp>

#include "tests/cli_support.h"

using namespace sadfor_test;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

json example() {
  std::ifstream in(std::string(SADFOR_SOURCE_DIR) + "/studies/rbdo_76mm.json");
  return json::parse(in);
}

/// The worked example cut down to three inputs, 8 sample points, 1 start of 4 designs and 16 fresh points.
json tiny() {
  json d = example();
  json inputs = json::array();
  for (const json& in : d.at("inputs"))
    if (in.at("key") == "design.b_mm" || in.at("key") == "model.mu" || in.at("key") == "design.c_deviation_mm") inputs.push_back(in);
  d["inputs"] = inputs;
  d["requirement"]["probability"]["samples"] = 8;
  d["requirement"]["probability"]["verify"]["samples"] = 16;
  d["optimizer"]["max_evaluations"] = 4;
  d["optimizer"]["starts"] = 1;
  return d;
}

/// tiny() with the design held in a box 1e-4 mm and 1e-3 degrees wide at (b, lambda, L'), the count
/// estimator, early_max 0.2 and 64 fresh points: the verdict then turns on the counts alone.
json fixed_design(double b, double lambda, double L) {
  json d = tiny();
  d["bounds"] = {{"b_mm", {b, b + 1e-4}}, {"lambda_deg", {lambda, lambda + 1e-3}}, {"L_prime_mm", {L, L + 1e-4}}};
  d["base"]["design"]["b_mm"] = b;
  d["base"]["design"]["lambda_deg"] = lambda;
  d["base"]["design"]["L_prime_mm"] = L;
  json& p = d["requirement"]["probability"];
  p["early_max"] = 0.2;
  p["estimator"] = "count";
  p["verify"]["samples"] = 64;
  return d;
}

struct RbdoRun {
  Run run;
  json best;
};

RbdoRun run_rbdo(const Scratch& s, const std::string& name, const json& doc) {
  RbdoRun r{run_sadfor(s, "optimize '" + s.write(name + ".json", doc.dump()) + "' --out '" + s.path(name).string() + "' --threads 2", 120), {}};
  if (fs::exists(s.path(name + "/best.json"))) r.best = json::parse(read(s.path(name + "/best.json")));
  return r;
}

double upper95(const json& sample, const char* mode) { return sample.at(std::string("p_") + mode).at("upper95").get<double>(); }

}  // namespace

TEST_CASE("rbdo: a tiny reliability optimization reports in-sample and fresh probabilities per mode, thread-count independent") {
  Scratch s("rbdo_tiny");
  const std::string file = s.write("tiny.json", tiny().dump());
  // 16 fresh points cannot bound P(early) at 1e-3: the run is not verified, exits 3 and still
  // writes every output.
  const Run r1 = run_sadfor(s, "optimize '" + file + "' --out '" + s.path("t1").string() + "' --threads 1 --quiet", 120);
  INFO(r1.err);
  REQUIRE(r1.status == 3);
  const Run r2 = run_sadfor(s, "optimize '" + file + "' --out '" + s.path("t2").string() + "' --threads 2 --quiet", 120);
  REQUIRE(r2.status == 3);
  const json b1 = json::parse(read(s.path("t1/best.json")));
  // Byte-identical apart from nothing: timings and the thread count are printed, not written.
  CHECK(read(s.path("t1/best.json")) == read(s.path("t2/best.json")));
  CHECK_FALSE(b1.contains("seconds"));
  CHECK(read(s.path("t1/history.csv")) == read(s.path("t2/history.csv")));

  const json& rel = b1.at("reliability");
  CHECK(rel.at("early_max") == 1e-3);
  CHECK(rel.at("dud_max") == 1e-2);
  CHECK(rel.at("threshold_calibers") == Approx(400));
  const json& in = rel.at("in_sample");
  const json& fresh = rel.at("verification");
  CHECK(in.at("seed") == 2026);
  CHECK(fresh.at("seed") == 2027);
  CHECK(in.at("samples") == 8);
  CHECK(fresh.at("samples") == 16);
  // 8 points cannot see 1e-3, and the output says so.
  CHECK(in.at("resolution").get<std::string>().find("8 samples cannot resolve early_max") != std::string::npos);
  CHECK(r1.out.find("cannot resolve early_max") != std::string::npos);
  // Each mode's probability is k/N with a Clopper-Pearson interval around it, per case and over them.
  const json& c = in.at("cases")[0];
  for (const char* m : {"early", "dud", "late", "invalid"}) {
    CHECK(c.at(std::string("p_") + m).at("estimate").get<double>() == Approx(c.at(m).get<double>() / 8.0));
    for (const json* sample : {&in, &fresh, &c}) {
      const json& p = sample->at(std::string("p_") + m);
      CHECK(p.at("method") == "clopper_pearson");
      CHECK(p.at("lower95").get<double>() <= p.at("estimate").get<double>());
      CHECK(p.at("upper95").get<double>() >= p.at("estimate").get<double>());
      CHECK(p.at("upper95").get<double>() > 0);
    }
  }
  // Not verified: the verdict names the sample size the target needs (ln 0.025 / ln 0.999 = 3687.1).
  CHECK(b1.at("feasible") == false);
  CHECK(b1.at("verified") == false);
  const json& verdict = rel.at("verdict");
  CHECK(verdict.at("rule").get<std::string>().find("upper95 (an invalid point counted as early) <= early_max") != std::string::npos);
  CHECK(verdict.at("reasons").dump().find("at least 3688 points") != std::string::npos);
  CHECK(r1.out.find("NOT VERIFIED") != std::string::npos);
  CHECK(r1.out.find("exit status 3") != std::string::npos);
  CHECK(b1.at("simulations_per_evaluation") == 8);
  CHECK(b1.at("evaluations").get<int>() >= 1);
  CHECK(b1.at("evaluations").get<int>() <= 4);
  CHECK(b1.at("seeds").at("sample") == 2026);
  // history.csv: a header and one row per design.
  const std::string h = read(s.path("t1/history.csv"));
  CHECK(std::count(h.begin(), h.end(), '\n') == b1.at("evaluations").get<int>() + 1);
  CHECK(h.find("c_early") != std::string::npos);
  CHECK(h.find("c_dud") != std::string::npos);
  // The ready simulate document of the chosen design runs on its own.
  CHECK(fs::exists(s.path("t1/best.input.json")));

  // Resumed from the log, nothing is simulated again and the result is the same.
  const Run r3 = run_sadfor(s, "optimize '" + file + "' --out '" + s.path("t1").string() + "' --threads 2 --resume", 120);
  REQUIRE(r3.status == 3);
  CHECK(r3.out.find("reused from the log") != std::string::npos);
  json b3 = json::parse(read(s.path("t1/best.json")));
  CHECK(b3.at("log_audit").at("status") == "bit-identical");
  CHECK(b3.at("log_audit").at("reused").get<int>() > 0);
  CHECK(json::parse(read(s.path("t1/verification/summary.json"))).at("log_audit") == b3.at("log_audit"));
  b3.erase("log_audit");
  json b1_without = b1;
  b1_without.erase("log_audit");
  CHECK(b3 == b1_without);
}

TEST_CASE("rbdo: a design its fresh sample refutes is reported infeasible with exit 3, one it confirms exits 0") {
  Scratch s("rbdo_verdict");
  // At 430 calibres the fixed design has 1 of its 8 in-loop points early (0.125 <= 0.2: feasible
  // in-sample); the fresh 64 points put the upper95 of P(early) above 0.2.
  json d = fixed_design(4.255, 95.0, 2.275);
  d["requirement"]["min_calibers"] = 430;
  const RbdoRun refuted = run_rbdo(s, "refuted", d);
  INFO(refuted.run.out << refuted.run.err);
  REQUIRE(refuted.run.status == 3);
  const json& rel = refuted.best.at("reliability");
  REQUIRE(refuted.best.at("in_sample_feasible") == true);
  REQUIRE(rel.at("in_sample").at("early").get<int>() >= 1);
  CHECK(upper95(rel.at("verification"), "early") > 0.2);
  CHECK(refuted.best.at("feasible") == false);
  CHECK(refuted.best.at("verified") == false);
  CHECK(rel.at("verdict").at("reasons").dump().find("P(early) upper95") != std::string::npos);
  CHECK(refuted.run.out.find("INFEASIBLE: NOT VERIFIED") != std::string::npos);
  // Exit 3 writes every output completely.
  for (const char* f : {"best.json", "best.input.json", "history.csv", "evaluations.log"}) CHECK(fs::exists(s.path(std::string("refuted/") + f)));
  CHECK(refuted.run.err.find("sadfor:") == std::string::npos);
  // The verification sample is written as sadfor uq writes a sample, and its counts are the verdict's.
  const json vs = json::parse(read(s.path("refuted/verification/summary.json")));
  CHECK(vs.at("all_cases").at("probabilities").at("early").at("count") == rel.at("verification").at("early"));
  CHECK(vs.at("all_cases").at("probabilities").at("dud").at("count") == rel.at("verification").at("dud"));
  CHECK(vs.at("all_cases").at("probabilities").at("early").at("points") == rel.at("verification").at("samples"));
  CHECK(fs::exists(s.path("refuted/verification/samples.csv")));
  CHECK(refuted.run.out.find("verification sample written to") != std::string::npos);

  // At 400 calibres none of the 64 fresh points is early: upper95 0.056 <= 0.1, verified.
  d["requirement"]["min_calibers"] = 400;
  d["requirement"]["probability"]["early_max"] = 0.1;
  const RbdoRun passed = run_rbdo(s, "passed", d);
  INFO(passed.run.out << passed.run.err);
  REQUIRE(passed.run.status == 0);
  CHECK(passed.best.at("feasible") == true);
  CHECK(passed.best.at("verified") == true);
  CHECK(upper95(passed.best.at("reliability").at("verification"), "early") <= 0.1);
  CHECK(passed.best.at("reliability").at("verdict").at("reasons").empty());
  CHECK(passed.run.out.find("feasible, verified") != std::string::npos);
}

TEST_CASE("rbdo: jams count as duds against dud_max, not as early armings") {
  Scratch s("rbdo_dud");
  // At lambda 93.5 degrees part of the sample jams (docs/reliability.md 6.4); none arms early.
  json d = fixed_design(4.276, 93.5, 2.2705);
  d["requirement"]["probability"]["early_max"] = 0.1;
  d["requirement"]["probability"]["dud_max"] = 0.4;
  const RbdoRun loose = run_rbdo(s, "loose", d);
  INFO(loose.run.out << loose.run.err);
  const json& v = loose.best.at("reliability").at("verification");
  REQUIRE(v.at("dud").get<int>() >= 1);
  CHECK(v.at("early").get<int>() == 0);
  CHECK(v.at("cases")[0].at("dud") == v.at("dud"));
  CHECK(v.at("p_dud").at("estimate").get<double>() <= 0.4);
  CHECK(loose.run.status == 0);
  CHECK(loose.best.at("verified") == true);
  // The same duds against a tighter dud_max: not verified, for the duds.
  d["requirement"]["probability"]["dud_max"] = 0.05;
  const RbdoRun tight = run_rbdo(s, "tight", d);
  CHECK(tight.run.status == 3);
  CHECK(tight.best.at("verified") == false);
  CHECK(tight.best.at("reliability").at("verdict").at("reasons").dump().find("P(dud) estimate") != std::string::npos);
  CHECK(tight.best.at("reliability").at("verdict").at("reasons").dump().find("P(early)") == std::string::npos);
}

TEST_CASE("rbdo: min_double_contact_clearance_mm adds the dud-side clearance constraint and reports its quantile") {
  Scratch s("rbdo_clearance");
  // The jamming design of the test above: some of its runs lock two teeth (clearance 0).
  json d = fixed_design(4.276, 93.5, 2.2705);
  d["requirement"]["probability"]["early_max"] = 0.1;
  d["requirement"]["probability"]["dud_max"] = 0.4;
  d["requirement"]["probability"]["min_double_contact_clearance_mm"] = 0.01;
  const RbdoRun r = run_rbdo(s, "clearance", d);
  INFO(r.run.out << r.run.err);
  REQUIRE(r.best.contains("constraints"));
  const json& c = r.best.at("constraints");
  REQUIRE(c.back().at("name") == "double_contact_clearance");
  const json& t = r.best.at("reliability").at("in_sample").at("cases")[0];
  REQUIRE(t.at("double_contact_clearance_runs").get<int>() >= 1);
  const double q = t.at("double_contact_clearance_q_mm").get<double>();
  CHECK(c.back().at("normalized").get<double>() == Approx((0.01 - q) / 0.01).margin(1e-12));
  CHECK(c.back().at("satisfied") == (q >= 0.01));
  CHECK(r.best.at("reliability").at("min_double_contact_clearance_mm") == 0.01);
  // Without the key the constraint is absent.
  d["requirement"]["probability"].erase("min_double_contact_clearance_mm");
  const RbdoRun plain = run_rbdo(s, "plain", d);
  CHECK(plain.best.at("constraints").back().at("name") != "double_contact_clearance");
  CHECK(plain.best.at("reliability").at("min_double_contact_clearance_mm").is_null());
}

TEST_CASE("rbdo: sequential rounds tighten the in-loop targets until the verification confirms the design") {
  Scratch s("rbdo_rounds");
  // The whole box, 16 in-loop points, lognormal tail at early_max 0.05, 128 fresh points: the first
  // design has too many early runs for the upper95 to stay under 0.05.
  json d = tiny();
  json& p = d["requirement"]["probability"];
  p["samples"] = 16;
  p["early_max"] = 0.05;
  p["dud_max"] = 0.1;
  p["verify"]["samples"] = 128;
  d["optimizer"]["max_evaluations"] = 20;
  const RbdoRun one = run_rbdo(s, "one", d);
  INFO(one.run.out << one.run.err);
  REQUIRE(one.run.status == 3);
  REQUIRE(upper95(one.best.at("reliability").at("verification"), "early_or_invalid") > 0.05);
  CHECK(one.best.at("reliability").at("rounds").size() == 1);

  p["rounds"] = 4;
  const RbdoRun seq = run_rbdo(s, "seq", d);
  INFO(seq.run.out << seq.run.err);
  const json& rounds = seq.best.at("reliability").at("rounds");
  REQUIRE(rounds.size() >= 2);
  CHECK(rounds.size() <= 4);
  // Round 0 is the single-round run; each round halves the in-loop targets and verifies on the
  // same sample; the loop stops at the first verified round, which is the reported design.
  CHECK(rounds[0].at("variables") == one.best.at("variables"));
  CHECK(rounds[0].at("verified") == false);
  for (std::size_t k = 0; k < rounds.size(); ++k) {
    CHECK(rounds[k].at("in_loop_early_max").get<double>() == Approx(0.05 / std::pow(2.0, k)));
    CHECK(rounds[k].at("in_loop_dud_max").get<double>() == Approx(0.1 / std::pow(2.0, k)));
    CHECK(rounds[k].at("verification_seed") == 2027);
    if (k + 1 < rounds.size()) CHECK(rounds[k].at("verified") == false);
  }
  CHECK(rounds.back().at("variables") == seq.best.at("variables"));
  CHECK(seq.best.at("verified") == rounds.back().at("verified"));
  CHECK(seq.run.status == (seq.best.at("feasible").get<bool>() ? 0 : 3));
  CHECK(seq.best.at("verified") == true);
  CHECK(seq.run.out.find("round 1 (in-loop early_max 0.025") != std::string::npos);
  const std::string h = read(s.path("seq/history.csv"));
  CHECK(h.rfind("round,variant,", 0) == 0);
  CHECK(h.find("\n1,V2,") != std::string::npos);

  // A design no round can move (a fixed box) is refuted in every round, up to the limit.
  json fixed = fixed_design(4.255, 95.0, 2.275);
  fixed["requirement"]["min_calibers"] = 430;
  fixed["requirement"]["probability"]["rounds"] = 3;
  const RbdoRun stuck = run_rbdo(s, "stuck", fixed);
  CHECK(stuck.run.status == 3);
  CHECK(stuck.best.at("reliability").at("rounds").size() == 3);
  // A verification sample too small to bound early_max ends the loop after round 0.
  json small = tiny();
  small["requirement"]["probability"]["rounds"] = 5;
  const RbdoRun unresolved = run_rbdo(s, "unresolved", small);
  CHECK(unresolved.run.status == 3);
  CHECK(unresolved.best.at("reliability").at("rounds").size() == 1);
  small["requirement"]["probability"]["rounds"] = 6;
  check_rejected(run_sadfor(s, "optimize '" + s.write("six.json", small.dump()) + "' --out '" + s.path("six").string() + "'", 60),
                 "requirement.probability.rounds");
}

TEST_CASE("rbdo: below_min_max is an alias of early_max, and both together exit 2 naming both") {
  Scratch s("rbdo_alias");
  json d = fixed_design(4.255, 95.0, 2.275);
  d["requirement"]["probability"]["early_max"] = 0.1;
  const RbdoRun by_name = run_rbdo(s, "by_name", d);
  d["requirement"]["probability"].erase("early_max");
  d["requirement"]["probability"]["below_min_max"] = 0.1;
  const RbdoRun by_alias = run_rbdo(s, "by_alias", d);
  REQUIRE(by_name.run.status == 0);
  REQUIRE(by_alias.run.status == 0);
  CHECK(by_alias.best.at("reliability").at("early_max") == 0.1);
  CHECK(by_alias.best.at("reliability").at("verdict") == by_name.best.at("reliability").at("verdict"));
  d["requirement"]["probability"]["early_max"] = 0.1;
  const Run both = run_sadfor(s, "optimize '" + s.write("both.json", d.dump()) + "' --out '" + s.path("both").string() + "'", 60);
  check_rejected(both, "requirement.probability.early_max");
  CHECK(both.err.find("below_min_max") != std::string::npos);
  CHECK_FALSE(fs::exists(s.path("both/best.json")));
}

TEST_CASE("rbdo: subset simulation as the verification of the chosen design") {
  Scratch s("rbdo_subset");
  json d = tiny();
  d["requirement"]["probability"]["verify"] = {{"method", "subset"}, {"samples_per_level", 20}, {"max_levels", 2}, {"seed", 7}};
  const Run r = run_sadfor(s, "optimize '" + s.write("t.json", d.dump()) + "' --out '" + s.path("o").string() + "' --quiet", 120);
  INFO(r.err);
  // The tiny run does not reach 1e-3 in-sample: infeasible, exit 3, outputs written.
  REQUIRE(r.status == 3);
  const json v = json::parse(read(s.path("o/best.json"))).at("reliability").at("verification");
  CHECK(v.at("method") == "subset");
  CHECK(v.at("seed") == 7);
  // P(dud), P(late) and P(invalid) from level 0, a crude Monte Carlo sample of 20 points.
  CHECK(v.at("level0").at("samples") == 20);
  CHECK(v.at("p_dud") == v.at("level0").at("p_dud"));
  const json& p = v.at("p_early");
  CHECK(p.at("method") == "subset");
  CHECK(p.at("evaluations").get<int>() >= 20);
  CHECK(p.at("evaluations").get<int>() <= 20 + 2 * 18);
  CHECK(p.contains("cov"));
  CHECK(p.at("upper95").get<double>() >= p.at("estimate").get<double>());
  // Without reaching the failure domain the estimate is only an upper bound, and says so.
  if (!p.at("reached_failure_domain").get<bool>()) CHECK(r.out.find("upper bound") != std::string::npos);
  // Levels of 20 points can confirm nothing, whatever they find.
  const json verdict = json::parse(read(s.path("o/best.json"))).at("reliability").at("verdict");
  CHECK(verdict.at("verified") == false);
  CHECK(verdict.at("reasons").dump().find("a subset verification with 20 points per level cannot verify") != std::string::npos);
}

TEST_CASE("rbdo: bad reliability input exits 2 naming the key path") {
  Scratch s("rbdo_errors");
  auto rejected = [&](const json& doc, const std::string& what) {
    INFO(doc.dump());
    check_rejected(run_sadfor(s, "optimize '" + s.write("bad.json", doc.dump()) + "' --out '" + s.path("o").string() + "'", 60), what);
    CHECK_FALSE(fs::exists(s.path("o/best.json")));
  };
  json d = tiny();
  d["inputs"][0]["distribution"] = "cauchy";
  rejected(d, "inputs[0].distribution");
  d = tiny();
  d["inputs"][0]["tolerance_3sigma"] = -0.01;
  rejected(d, "inputs[0].tolerance_3sigma");
  d = tiny();
  d["inputs"][0]["key"] = "design.variant";
  rejected(d, "inputs[0].key");
  d = tiny();
  d["correlation"] = {{1, 0.9, 0.9}, {0.9, 1, -0.9}, {0.9, -0.9, 1}};
  rejected(d, "correlation");
  d = tiny();
  d["requirement"]["probability"].erase("early_max");
  d["requirement"]["probability"]["below_min_max"] = 2;
  rejected(d, "requirement.probability.below_min_max");
  d = tiny();
  d["requirement"]["probability"]["early_max"] = 0;
  rejected(d, "requirement.probability.early_max");
  d = tiny();
  d["requirement"]["probability"]["dud_max"] = 0.5;
  rejected(d, "requirement.probability.dud_max");
  d = tiny();
  d["requirement"]["probability"].erase("early_max");
  rejected(d, "requirement.probability.early_max");
  d = tiny();
  d["requirement"]["probability"]["min_double_contact_clearance_mm"] = -0.01;
  rejected(d, "requirement.probability.min_double_contact_clearance_mm");
  d = tiny();
  d["requirement"]["probability"]["min_double_contact_clearance_mm"] = "0.01";
  rejected(d, "requirement.probability.min_double_contact_clearance_mm");
  d = tiny();
  d["requirement"]["probability"]["method"] = "subset";
  rejected(d, "requirement.probability.method");
  d = tiny();
  d["requirement"]["probability"]["estimator"] = "weibull";
  rejected(d, "requirement.probability.estimator");
  d = tiny();
  d["requirement"]["probability"]["samples"] = 1;
  rejected(d, "requirement.probability.samples");
  d = tiny();
  d["requirement"]["probability"]["verify"]["seed"] = 2026;
  rejected(d, "requirement.probability.verify.seed");
  d = tiny();
  d["requirement"]["probability"]["verify"]["p0"] = 0.1;
  rejected(d, "requirement.probability.verify");
  d = tiny();
  d.erase("inputs");
  rejected(d, "inputs");
  d = tiny();
  d["requirement"].erase("probability");
  d["requirement"]["target_distance_m"] = 36.0;
  rejected(d, "inputs");
  d = tiny();
  d["mode"] = "pareto";
  d["pareto"] = {{"samples", 4}};
  rejected(d, "requirement.probability");
}

// Guards nominal_document keeping the candidate's pallet constructed (docs/reliability.md 6.1): c
// and the angles are not keys of the candidate's document (their tolerances are deviations of the
// constructed pallet), and a density no part of the variants run is made of is refused; a density
// that acts in a second variant is accepted (the file then fails only at its planned size).
TEST_CASE("rbdo: c is a deviation of the constructed pallet - keys without effect exit 2") {
  Scratch s("rbdo_keys");
  auto run = [&](const json& doc) {
    return run_sadfor(s, "optimize '" + s.write("bad.json", doc.dump()) + "' --out '" + s.path("o").string() + "'", 60);
  };
  json d = tiny();
  d["inputs"][2]["key"] = "design.c_mm";
  check_rejected(run(d), "inputs[2].key: value \"design.c_mm\": is not a key of the base simulate document: the base constructs "
                         "its pallet from lambda and L' in every sample; put the tolerance on design.c_deviation_mm");
  d = tiny();
  d["inputs"][1] = json::parse(R"({"key": "materials.densities.noryl_gf", "distribution": "uniform", "lower": 1.3, "upper": 1.4})");
  check_rejected(run(d), "inputs[1].key: value \"materials.densities.noryl_gf\": has no effect: no part is made of noryl_gf");
  d["variants"] = {"V2", "V3"};
  d["requirement"]["probability"]["samples"] = 1000000;
  check_rejected(run(d), "requirement.probability.samples");
}

TEST_CASE("rbdo: the verification's uq summary names each case's impact law under impact_laws") {
  Scratch s("rbdo_laws");
  json d = fixed_design(4.255, 95.0, 2.275);
  d["base"]["model"].erase("impact_law");
  d["impact_laws"] = json::array({"newton", "paper"});
  const RbdoRun r = run_rbdo(s, "o", d);
  INFO(r.run.out << r.run.err);
  REQUIRE((r.run.status == 0 || r.run.status == 3));
  const json vs = json::parse(read(s.path("o/verification/summary.json")));
  REQUIRE(vs.at("cases").size() == 2);
  CHECK(vs.at("cases")[0].at("impact_law") == "newton");
  CHECK(vs.at("cases")[1].at("impact_law") == "paper");
  CHECK(vs.at("cases")[1].at("name").get<std::string>().find("[paper]") != std::string::npos);
}
