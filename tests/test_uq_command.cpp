// End-to-end tests of `sadfor uq` (commands/uq/uq, commands/uq/uq_outputs) on tiny samples of the realised 76 mm
// design: the summary's keys and counts, failure modes kept apart (a runaway early whatever its s, a
// stalled run a dud, an invalid sampled input invalid), bit-identical outputs for 1 and 2 threads and after --resume, each method's
// own entries, and bad uq files rejected with exit 2 and one line naming the key path.
#include <catch2/catch.hpp>

#include <csignal>
#include <cstdio>
#include <sys/stat.h>
#include <thread>

#include <nlohmann/json.hpp>

#include "io/config_json.h"
#include "optimizer/evaluation_log.h"
#include "tests/cli_support.h"

using namespace sadfor_test;
using nlohmann::json;

namespace {

/// Two uncertain inputs on the realised design, 16 Monte Carlo points: about 0.3 s of simulation.
json small_uq() {
  return json::parse(R"({
    "name": "small",
    "base": {"design": {"variant": "V2", "b_mm": 4.25, "L_prime_mm": 2.3, "lambda_deg": 94.57,
                        "alpha_en_deg": 42.71, "alpha_ex_deg": 30.28, "c_mm": 3.33},
             "model": {"restitution": 0.3, "impact_law": "paper", "stop_on_tooth_skip": false}},
    "cases": [{"name": "min", "launch": {"spin_rpm": 7000, "muzzle_velocity_mps": 222, "caliber_mm": 76}}],
    "requirement": {"min_calibers": 400},
    "inputs": [{"key": "design.b_mm", "distribution": "normal", "tolerance_3sigma": 0.01},
               {"key": "model.restitution", "distribution": "uniform", "lower": 0.0, "upper": 0.4}],
    "method": {"name": "monte_carlo", "samples": 16, "seed": 3}
  })");
}

Run run_uq(const Scratch& s, const json& doc, const std::string& out, const std::string& extra = "") {
  const std::string file = s.write(out + ".json", doc.dump());
  return run_sadfor(s, "uq '" + file + "' --out '" + s.path(out).string() + "' --quiet " + extra, 300);
}

json summary_of(const Scratch& s, const std::string& out) { return json::parse(read(s.path(out + "/summary.json"))); }

/// summary.json without its log_audit block, which says what this run's audit checked (a resume
/// reports its own seed and counts); everything else equals an uninterrupted run's, byte for byte.
std::string without_log_audit(std::string text) {
  const std::size_t at = text.find("\n  \"log_audit\": {");
  REQUIRE(at != std::string::npos);
  const std::size_t end = text.find("\n  }", at);
  REQUIRE(end != std::string::npos);
  return text.erase(at, end + 4 - at);
}

std::size_t csv_rows(const Scratch& s, const std::string& out) {
  const std::string t = read(s.path(out + "/samples.csv"));
  return static_cast<std::size_t>(std::count(t.begin(), t.end(), '\n')) - 1;
}

void check_probability(const json& p) {
  for (const char* k : {"estimate", "lower95", "upper95", "method"}) CHECK(p.contains(k));
  CHECK(p.at("lower95").get<double>() <= p.at("estimate").get<double>());
  CHECK(p.at("estimate").get<double>() <= p.at("upper95").get<double>());
}

}  // namespace

TEST_CASE("uq: a Monte Carlo run writes the documented summary keys") {
  Scratch s("uq_keys");
  const Run r = run_uq(s, small_uq(), "o");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const json j = summary_of(s, "o");
  CHECK(j.at("evaluations") == 16);
  CHECK(csv_rows(s, "o") == 16);
  CHECK(j.at("input").at("uq").at("name") == "small");
  CHECK(j.at("method").at("seed") == 3);
  CHECK(j.at("requirement").at("failure_modes").get<std::string>().find("dud") != std::string::npos);
  CHECK(!j.at("requirement").contains("non_armed_counts_below_min"));
  for (const json* b : {&j.at("cases")[0], &j.at("all_cases")}) {
    CHECK(b->at("evaluations") == 16);
    std::size_t total = 0;
    for (const auto& [k, v] : b->at("statuses").items()) total += v.get<std::size_t>();
    CHECK(total == 16);
    for (const char* q : {"safety_distance_m", "arming_time_s", "revolutions_to_arm"}) {
      const json& m = b->at("statistics").at(q);
      CHECK(m.contains("mean"));
      CHECK(m.contains("std"));
      for (const char* p : {"0.001", "0.01", "0.05", "0.5", "0.95", "0.99"}) CHECK(m.at("quantiles").contains(p));
    }
    for (const char* p : {"early", "dud", "late", "invalid", "failure", "late_or_dud", "below_min", "above_max"})
      check_probability(b->at("probabilities").at(p));
    // below_min and above_max are early and late under their older names.
    CHECK(b->at("probabilities").at("below_min").at("same_as") == "early");
    CHECK(b->at("probabilities").at("below_min").at("estimate") == b->at("probabilities").at("early").at("estimate"));
  }
  // The estimate is the fraction of rows of samples.csv that fail early, recounted here.
  const std::string csv = read(s.path("o/samples.csv"));
  std::istringstream lines(csv);
  std::string line;
  std::getline(lines, line);
  CHECK(line.find(",status,failure_mode,arming_time_s,") != std::string::npos);
  std::size_t early = 0;
  while (std::getline(lines, line)) {
    std::vector<std::string> f;
    std::stringstream ls(line);
    for (std::string x; std::getline(ls, x, ',');) f.push_back(x);
    REQUIRE(f.at(7) == "armed");
    CHECK(f.at(8) == (std::stod(f.at(12)) < 400.0 ? "early" : "none"));
    early += std::stod(f.at(12)) < 400.0;
  }
  CHECK(j.at("cases")[0].at("probabilities").at("early").at("count") == early);
  CHECK(fs::exists(s.path("o/summary.md")));
}

TEST_CASE("uq: outputs are identical on 1 and 2 threads and after --resume") {
  Scratch s("uq_threads");
  json d = small_uq();
  REQUIRE(run_uq(s, d, "one", "--threads 1").status == 0);
  REQUIRE(run_uq(s, d, "two", "--threads 2").status == 0);
  CHECK(read(s.path("one/summary.json")).size() > 100);
  const auto strip = [](std::string t) {  // the file name differs (one.json, two.json)
    for (const char* n : {"one.json", "two.json"})
      for (std::size_t p; (p = t.find(n)) != std::string::npos;) t.replace(p, 8, "X.json");
    return t;
  };
  CHECK(strip(read(s.path("one/summary.json"))) == strip(read(s.path("two/summary.json"))));
  CHECK(read(s.path("one/samples.csv")) == read(s.path("two/samples.csv")));

  // Resume: the log holds every evaluation, nothing is run again and the outputs do not change.
  const std::string before = read(s.path("two/summary.json"));
  const Run again = run_uq(s, d, "two", "--threads 2 --resume");
  REQUIRE(again.status == 0);
  CHECK(again.out.find("0 run, 16 reused") != std::string::npos);
  CHECK(again.out.find("log audit: 8 of 16 reused records re-run (sample 8, seed ") != std::string::npos);
  CHECK(without_log_audit(read(s.path("two/summary.json"))) == without_log_audit(before));
  const json audited = summary_of(s, "two").at("log_audit");
  CHECK(audited.at("status") == "bit-identical");
  CHECK(audited.at("reused") == 16);
  CHECK(audited.at("audited") == 8);
  CHECK(audited.at("seed").is_number_unsigned());

  // A killed run: the header, 8 whole records and a torn ninth line. The 8 are reused, the rest run again.
  const std::string log = read(s.path("two/evaluations.log"));
  std::size_t cut = 0;
  for (int k = 0; k < 9; ++k) cut = log.find('\n', cut) + 1;
  std::ofstream(s.path("two/evaluations.log"), std::ios::binary | std::ios::trunc) << log.substr(0, cut) << log.substr(cut, 40);
  const Run torn = run_uq(s, d, "two", "--threads 2 --resume");
  REQUIRE(torn.status == 0);
  CHECK(torn.out.find("8 run, 8 reused") != std::string::npos);
  CHECK(without_log_audit(read(s.path("two/summary.json"))) == without_log_audit(before));
  CHECK(summary_of(s, "two").at("log_audit").at("reused") == 8);
  CHECK(read(s.path("one/samples.csv")) == read(s.path("two/samples.csv")));

  // A rerun that gives neither --resume nor --restart would truncate the log: refused.
  const Run plain = run_uq(s, d, "two", "--threads 2");
  CHECK(plain.status == 2);
  CHECK(plain.err.find("pass --resume to reuse them or --restart to discard them") != std::string::npos);
  const Run restart = run_uq(s, d, "two", "--threads 2 --restart");
  REQUIRE(restart.status == 0);
  CHECK(restart.out.find("16 run, 0 reused") != std::string::npos);
  CHECK(read(s.path("two/summary.json")) == before);  // not resumed: the same log_audit as the first run
}

TEST_CASE("uq: a stalled run is a dud and an invalid sampled input invalid, neither early") {
  Scratch s("uq_failures");
  json d = small_uq();
  // mu in [0.45, 0.99]: the runs stall. b in [4.2, 4.8], inside b's own range: with the given
  // pallet a wheel of b above about 4.65 mm overlaps the exit arm at the start, which the geometry
  // rules refuse (invalid_input). (A marginal reaching outside its key's range is refused before
  // anything runs.)
  d["inputs"][0] = json::parse(R"({"key": "design.b_mm", "distribution": "uniform", "lower": 4.2, "upper": 4.8})");
  d["inputs"][1] = json::parse(R"({"key": "model.mu", "distribution": "uniform", "lower": 0.45, "upper": 0.99})");
  d["method"]["samples"] = 12;
  const Run r = run_uq(s, d, "o");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const json j = summary_of(s, "o");
  const json& st = j.at("cases")[0].at("statuses");
  CHECK(st.value("invalid_input", 0) > 0);
  CHECK(st.value("stalled", 0) > 0);
  std::size_t armed = st.value("armed", 0);
  const json& p = j.at("cases")[0].at("probabilities");
  // A stall never arms (dud); a refused input is a model failure (invalid); both are failures, neither early.
  CHECK(p.at("dud").at("count") == st.at("stalled"));
  CHECK(p.at("invalid").at("count") == st.at("invalid_input"));
  CHECK(p.at("early").at("count").get<std::size_t>() <= armed);
  CHECK(p.at("failure").at("count").get<std::size_t>() ==
        p.at("early").at("count").get<std::size_t>() + p.at("dud").at("count").get<std::size_t>() + p.at("invalid").at("count").get<std::size_t>());
  CHECK(p.at("late_or_dud").at("count") == p.at("dud").at("count"));
  CHECK(j.at("cases")[0].at("statistics").at("safety_distance_m").at("count") == armed);
  CHECK(csv_rows(s, "o") == 12);
  // A stalled row carries no arming time or distance (zeros would read as an arming at the muzzle).
  const std::string csv = read(s.path("o/samples.csv"));
  CHECK(csv.find(",stalled,dud,,,,,") != std::string::npos);
  CHECK(csv.find(",invalid_input,invalid,,,,,") != std::string::npos);
  CHECK(csv.find(",stalled,dud,0") == std::string::npos);
}

TEST_CASE("uq: a runaway is early whatever its s, and samples.csv keeps its s in round-trip precision") {
  Scratch s("uq_runaway");
  json d = small_uq();
  // The 105 mm deterministic optimum (V3, Newton law) runs away for some friction and restitution
  // values; the runaways arm near 41 calibres, above this minimum of 30: still early.
  d["base"] = json::parse(R"({"design": {"variant": "V3", "b_mm": 4.1789, "L_prime_mm": 2.2838, "lambda_deg": 95.059},
      "model": {"restitution": 0.3, "impact_law": "newton", "stop_on_tooth_skip": false, "rel_tol": 1e-6}})");
  d["cases"][0] = json::parse(R"({"name": "105", "launch": {"spin_rpm": 5120, "muzzle_velocity_mps": 201, "caliber_mm": 105}})");
  d["requirement"]["min_calibers"] = 30;
  d["inputs"][0] = json::parse(R"({"key": "model.mu1", "distribution": "uniform", "lower": 0.05, "upper": 0.15})");
  d["inputs"][1] = json::parse(R"({"key": "model.restitution", "distribution": "uniform", "lower": 0.2, "upper": 0.4})");
  const Run r = run_uq(s, d, "o");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const json j = summary_of(s, "o");
  const std::size_t runaways = j.at("cases")[0].at("statuses").value("runaway", 0);
  REQUIRE(runaways > 0);
  CHECK(j.at("cases")[0].at("probabilities").at("early").at("count") == runaways);
  std::istringstream lines(read(s.path("o/samples.csv")));
  std::string line;
  std::getline(lines, line);
  std::size_t seen = 0;
  while (std::getline(lines, line)) {
    std::vector<std::string> f;
    std::stringstream ls(line);
    for (std::string x; std::getline(ls, x, ',');) f.push_back(x);
    // The regulation margin (docs/model.md 9.7): positive for a regular arming, <= 0 where a tooth was lost.
    if (f.at(7) == "armed") CHECK(std::stod(f.at(15)) > 0);
    if (f.at(7) != "runaway") continue;
    CHECK(std::stod(f.at(15)) <= 0);
    ++seen;
    CHECK(f.at(8) == "early");
    const double s_cal = std::stod(f.at(12));
    CHECK(s_cal > 30.0);
    CHECK(s_cal < 60.0);
    // Round trip: the distance read back equals the metres column divided by the calibre exactly
    // as the program computed it (10 significant digits would not).
    CHECK(std::stod(f.at(11)) * 1000.0 / 105.0 == s_cal);
  }
  CHECK(seen == runaways);
  const json& margins = j.at("cases")[0].at("statistics").at("margins").at("engagement_margin_mm");
  CHECK(margins.at("count") == 16);
  CHECK(margins.at("quantiles").at("0.01").get<double>() <= 0);
}

TEST_CASE("uq: subset simulation of both tails with runs that do not arm") {
  Scratch s("uq_subset_failures");
  json d = small_uq();
  // mu up to 0.6 stalls some runs: duds, counted from level 0, and neither early nor late (an
  // adversarial review found the upper tail's limit state aborting on them).
  d["inputs"][1] = json::parse(R"({"key": "model.mu", "distribution": "uniform", "lower": 0.3, "upper": 0.6})");
  d["requirement"]["max_calibers"] = 1500;
  d["method"] = json::parse(R"({"name": "subset", "samples_per_level": 10, "p0": 0.2, "max_levels": 2, "seed": 5})");
  const Run r = run_uq(s, d, "o");
  INFO(r.out << r.err);
  REQUIRE(r.status == 0);
  const json j = summary_of(s, "o");
  const json& c = j.at("cases")[0];
  REQUIRE(c.at("statuses").value("stalled", 0) > 0);
  for (const char* p : {"early", "dud", "late", "invalid", "failure", "late_or_dud"}) check_probability(c.at("probabilities").at(p));
  CHECK(c.at("probabilities").at("dud").at("estimate").get<double>() > 0);
  CHECK(c.at("probabilities").at("failure").at("estimate").get<double>() >= c.at("probabilities").at("dud").at("estimate").get<double>());
}

TEST_CASE("uq: subset simulation reports its c.o.v. and evaluations") {
  Scratch s("uq_subset");
  json d = small_uq();
  // A threshold that about 40 % of the runs miss: level 0 alone reaches the failure domain.
  d["requirement"]["min_calibers"] = 500;
  d["method"] = json::parse(R"({"name": "subset", "samples_per_level": 20, "p0": 0.1, "max_levels": 3, "seed": 5})");
  const Run r = run_uq(s, d, "o");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const json j = summary_of(s, "o");
  const json& p = j.at("cases")[0].at("probabilities").at("early");
  check_probability(p);
  CHECK(p.contains("cov"));
  CHECK(p.at("evaluations").get<std::size_t>() == j.at("evaluations").get<std::size_t>());
  CHECK(csv_rows(s, "o") == j.at("evaluations").get<std::size_t>());
}

TEST_CASE("uq: several cases: per case and over all cases, a point failing in any case fails") {
  Scratch s("uq_cases");
  json d = small_uq();
  d["cases"].push_back(json::parse(R"({"name": "105", "launch": {"spin_rpm": 5120, "muzzle_velocity_mps": 201, "caliber_mm": 105}})"));
  d["requirement"]["min_calibers"] = 480;
  d["method"]["samples"] = 8;
  const Run r = run_uq(s, d, "o");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const json j = summary_of(s, "o");
  CHECK(j.at("evaluations") == 16);
  CHECK(r.out.find(": 16 evaluations (8 points x 2 cases); ") != std::string::npos);
  CHECK(j.at("cases").size() == 2);
  const json& all = j.at("all_cases").at("probabilities").at("early");
  CHECK(all.at("points") == 8);
  const std::size_t c0 = j.at("cases")[0].at("probabilities").at("early").at("count");
  const std::size_t c1 = j.at("cases")[1].at("probabilities").at("early").at("count");
  CHECK(all.at("count").get<std::size_t>() >= std::max(c0, c1));
  CHECK(all.at("count").get<std::size_t>() <= c0 + c1);

  // Subset simulation: one run per case and one on the worst of both.
  d["method"] = json::parse(R"({"name": "subset", "samples_per_level": 20, "p0": 0.1, "max_levels": 2, "seed": 5})");
  const Run rs = run_uq(s, d, "subset");
  INFO(rs.err);
  REQUIRE(rs.status == 0);
  const json js = summary_of(s, "subset");
  CHECK(js.at("subset_runs").size() == 3);
  // The stdout count: the per-case runs' points ran under one case, the worst case's under both.
  INFO(rs.out);
  std::size_t e = 0, p1 = 0, p2 = 0;
  REQUIRE(std::sscanf(rs.out.c_str(), "uq small (subset): %zu evaluations (%zu points x 1 case + %zu points x 2 cases);", &e, &p1, &p2) == 3);
  CHECK(e == js.at("evaluations").get<std::size_t>());
  CHECK(p1 + 2 * p2 == e);
  CHECK(p1 > 0);
  CHECK(p2 > 0);
  check_probability(js.at("all_cases").at("probabilities").at("early"));
}

TEST_CASE("uq: sensitivity gives first and total indices with intervals per input") {
  Scratch s("uq_sensitivity");
  json d = small_uq();
  d["method"] = json::parse(R"({"name": "sensitivity", "samples": 8, "bootstrap": 100, "seed": 1})");
  const Run r = run_uq(s, d, "o");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const json j = summary_of(s, "o");
  CHECK(j.at("evaluations") == 8 * (2 + 2));
  const json& idx = j.at("cases")[0].at("indices");
  REQUIRE(idx.is_object());
  for (const char* k : {"design.b_mm", "model.restitution"})
    for (const char* f : {"first", "total", "first_ci95", "total_ci95"}) CHECK(idx.at(k).contains(f));
  // Restitution moves s by about 60 % over its range, b by a few percent: it dominates.
  CHECK(idx.at("model.restitution").at("total").get<double>() > idx.at("design.b_mm").at("total").get<double>());

  // A threshold that about 40 % of the runs miss: a handful of failing points, too few to resolve
  // the indices of the failure indicator (their bootstrap interval would collapse), so none are given.
  d["requirement"]["min_calibers"] = 500;
  REQUIRE(run_uq(s, d, "few").status == 0);
  const json few = summary_of(s, "few");
  const json& b = few.at("cases")[0];
  const std::size_t failing = b.at("failure_indices_failing_points");
  CHECK(failing > 0);
  CHECK(failing < 30);
  CHECK(b.at("failure_indices").is_null());
  CHECK(b.at("failure_indices_note").get<std::string>().find("not resolved") != std::string::npos);
}

TEST_CASE("uq: corners evaluate every vertex and report the worst") {
  Scratch s("uq_corners");
  json d = small_uq();
  d["method"] = json::parse(R"({"name": "corners"})");
  const Run r = run_uq(s, d, "o");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const json j = summary_of(s, "o");
  CHECK(j.at("evaluations") == 4);
  // Corners draw no random numbers, so no seed is echoed as if it had been used.
  CHECK(j.at("seed").is_null());
  CHECK(j.at("method").at("seed").is_null());
  CHECK(read(s.path("o/summary.md")).find("seed") == std::string::npos);
  const json& w = j.at("cases")[0].at("corners").at("worst");
  // The shortest distance comes with the largest restitution (0.4, the top of its support).
  CHECK(w.at("inputs").at("model.restitution").get<double>() == Approx(0.4));
  // And it is the shortest distance of the four rows of samples.csv.
  std::istringstream lines(read(s.path("o/samples.csv")));
  std::string line;
  std::getline(lines, line);
  double shortest = 1e300;
  while (std::getline(lines, line)) {
    std::vector<std::string> f;
    std::stringstream ls(line);
    for (std::string x; std::getline(ls, x, ',');) f.push_back(x);
    REQUIRE(f.at(7) == "armed");
    shortest = std::min(shortest, std::stod(f.at(11)));
  }
  CHECK(w.at("safety_distance_m").get<double>() == Approx(shortest).epsilon(1e-9));
}

/// The spread of the arming time over a uq run's armed evaluations.
double arming_time_std(const json& summary) {
  return summary.at("all_cases").at("statistics").at("arming_time_s").at("std").get<double>();
}

// Guards base_from keeping the pallet construction inputs (docs/model.md (M9), docs/uq.md 1): the
// base constructs the pallet from the best design's lambda and L', so a tolerance on L' alone
// spreads the runs (with the pallet written as given values, as before, it spread them by 0.00),
// and c takes its tolerance as a deviation of the constructed pallet, centred on 0.
TEST_CASE("uq: base_from keeps lambda and L' as construction inputs - c is a deviation of the constructed pallet") {
  Scratch s("uq_base_from");
  const json best = json::parse(read(fs::path(SADFOR_SOURCE_DIR) / "results/optimize_76mm/best.json"));
  s.write("best.json", best.dump());
  json d = small_uq();
  d.erase("base");
  d["base_from"] = "best.json";
  d["method"] = json::parse(R"({"name": "monte_carlo", "samples": 8, "seed": 5})");
  d["inputs"] = json::parse(R"([{"key": "design.L_prime_mm", "distribution": "normal", "tolerance_3sigma": 0.01}])");
  Run r = run_uq(s, d, "lp");
  INFO(r.err);
  REQUIRE(r.status == 0);
  json j = summary_of(s, "lp");
  const json& base = j.at("input").at("base").at("design");
  CHECK_FALSE(base.contains("c_mm"));
  CHECK(base.at("L_prime_mm") == best.at("design").at("L_prime_mm"));
  CHECK(base.at("lambda_deg") == best.at("design").at("lambda_deg"));
  CHECK(base.at("c_deviation_mm") == 0.0);
  CHECK(j.at("input").at("inputs")[0].at("mean") == best.at("design").at("L_prime_mm"));
  CHECK(arming_time_std(j) > 0);

  d["inputs"] = json::parse(R"([{"key": "design.c_deviation_mm", "distribution": "normal", "tolerance_3sigma": 0.01},
                                {"key": "design.alpha_ex_deviation_deg", "distribution": "normal", "tolerance_3sigma": 0.1}])");
  r = run_uq(s, d, "c");
  REQUIRE(r.status == 0);
  j = summary_of(s, "c");
  CHECK(j.at("input").at("inputs")[0].at("mean") == 0.0);
  CHECK(arming_time_std(j) > 0);

  // The rotor's fixed fraction acts once the rotor's density varies too.
  d["inputs"] = json::parse(R"([{"key": "materials.rotor_fixed_fraction", "distribution": "uniform", "lower": 0.4, "upper": 0.6},
                                {"key": "materials.densities.zinc_alloy", "distribution": "uniform", "lower": 6.402, "upper": 6.798}])");
  r = run_uq(s, d, "f");
  CHECK(r.status == 0);
}

// Guards the refusal of inputs that cannot change a run (docs/uq.md 1): each exits 2 naming the
// key and why, where before it was sampled for nothing.
TEST_CASE("uq: an input whose key has no effect on the run exits 2 naming it") {
  Scratch s("uq_inert");
  auto rejected = [&](const json& doc, const std::string& what) {
    INFO(doc.dump());
    check_rejected(run_uq(s, doc, "bad"), what);
  };
  json d = small_uq();  // the pallet is given
  d["inputs"][0] = json::parse(R"({"key": "design.L_prime_mm", "distribution": "normal", "tolerance_3sigma": 0.01})");
  rejected(d, "inputs[0].key: value \"design.L_prime_mm\": has no effect: the base gives the pallet");
  d["inputs"][0]["key"] = "design.c_deviation_mm";
  rejected(d, "inputs[0].key: value \"design.c_deviation_mm\": is not a key of the base simulate document");
  d["base"]["design"]["c_deviation_mm"] = 0.0;
  rejected(d, "inputs[0].key: value \"design.c_deviation_mm\": has no effect: a deviation applies to a constructed pallet");
  d = small_uq();
  d["inputs"][1] = json::parse(R"({"key": "materials.densities.noryl_gf", "distribution": "uniform", "lower": 1.3, "upper": 1.4})");
  rejected(d, "inputs[1].key: value \"materials.densities.noryl_gf\": has no effect: no part is made of noryl_gf");
  d["inputs"][1] = json::parse(R"({"key": "materials.rotor_fixed_fraction", "distribution": "uniform", "lower": 0.4, "upper": 0.6})");
  rejected(d, "inputs[1].key: value \"materials.rotor_fixed_fraction\": has no effect");
  // A constructed pallet takes c's tolerance as its deviation; the message says so.
  d = small_uq();
  for (const char* k : {"c_mm", "alpha_en_deg", "alpha_ex_deg"}) d["base"]["design"].erase(k);
  d["inputs"][0]["key"] = "design.c_mm";
  rejected(d, "put the tolerance on design.c_deviation_mm");
}

TEST_CASE("uq: bad uq files exit 2 naming the key path") {
  Scratch s("uq_errors");
  auto rejected = [&](const json& doc, const std::string& what) {
    INFO(doc.dump());
    check_rejected(run_uq(s, doc, "bad"), what);
    CHECK_FALSE(fs::exists(s.path("bad/summary.json")));
  };
  json d = small_uq();
  d["inputs"][0]["distribution"] = "gaussian";
  rejected(d, "inputs[0].distribution");
  d = small_uq();
  d["inputs"][0] = json::parse(R"({"key": "design.b_mm", "distribution": "normal", "std": -0.01})");
  rejected(d, "inputs[0].std");
  d = small_uq();
  d["inputs"][0] = json::parse(R"({"key": "design.b_mm", "distribution": "normal", "std": 0})");
  rejected(d, "inputs[0].std");
  d = small_uq();
  d["correlation"] = json::parse("[[1, 1.5], [1.5, 1]]");
  rejected(d, "correlation");
  d = small_uq();
  d["inputs"].push_back(json::parse(R"({"key": "model.mu", "distribution": "uniform", "lower": 0.05, "upper": 0.15})"));
  d["correlation"] = json::parse("[[1, 0.9, 0.9], [0.9, 1, -0.9], [0.9, -0.9, 1]]");  // symmetric, unit diagonal, not positive definite
  rejected(d, "correlation");
  d = small_uq();
  d["inputs"][0]["key"] = "design.variant";
  rejected(d, "inputs[0].key");
  d = small_uq();
  d["inputs"][0]["key"] = "design.no_such_length_mm";
  rejected(d, "inputs[0].key");
  // An integer key takes whole values inside its plausible range; the message names the value.
  d = small_uq();
  d["inputs"].push_back(json::parse(R"({"key": "model.max_events", "distribution": "discrete", "values": [200000, 1000000000]})"));
  rejected(d, "inputs[2].values[1]: value 1000000000: the key model.max_events holds an integer: each value must be a whole "
              "number from 1 to 2000000 (the plausible range of model.max_events");
  d["inputs"][2] = json::parse(R"({"key": "design.n_teeth", "distribution": "discrete", "values": [22, 3000000000]})");
  rejected(d, "inputs[2].values[1]: value 3000000000: the key design.n_teeth holds an integer: each value must be a whole number from 6 to 200");
  d["inputs"][2]["values"] = json::parse("[22, 22.5]");
  rejected(d, "inputs[2].values[1]: value 22.5: the key design.n_teeth holds an integer");
  d["inputs"][2] = json::parse(R"({"key": "design.n_teeth", "distribution": "uniform", "lower": 20, "upper": 24})");
  rejected(d, "inputs[2].distribution: value \"uniform\": the key design.n_teeth holds an integer: it takes a discrete distribution");
  d = small_uq();
  d["inputs"][1]["upper"] = -1.0;
  rejected(d, "inputs[1]");
  d = small_uq();
  d["method"]["name"] = "importance";
  rejected(d, "method.name");
  d = small_uq();
  d["cases"][0]["launch"].erase("caliber_mm");
  rejected(d, "cases[0].launch.caliber_mm");
  d = small_uq();
  d["requirement"]["max_calibers"] = 300;
  rejected(d, "requirement.max_calibers");
  d = small_uq();
  d["base"]["design"]["b_mm"] = -4.0;
  rejected(d, "design.b_mm");
  d = small_uq();
  d["method"] = json::parse(R"({"name": "sensitivity", "samples": 4, "bootstrap": 0, "seed": 1})");
  rejected(d, "method.bootstrap");  // zero resamples would report zero-width intervals
  for (const char* name : {"a\nb", "a,b", "a b", "../up", ""}) {
    d = small_uq();
    d["name"] = name;
    rejected(d, "name: value");
  }
  // Corners take neither a correlation nor a seed: neither would change a corner.
  d = small_uq();
  d["method"] = json::parse(R"({"name": "corners"})");
  d["correlation"] = json::parse("[[1, 0.5], [0.5, 1]]");
  rejected(d, "correlation: value [[1,0.5],[0.5,1]]: corners span the box of each input's marginal alone");
  d.erase("correlation");
  d["method"]["seed"] = 7;
  rejected(d, "method.seed: value 7: corners draw no random numbers");
  // Conflicting flags are refused before --out is created.
  const Run both = run_uq(s, small_uq(), "flags", "--resume --restart");
  CHECK(both.status == 2);
  CHECK_FALSE(fs::exists(s.path("flags")));
}

TEST_CASE("uq: one directory holds one run: a restart removes figures it no longer draws - optimize refuses it") {
  Scratch s("uq_directory");
  json d = small_uq();
  REQUIRE(run_uq(s, d, "o").status == 0);
  REQUIRE(fs::exists(s.path("o/uq_histogram.png")));
  REQUIRE(fs::exists(s.path("o/uq_histogram.dat")));
  // The same study with every sampled b invalid (the wheel overlaps the given pallet; inside b's own
  // range): no armed run, no histogram to draw.
  d["inputs"][0] = json::parse(R"({"key": "design.b_mm", "distribution": "uniform", "lower": 5.2, "upper": 6})");
  const Run again = run_uq(s, d, "o", "--restart");
  INFO(again.out << again.err);
  REQUIRE(again.status == 0);
  CHECK_FALSE(fs::exists(s.path("o/uq_histogram.png")));
  CHECK_FALSE(fs::exists(s.path("o/uq_histogram.dat")));
  CHECK(fs::exists(s.path("o/summary.json")));
  // Another command's outputs need a directory of their own.
  const std::string opt_file = (fs::path(SADFOR_SOURCE_DIR) / "studies" / "optimize_76mm.json").string();
  const Run o = run_sadfor(s, "optimize '" + opt_file + "' --out '" + s.path("o").string() + "' --restart --quiet");
  CHECK(o.status == 2);
  CHECK(o.err.find("holds the outputs of the uq study") != std::string::npos);
}

TEST_CASE("uq: the requirement's margin is a fraction, margin_fraction (or its documented name margin), never both") {
  Scratch s("uq_margin_fraction");
  json d = small_uq();
  d["method"]["samples"] = 2;
  d["requirement"]["margin_fraction"] = 0.25;
  REQUIRE(run_uq(s, d, "new").status == 0);
  CHECK(summary_of(s, "new").at("requirement").at("margin_fraction") == 0.25);
  CHECK(summary_of(s, "new").at("requirement").at("threshold_calibers") == 500.0);
  d["requirement"].erase("margin_fraction");
  d["requirement"]["margin"] = 0.25;
  REQUIRE(run_uq(s, d, "old").status == 0);
  CHECK(summary_of(s, "old").at("requirement").at("threshold_calibers") == 500.0);
  d["requirement"]["margin_fraction"] = 0.25;
  check_rejected(run_uq(s, d, "both"), "requirement.margin: value 0.25: give margin_fraction or its older name margin, not both");
  d["requirement"].erase("margin");
  d["requirement"]["margin_fraction"] = 1.5;
  check_rejected(run_uq(s, d, "big"), "requirement.margin_fraction: value 1.5: must be in [0, 1)");
}

TEST_CASE("uq: impact_laws runs every case under every listed law and the requirement over all of them") {
  Scratch s("uq_laws");
  json d = small_uq();
  d["base"]["model"].erase("impact_law");
  d["impact_laws"] = json::array({"newton", "paper"});
  d["method"]["samples"] = 8;
  const Run r = run_uq(s, d, "o");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const json j = summary_of(s, "o");
  REQUIRE(j.at("cases").size() == 2);
  CHECK(j.at("cases")[0].at("name") == "min [newton]");
  CHECK(j.at("cases")[0].at("impact_law") == "newton");
  CHECK(j.at("cases")[1].at("name") == "min [paper]");
  CHECK(j.at("cases")[1].at("impact_law") == "paper");
  CHECK(j.at("evaluations") == 16);
  // The law acts: the same 8 points arm at other distances under the two laws.
  const double m0 = j.at("cases")[0].at("statistics").at("safety_distance_m").at("mean");
  const double m1 = j.at("cases")[1].at("statistics").at("safety_distance_m").at("mean");
  CHECK(std::abs(m0 - m1) > 0.01 * m0);
  // A point fails the requirement when it fails under either law.
  const std::size_t c0 = j.at("cases")[0].at("probabilities").at("failure").at("count");
  const std::size_t c1 = j.at("cases")[1].at("probabilities").at("failure").at("count");
  const std::size_t all = j.at("all_cases").at("probabilities").at("failure").at("count");
  CHECK(all >= std::max(c0, c1));
  CHECK(all <= c0 + c1);

  json dup = d;
  dup["impact_laws"] = json::array({"paper", "paper"});
  check_rejected(run_uq(s, dup, "dup"), "impact_laws[1]: value \"paper\": impact law listed twice");
  json unknown = d;
  unknown["impact_laws"] = json::array({"newton", "elastic"});
  check_rejected(run_uq(s, unknown, "unknown"), "impact_laws[1]: case \"min\":");
  json empty = d;
  empty["impact_laws"] = json::array();
  check_rejected(run_uq(s, empty, "empty"), "impact_laws: value []: must be an array of 1 to 3 impact laws");
}

TEST_CASE("uq: without gnuplot the data and one notice line, no image") {
  Scratch s("uq_no_gnuplot");
  const std::string file = s.write("small.json", small_uq().dump());
  const std::string cmd = "PATH=/nonexistent '" + std::string(SADFOR_BINARY) + "' uq '" + file + "' --out '" + s.path("g").string() +
                          "' --quiet >/dev/null 2>'" + s.path("g.err").string() + "'";
  REQUIRE(std::system(cmd.c_str()) == 0);
  CHECK(fs::exists(s.path("g/samples.csv")));
  CHECK(fs::exists(s.path("g/summary.json")));
  CHECK_FALSE(fs::exists(s.path("g/uq_cdf.png")));
  const std::string err = read(s.path("g.err"));
  CHECK(err == "sadfor: gnuplot not found; the plots were skipped (the tables, CSV and JSON files are written)\n");
}

namespace {

/// A forger who knows the record rule (it is in the source): every record's safety distance
/// doubled and its corruption check recomputed, so that every check still matches.
std::string forge_doubled_distances(const std::string& log) {
  std::istringstream in(log);
  std::string line, out;
  while (std::getline(in, line)) {
    json j = json::parse(line);
    if (j.contains("result")) {  // not the header
      json& r = j["result"];
      r["safety_distance_m"] = 2.0 * r.at("safety_distance_m").get<double>();
      const std::string bytes = std::string(sadfor::opt::kLogFormat) + '\n' + std::string(sadfor::opt::kModelVersion) + '\n' +
                                j.at("key").get<std::string>() + '\n' + j.at("patch").dump() + '\n' + r.dump();
      j["check"] = sadfor::opt::key_hex(sadfor::opt::fnv1a64(bytes));
    }
    out += j.dump() + "\n";
  }
  return out;
}

}  // namespace

TEST_CASE("uq: --resume refuses a forged log whose corruption checks were recomputed") {
  Scratch s("uq_forged_log");
  const json d = small_uq();
  REQUIRE(run_uq(s, d, "o").status == 0);
  const std::string summary = read(s.path("o/summary.json"));
  const std::string log = read(s.path("o/evaluations.log"));
  const std::string forged = forge_doubled_distances(log);
  REQUIRE(forged != log);
  s.write("o/evaluations.log", forged);
  const Run again = run_uq(s, d, "o", "--resume");
  check_rejected(again, "evaluations.log");
  CHECK(again.err.find("record") != std::string::npos);
  CHECK(read(s.path("o/summary.json")) == summary);  // nothing written from the forged numbers

  // The genuine log passes; a seed given to repeat an audit is reported, a malformed one refused.
  s.write("o/evaluations.log", log);
  const auto resume_with_seed = [&](const std::string& seed) {
    const std::string cmd = "SADFOR_LOG_AUDIT_SEED='" + seed + "' '" + std::string(SADFOR_BINARY) + "' uq '" + s.path("o.json").string() +
                            "' --out '" + s.path("o").string() + "' --quiet --resume >'" + s.path("out.txt").string() + "' 2>'" +
                            s.path("err.txt").string() + "'";
    const int raw = std::system(cmd.c_str());
    return Run{WIFEXITED(raw) ? WEXITSTATUS(raw) : -1, read(s.path("out.txt")), read(s.path("err.txt"))};
  };
  const Run seeded = resume_with_seed("12345");
  INFO(seeded.err);
  CHECK(seeded.status == 0);
  CHECK(seeded.out.find("(sample 8, seed 12345; the log holds 16 records), all bit-identical") != std::string::npos);
  CHECK(summary_of(s, "o").at("log_audit").at("seed") == 12345);
  CHECK(without_log_audit(read(s.path("o/summary.json"))) == without_log_audit(summary));
  const std::string resumed = read(s.path("o/summary.json"));
  check_rejected(resume_with_seed("12x"), "SADFOR_LOG_AUDIT_SEED: value \"12x\"");
  CHECK(read(s.path("o/summary.json")) == resumed);
}

TEST_CASE("uq: --resume refuses a forged reused record hidden among genuine records it does not reuse (issue 22 review)") {
  Scratch s("uq_diluted_log");
  json d = small_uq();
  d["method"]["samples"] = 6;
  REQUIRE(run_uq(s, d, "o").status == 0);
  const std::string summary = read(s.path("o/summary.json"));
  // 58 genuine records of other inputs (another seed): this run never reuses them.
  json other = small_uq();
  other["method"]["samples"] = 58;
  other["method"]["seed"] = 11;
  REQUIRE(run_uq(s, other, "other").status == 0);
  std::istringstream own(read(s.path("o/evaluations.log"))), theirs(read(s.path("other/evaluations.log")));
  std::string line, log;
  for (int n = 0; std::getline(own, line); ++n) log += n == 1 ? forge_doubled_distances(line + "\n") : line + "\n";
  for (int n = 0; std::getline(theirs, line); ++n)
    if (n > 0) log += line + "\n";  // the same header (the same base) is not repeated
  s.write("o/evaluations.log", log);
  // Drawn from all 64 records, a sample of 8 meets the forged one for about one seed in 8; drawn
  // from the 6 reused ones, it always does.
  for (const char* seed : {"1", "2", "3", "4", "5"}) {
    const std::string cmd = "SADFOR_LOG_AUDIT_SEED=" + std::string(seed) + " '" + std::string(SADFOR_BINARY) + "' uq '" +
                            s.path("o.json").string() + "' --out '" + s.path("o").string() + "' --quiet --resume >'" +
                            s.path("out.txt").string() + "' 2>'" + s.path("err.txt").string() + "'";
    const int raw = std::system(cmd.c_str());
    const Run again{WIFEXITED(raw) ? WEXITSTATUS(raw) : -1, read(s.path("out.txt")), read(s.path("err.txt"))};
    INFO("seed " << seed << ": " << again.out);
    check_rejected(again, "does not reproduce");
    CHECK(again.err.find("safety_distance_m") != std::string::npos);
    CHECK(read(s.path("o/summary.json")) == summary);
  }
}

TEST_CASE("uq: a resume whose audit the test hook turned off says so in summary.json (issue 22 review)") {
  Scratch s("uq_audit_hook");
  const json d = small_uq();
  REQUIRE(run_uq(s, d, "o").status == 0);
  const std::string cmd = "SADFOR_TEST_SKIP_LOG_AUDIT=1 '" + std::string(SADFOR_BINARY) + "' uq '" + s.path("o.json").string() + "' --out '" +
                          s.path("o").string() + "' --quiet --resume >'" + s.path("out.txt").string() + "' 2>'" + s.path("err.txt").string() + "'";
  const int raw = std::system(cmd.c_str());
  INFO(read(s.path("err.txt")));
  REQUIRE(WIFEXITED(raw));
  REQUIRE(WEXITSTATUS(raw) == 0);
  CHECK(read(s.path("out.txt")).find("log audit: skipped (test hook SADFOR_TEST_SKIP_LOG_AUDIT=1)") != std::string::npos);
  // A run without an audit never reads as audited.
  const json audit = summary_of(s, "o").at("log_audit");
  CHECK(audit.at("status").get<std::string>().find("skipped by the test hook SADFOR_TEST_SKIP_LOG_AUDIT=1") == 0);
  CHECK(audit.at("reused") == 16);
  CHECK(audit.at("audited") == 0);
  CHECK(audit.at("seed").is_null());
}

// A resume needs memory for its index of the log, not for the log's text: under an address-space
// limit well below twice the log's size the resume still runs. Not under AddressSanitizer, whose
// shadow memory does not fit under such a limit.
#if defined(__SANITIZE_ADDRESS__)
#define SADFOR_MEMORY_LIMIT_TESTS 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SADFOR_MEMORY_LIMIT_TESTS 0
#endif
#endif
#ifndef SADFOR_MEMORY_LIMIT_TESTS
#define SADFOR_MEMORY_LIMIT_TESTS 1
#endif
#if SADFOR_MEMORY_LIMIT_TESTS
TEST_CASE("uq: --resume of a log larger than its memory limit streams the log") {
  Scratch s("uq_log_memory");
  const json d = small_uq();
  REQUIRE(run_uq(s, d, "o", "--threads 1").status == 0);
  const std::string summary = read(s.path("o/summary.json"));
  // Records of other inputs (never reused here) until the log holds 160 MB.
  constexpr off_t kLogBytes = 160LL << 20;
  const std::string path = s.path("o/evaluations.log").string();
  {
    sadfor::opt::EvaluationLog log(path, true);
    json doc = sadfor::app::input_to_json(sadfor::app::input_from_json(sadfor::app::default_input_json()));
    sadfor::SimulationResult r;
    r.status = sadfor::RunStatus::Armed;
    r.safety_distance_m = 30.0;
    struct stat st {};
    for (long i = 0; ::stat(path.c_str(), &st) == 0 && st.st_size < kLogBytes; ++i) {
      doc["design"]["b_mm"] = 4.0 + 1e-7 * static_cast<double>(i);
      r.arming_time_s = 0.1 + 1e-9 * static_cast<double>(i);
      log.append(doc.dump(), r);
    }
  }
  // 240 MB of address space: the sadfor process itself takes about a third of it.
  const std::string file = s.write("o.json", d.dump());
  const std::string cmd = "(ulimit -v 245760; SADFOR_TEST_SKIP_LOG_AUDIT=1 '" + std::string(SADFOR_BINARY) + "' uq '" + file +
                          "' --out '" + s.path("o").string() + "' --quiet --resume --threads 1) >'" + s.path("out.txt").string() +
                          "' 2>'" + s.path("err.txt").string() + "'";
  const int raw = std::system(cmd.c_str());
  INFO(read(s.path("err.txt")));
  REQUIRE(WIFEXITED(raw));
  CHECK(WEXITSTATUS(raw) == 0);
  CHECK(read(s.path("out.txt")).find("0 run, 16 reused") != std::string::npos);
  CHECK(without_log_audit(read(s.path("o/summary.json"))) == without_log_audit(summary));
}

// What a run keeps per evaluation is what its outputs need (a status, a few numbers, the point's
// inputs), about 150 bytes, so the 2e6 evaluations of the work bound run and resume in well under
// 1 GB. Here 10 000 evaluations, each a one-event run (model.max_events 1: a dud at once), run and
// then resume under an address-space limit of 48 MB; the process alone needs about 30 MB, and the
// 5 kB per evaluation kept before (the whole result, its log record, the input point twice) did
// not fit (std::bad_alloc).
TEST_CASE("uq: 10000 evaluations run and resume under a 48 MB address-space limit") {
  Scratch s("uq_evaluation_memory");
  json d = small_uq();
  d["base"]["model"]["max_events"] = 1;
  d["method"]["samples"] = 10000;
  const std::string file = s.write("m.json", d.dump());
  const auto limited = [&](const std::string& extra) {
    const std::string cmd = "(ulimit -v 49152; '" + std::string(SADFOR_BINARY) + "' uq '" + file + "' --out '" + s.path("m").string() +
                            "' --quiet --threads 1 " + extra + ") >'" + s.path("out.txt").string() + "' 2>'" + s.path("err.txt").string() + "'";
    const int raw = std::system(cmd.c_str());
    INFO(read(s.path("err.txt")));
    REQUIRE(WIFEXITED(raw));
    CHECK(WEXITSTATUS(raw) == 0);
    return read(s.path("out.txt"));
  };
  CHECK(limited("").find("10000 run, 0 reused") != std::string::npos);
  const std::string summary = read(s.path("m/summary.json"));
  CHECK(json::parse(summary).at("cases")[0].at("statuses").at("event_limit") == 10000);
  CHECK(csv_rows(s, "m") == 10000);
  CHECK(limited("--resume").find("0 run, 10000 reused") != std::string::npos);
  CHECK(without_log_audit(read(s.path("m/summary.json"))) == without_log_audit(summary));
  CHECK(summary_of(s, "m").at("log_audit").at("audited") == 100);  // the real audit: 1 % of 10000
}
#endif

// ---- reproducers of the adversarial pass (issue 22) --------------------------------------------

TEST_CASE("uq: a continuous distribution reaching outside its key's range is refused (issue 22 item 11)") {
  Scratch s("uq_distribution_range");
  auto refused = [&](const json& input, const std::string& what) {
    json d = small_uq();
    d["inputs"][0] = input;
    INFO(input.dump());
    const Run r = run_uq(s, d, "o");
    check_rejected(r, what);
    CHECK_FALSE(fs::exists(s.path("o/summary.json")));
  };
  // The parent commit ran these: 16 invalid inputs and P(failure) = 1 with exit 0, or samples of -inf.
  refused({{"key", "design.b_mm"}, {"distribution", "normal"}, {"mean", 1000}, {"std", 0.01}},
          "inputs[0]: value {\"distribution\":\"normal\"");
  refused({{"key", "design.b_mm"}, {"distribution", "triangular"}, {"lower", -1.7e308}, {"mode", 4.25}, {"upper", 1.7e308}},
          "inputs[0]: value {\"distribution\":\"triangular\"");
  // The rule names the key, its range and the quantile or support end that leaves it.
  json d = small_uq();
  d["inputs"][0] = {{"key", "design.b_mm"}, {"distribution", "normal"}, {"mean", 1000}, {"std", 0.01}};
  const Run r = run_uq(s, d, "n");
  CHECK(r.err.find("design.b_mm") != std::string::npos);
  CHECK(r.err.find("[0.5, 50]") != std::string::npos);
  CHECK(r.err.find("1e-09 quantile") != std::string::npos);
  // An open range (lambda in (60, 130)) excludes its ends; a uniform on it whose support touches 130 is refused.
  refused({{"key", "design.lambda_deg"}, {"distribution", "uniform"}, {"lower", 94}, {"upper", 130}}, "(60, 130)");
  refused({{"key", "model.mu"}, {"distribution", "lognormal"}, {"mean", 0.5}, {"std", 0.5}}, "[0, 1)");
  // The committed tolerance sets stay accepted: a spread well inside the range.
  json ok = small_uq();
  ok["inputs"][0] = {{"key", "design.b_mm"}, {"distribution", "normal"}, {"std", 0.01}};
  CHECK(run_uq(s, ok, "ok").status == 0);
}

TEST_CASE("uq: a requirement beyond its range is refused, never a null threshold (issue 22 item 12)") {
  Scratch s("uq_requirement_range");
  json d = small_uq();
  d["requirement"] = {{"min_calibers", 1e308}};
  check_rejected(run_uq(s, d, "o"), "requirement.min_calibers: value 1e+308: must be in (0, 1e+08]");
  CHECK_FALSE(fs::exists(s.path("o/summary.json")));
  d["requirement"] = {{"min_calibers", 400}, {"max_calibers", 1e300}};
  check_rejected(run_uq(s, d, "m"), "requirement.max_calibers: value 1e+300: must be in (400, 1e+08]");
}

TEST_CASE("uq: SIGINT abandons the runs in flight: none is logged, and --resume runs them to identical outputs") {
  Scratch s("uq_cancel_in_flight");
  json d = small_uq();
  // The nominal design under RK4 at its finest step with a pallet of 1000 g mm^2 (a slow
  // escapement): each run takes about 3.5 s, so both threads are inside a run when the signal comes.
  d["base"] = json::parse(R"({"model": {"integrator": "rk4", "rk4_step": 1e-3}, "train": {"pallet_inertia_g_mm2": 1000}})");
  d["inputs"][1] = json::parse(R"({"key": "model.mu", "distribution": "uniform", "lower": 0.08, "upper": 0.12})");
  d["method"]["samples"] = 2;
  const std::string file = s.write("rk4.json", d.dump());
  const std::string out = s.path("o").string();
  CHECK(run_interrupted(s, {"uq", file, "--out", out, "--quiet"}, std::chrono::milliseconds(300), 60).status == 130);
  // The cancelled runs have no result: nothing reached the log (before, both were finished after
  // the signal and logged).
  const std::string log = read(fs::path(out) / "evaluations.log");
  CHECK(std::count(log.begin(), log.end(), '\n') == 0);
  CHECK_FALSE(fs::exists(fs::path(out) / "summary.json"));
  const Run r = run_sadfor(s, "uq '" + file + "' --out '" + out + "' --resume --quiet", 300);
  REQUIRE(r.status == 0);
  CHECK(r.out.find("2 run, 0 reused") != std::string::npos);
  REQUIRE(run_sadfor(s, "uq '" + file + "' --out '" + s.path("ref").string() + "' --quiet", 300).status == 0);
  CHECK(read(fs::path(out) / "samples.csv") == read(s.path("ref/samples.csv")));
}

TEST_CASE("uq: --restart removes only the members of the old set whose content the manifest lists") {
  // An edited or copied manifest that lists a user's files (adversarial review of issue 22: they
  // were deleted by --restart, checksums ignored) is no licence to remove them.
  Scratch s("uq_manifest_members");
  const json d = small_uq();
  REQUIRE(run_uq(s, d, "o").status == 0);
  s.write("o/top.txt", "precious\n");
  fs::create_directories(s.path("o/a/b"));
  s.write("o/a/b/deep.txt", "precious too\n");
  json manifest = json::parse(read(s.path("o/manifest.json")));
  for (const char* name : {"top.txt", "a/b/deep.txt"})
    manifest["files"].push_back({{"name", name}, {"bytes", 9}, {"fnv1a64", "0000000000000000"}});
  s.write("o/manifest.json", manifest.dump());
  REQUIRE(run_uq(s, d, "o", "--restart").status == 0);
  CHECK(read(s.path("o/top.txt")) == "precious\n");
  CHECK(read(s.path("o/a/b/deep.txt")) == "precious too\n");
  CHECK(fs::exists(s.path("o/summary.json")));
}

TEST_CASE("uq: an --out path that is not UTF-8 works, and its messages escape it") {
  // Such a name made nlohmann's dump throw type_error 316 into the message (adversarial review of
  // issue 22): exit 2 with an internal error and an empty directory left.
  Scratch s("uq_out_not_utf8");
  const json d = small_uq();
  const std::string out = "o\xff";
  REQUIRE(run_uq(s, d, out).status == 0);
  CHECK(fs::exists(s.path(out + "/summary.json")));
  const Run again = run_uq(s, d, out);  // a log with records and no flag: refused, the name escaped
  CHECK(again.status == 2);
  CHECK(again.err.find("o\\xff") != std::string::npos);
  CHECK(again.err.find("type_error") == std::string::npos);
}
