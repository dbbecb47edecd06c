// End-to-end tests of the reliability requirement of `sadfor optimize` (commands/optimize/rbdo): a tiny
// reliability optimization reports the in-sample and the fresh probability with their seeds and
// intervals, gives the same files on 1 and 2 threads and after --resume, and bad reliability input
// exits 2 naming the key path.
#include <catch2/catch.hpp>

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

}  // namespace

TEST_CASE("rbdo: a tiny reliability optimization reports in-sample and fresh probabilities, thread-count independent") {
  Scratch s("rbdo_tiny");
  const std::string file = s.write("tiny.json", tiny().dump());
  const Run r1 = run_sadfor(s, "optimize '" + file + "' --out '" + s.path("t1").string() + "' --threads 1 --quiet", 120);
  INFO(r1.err);
  REQUIRE(r1.status == 0);
  const Run r2 = run_sadfor(s, "optimize '" + file + "' --out '" + s.path("t2").string() + "' --threads 2 --quiet", 120);
  REQUIRE(r2.status == 0);
  const json b1 = json::parse(read(s.path("t1/best.json")));
  // Byte-identical apart from nothing: timings and the thread count are printed, not written.
  CHECK(read(s.path("t1/best.json")) == read(s.path("t2/best.json")));
  CHECK_FALSE(b1.contains("seconds"));
  CHECK(read(s.path("t1/history.csv")) == read(s.path("t2/history.csv")));

  const json& rel = b1.at("reliability");
  CHECK(rel.at("p_target") == 1e-3);
  CHECK(rel.at("threshold_calibers") == Approx(400));
  const json& in = rel.at("in_sample");
  const json& fresh = rel.at("verification");
  CHECK(in.at("seed") == 2026);
  CHECK(fresh.at("seed") == 2027);
  CHECK(in.at("samples") == 8);
  CHECK(fresh.at("samples") == 16);
  // The in-sample count at the chosen design is the optimizer's own judgement of it, and each
  // probability is k/N with a Clopper-Pearson interval around it.
  const json& c = in.at("cases")[0];
  CHECK(c.at("p_below_min").at("estimate").get<double>() == Approx(c.at("below").get<double>() / 8.0));
  for (const json* p : {&in.at("p_below_min"), &fresh.at("p_below_min")}) {
    CHECK(p->at("method") == "clopper_pearson");
    CHECK(p->at("lower95").get<double>() <= p->at("estimate").get<double>());
    CHECK(p->at("upper95").get<double>() >= p->at("estimate").get<double>());
    CHECK(p->at("upper95").get<double>() > 0);
  }
  CHECK(b1.at("simulations_per_evaluation") == 8);
  CHECK(b1.at("evaluations").get<int>() >= 1);
  CHECK(b1.at("evaluations").get<int>() <= 4);
  CHECK(b1.at("seeds").at("sample") == 2026);
  // history.csv: a header and one row per design.
  const std::string h = read(s.path("t1/history.csv"));
  CHECK(std::count(h.begin(), h.end(), '\n') == b1.at("evaluations").get<int>() + 1);
  CHECK(h.find("c_below_min") != std::string::npos);
  // The ready simulate document of the chosen design runs on its own.
  CHECK(fs::exists(s.path("t1/best.input.json")));

  // Resumed from the log, nothing is simulated again and the result is the same.
  const Run r3 = run_sadfor(s, "optimize '" + file + "' --out '" + s.path("t1").string() + "' --threads 2 --resume", 120);
  REQUIRE(r3.status == 0);
  CHECK(r3.out.find("reused from the log") != std::string::npos);
  CHECK(json::parse(read(s.path("t1/best.json"))) == b1);
}

TEST_CASE("rbdo: subset simulation as the verification of the chosen design") {
  Scratch s("rbdo_subset");
  json d = tiny();
  d["requirement"]["probability"]["verify"] = {{"method", "subset"}, {"samples_per_level", 20}, {"max_levels", 2}, {"seed", 7}};
  const Run r = run_sadfor(s, "optimize '" + s.write("t.json", d.dump()) + "' --out '" + s.path("o").string() + "' --quiet", 120);
  INFO(r.err);
  REQUIRE(r.status == 0);
  const json v = json::parse(read(s.path("o/best.json"))).at("reliability").at("verification");
  CHECK(v.at("method") == "subset");
  CHECK(v.at("seed") == 7);
  const json& p = v.at("p_below_min");
  CHECK(p.at("method") == "subset");
  CHECK(p.at("evaluations").get<int>() >= 20);
  CHECK(p.at("evaluations").get<int>() <= 20 + 2 * 18);
  CHECK(p.contains("cov"));
  CHECK(p.at("upper95").get<double>() >= p.at("estimate").get<double>());
  // Without reaching the failure domain the estimate is only an upper bound, and says so.
  if (!p.at("reached_failure_domain").get<bool>()) CHECK(r.out.find("upper bound") != std::string::npos);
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
  d["requirement"]["probability"]["below_min_max"] = 2;
  rejected(d, "requirement.probability.below_min_max");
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
