// Tests of app/optimize and app/pareto_report end to end: optimize-file errors exit 2 with the key
// path, the 76 mm worked example's best design re-simulates inside its constraints and does not
// depend on the thread count, and a Pareto front is mutually non-dominated.
#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include "tests/cli_support.h"

using namespace sadfor_test;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

json example_76mm() {
  std::ifstream in(std::string(SADFOR_SOURCE_DIR) + "/studies/optimize_76mm.json");
  return json::parse(in);
}

}  // namespace

TEST_CASE("optimize: bad optimize files exit 2 naming the key path") {
  Scratch s("optimize_errors");
  auto rejected = [&](const json& doc, const std::string& what) {
    INFO(doc.dump());
    check_rejected(run_sadfor(s, "optimize '" + s.write("bad.json", doc.dump()) + "' --out '" + s.path("o").string() + "'"), what);
    CHECK_FALSE(fs::exists(s.path("o/best.json")));
  };
  json d = example_76mm();
  d["optimizer"]["algorithm"] = "LN_BOBYQA";
  rejected(d, "optimizer.algorithm");
  d = example_76mm();
  d["optimizer"]["algorithm"] = "AUGLAG";
  rejected(d, "optimizer.local_algorithm");
  d = example_76mm();
  d["requirement"].erase("target_distance_m");
  rejected(d, "requirement.target_distance_m");
  d = example_76mm();
  d["requirement"]["target_distance_m"] = 10.0;
  rejected(d, "target_distance_m");
  d = example_76mm();
  d["restitution"] = {0, 1.3};
  rejected(d, "restitution[1]");
  d = example_76mm();
  d["cases"][0]["launch"]["caliber_mm"] = 105;
  rejected(d, "cases[0].launch.caliber_mm");
  d = example_76mm();
  d["bounds"]["b_mm"] = {4.3, 4.2};
  rejected(d, "bounds.b_mm");
  d = example_76mm();
  d["variants"] = {"V4"};
  rejected(d, "variant");
  d = example_76mm();
  d["requirement"]["force"] = "Fmax";
  rejected(d, "requirement.force");
  d = example_76mm();
  d["pareto"] = {{"samples", 4}};
  rejected(d, "pareto");
  d = example_76mm();
  d["optimiser"] = json::object();
  rejected(d, "optimiser");
  d = example_76mm();
  d["title"] = 5;
  rejected(d, "title");
  d = example_76mm();
  d["base"] = {{"model", {{"rel_tol", {{"a", 1}}}}}};
  rejected(d, "model.rel_tol");
  d = example_76mm();
  d["optimizer"]["xtol_rel"] = -1e-9;
  rejected(d, "optimizer.xtol_rel: value -1e-09");
}

TEST_CASE("optimize: the 76 mm example's best design re-simulates inside its constraints, on 1 and 2 threads alike") {
  Scratch s("optimize_76mm");
  const std::string file = std::string(SADFOR_SOURCE_DIR) + "/studies/optimize_76mm.json";
  const Run two = run_sadfor(s, "optimize '" + file + "' --out '" + s.path("t2").string() + "' --threads 2 --quiet");
  INFO(two.out << two.err);
  REQUIRE(two.status == 0);
  const json best = json::parse(read(s.path("t2/best.json")));
  const json spec = example_76mm();
  CHECK(best.at("feasible") == true);
  const double required = 0.4 * 76 + spec["requirement"]["margin_m"].get<double>();
  REQUIRE(best.at("cases").size() == 4);  // 2 launch cases x 2 restitution values
  for (const json& c : best.at("cases")) {
    INFO(c.dump());
    // An independent re-simulation of the saved design through `sadfor simulate`.
    json doc = {{"design", best.at("design")}, {"model", spec["base"]["model"]}, {"launch", c.at("launch")}};
    doc["model"]["restitution"] = c.at("restitution");
    const Run sim = run_sadfor(s, "simulate '" + s.write("case.json", doc.dump()) + "'");
    REQUIRE(sim.status == 0);
    const json r = json::parse(sim.out);
    CHECK(r.at("status") == "armed");
    CHECK(r.at("safety_distance_m").get<double>() >= required);
    CHECK(r.at("max_force_N").at("Pn").get<double>() <= spec["requirement"]["max_force_N"].get<double>());
    CHECK(r.at("safety_distance_m").get<double>() == Approx(c.at("safety_distance_m").get<double>()).epsilon(1e-12));
    for (const char* k : {"name", "launch", "restitution", "status", "arming_time_s", "revolutions_to_arm", "safety_distance_m"})
      CHECK(c.contains(k));
  }
  for (const json& run : best.at("nlopt_runs")) {
    CHECK(run.contains("return_name"));
    CHECK(run.at("success") == true);
  }
  CHECK(fs::exists(s.path("t2/history.csv")));
  const Run one = run_sadfor(s, "optimize '" + file + "' --out '" + s.path("t1").string() + "' --threads 1 --quiet");
  REQUIRE(one.status == 0);
  CHECK(read(s.path("t1/best.json")) == read(s.path("t2/best.json")));
  CHECK(read(s.path("t1/history.csv")) == read(s.path("t2/history.csv")));
}

TEST_CASE("optimize: a Pareto front is mutually non-dominated and lists its objectives") {
  Scratch s("optimize_pareto");
  std::ifstream in(std::string(SADFOR_SOURCE_DIR) + "/studies/pareto_76mm.json");
  json d = json::parse(in);
  d["pareto"]["samples"] = 24;
  d["variants"] = {"V1"};
  const Run r = run_sadfor(s, "optimize '" + s.write("p.json", d.dump()) + "' --out '" + s.path("p").string() + "' --quiet");
  INFO(r.out << r.err);
  REQUIRE(r.status == 0);
  const json p = json::parse(read(s.path("p/pareto.json")));
  REQUIRE(p.at("objectives").size() == 3);
  CHECK(p["objectives"][0]["sense"] == "max");
  CHECK(p["objectives"][1]["sense"] == "min");
  CHECK(p["objectives"][2]["sense"] == "min");
  const json& pts = p.at("points");
  REQUIRE(pts.size() >= 1);
  auto dominates = [](const json& a, const json& b) {
    const double a0 = a[0], a1 = a[1], a2 = a[2], b0 = b[0], b1 = b[1], b2 = b[2];
    return a0 >= b0 && a1 <= b1 && a2 <= b2 && (a0 > b0 || a1 < b1 || a2 < b2);
  };
  for (const json& a : pts) {
    CHECK(a.at("objectives")[0].get<double>() >= 1.0);  // every front point meets 400 calibres
    CHECK(a.contains("design"));
    CHECK(a.at("cases").size() == 4);
    for (const json& b : pts) CHECK_FALSE(dominates(a.at("objectives"), b.at("objectives")));
  }
  const std::string md = read(s.path("p/pareto.md"));
  CHECK(md.find("| No. | variant | b (mm) | L' (mm) | lambda (deg) | alpha_en (deg) | alpha_ex (deg) | c (mm)") != std::string::npos);
  const std::string csv = read(s.path("p/pareto.csv"));
  CHECK(static_cast<std::size_t>(std::count(csv.begin(), csv.end(), '\n')) == pts.size() + 1);
}

TEST_CASE("optimize: an unbounded box is rejected before NLopt starts") {
  Scratch s("optimize_huge_box");
  json d = example_76mm();
  d["bounds"]["b_mm"] = {4.15, 1e155};  // COBYLA looped for ever on this box, ignoring SIGINT
  const Run r = run_sadfor(s, "optimize '" + s.write("huge.json", d.dump()) + "' --out '" + s.path("o").string() + "'", 120);
  check_rejected(r, "bounds.b_mm[1]");
  d = example_76mm();
  d["bounds"]["lambda_deg"] = {50, 96};
  check_rejected(run_sadfor(s, "optimize '" + s.write("lambda.json", d.dump()) + "' --out '" + s.path("o").string() + "'"),
                 "bounds.lambda_deg[0]");
  d = example_76mm();
  d["optimizer"]["max_seconds"] = 0;
  check_rejected(run_sadfor(s, "optimize '" + s.write("t.json", d.dump()) + "' --out '" + s.path("o").string() + "'"),
                 "optimizer.max_seconds");
  CHECK_FALSE(fs::exists(s.path("o/best.json")));
}
