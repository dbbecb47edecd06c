// Tests of commands/optimize/optimize and commands/optimize/pareto_report end to end: optimize-file errors exit 2 with the key
// path, the 76 mm worked example's best design re-simulates inside its constraints and does not
// depend on the thread count, and a Pareto front is mutually non-dominated.
#include <catch2/catch.hpp>

#include <set>

#include <nlohmann/json.hpp>

#include "tests/cli_support.h"

using namespace sadfor_test;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

/// The 76 mm worked example with a 16-point tolerance check (the file's own takes 4096 points).
json example_76mm() {
  std::ifstream in(std::string(SADFOR_SOURCE_DIR) + "/studies/optimize_76mm.json");
  json d = json::parse(in);
  d["tolerance_check"] = {{"samples", 16}, {"seed", 1}};
  return d;
}

json pareto_76mm() {
  std::ifstream in(std::string(SADFOR_SOURCE_DIR) + "/studies/pareto_76mm.json");
  return json::parse(in);
}

/// `sadfor optimize FILE --out S/OUT --quiet --threads N`, which must succeed.
void optimize_ok(const Scratch& s, const std::string& file, const std::string& out, int threads) {
  const Run r = run_sadfor(s, "optimize '" + file + "' --out '" + s.path(out).string() + "' --quiet --threads " + std::to_string(threads));
  INFO(r.out << r.err);
  REQUIRE(r.status == 0);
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
  // A repeated restitution value or variant would run every design of it twice.
  d = example_76mm();
  d["restitution"] = {0.3, 0, 0.3};
  rejected(d, "bad.json: restitution[2]: value 0.3: repeats restitution[0]: each value is listed once");
  d = example_76mm();
  d["restitution"] = {1, 1.0};
  rejected(d, "restitution[1]: value 1.0: repeats restitution[0]");
  d = example_76mm();
  d["variants"] = {"V2", "V2"};
  rejected(d, "bad.json: variants[1]: value \"V2\": repeats variants[0]");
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
  d = example_76mm();
  d["bogus"] = 1;
  rejected(d, "bad.json: bogus: value 1: unknown key");
  // The name heads the one-line reports: study's rule (tests/test_study), no line break or separator.
  for (const char* name : {"a\nb", "a,b", "a b", "../up", ""}) {
    d = example_76mm();
    d["name"] = name;
    rejected(d, "bad.json: name: value");
  }
}

TEST_CASE("optimize: the 76 mm example's best design re-simulates inside its constraints, on 1 and 2 threads alike") {
  Scratch s("optimize_76mm");
  // The committed example with a smaller budget (3 starts of at most 20 evaluations, against 8 of
  // 50 in ./run.sh): the same cases, bounds and requirement, so the same checks apply, at a cost the
  // sanitizer run can afford.
  json reduced = example_76mm();
  reduced["optimizer"]["starts"] = 3;
  reduced["optimizer"]["max_evaluations"] = 20;
  const std::string file = s.write("optimize_76mm.json", reduced.dump(2));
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
  // The round trip: best.input.json is a ready simulate document that reproduces its case bit for
  // bit, and so does every case's own "input".
  const Run sim = run_sadfor(s, "simulate '" + s.path("t2/best.input.json").string() + "'");
  REQUIRE(sim.status == 0);
  const json r = json::parse(sim.out);
  const json& bc = best.at("cases").at(best.at("best_input_case").get<std::size_t>());
  CHECK(r.at("arming_time_s") == bc.at("arming_time_s"));
  CHECK(r.at("safety_distance_m") == bc.at("safety_distance_m"));
  CHECK(r.at("revolutions_to_arm") == bc.at("revolutions_to_arm"));
  CHECK(r.at("max_force_N") == bc.at("max_force_N"));
  CHECK(r.at("safety_distance_m") == best.at("min_distance_m"));
  for (const json& c : best.at("cases")) {
    const Run ci = run_sadfor(s, "simulate '" + s.write("ci.json", c.at("input").dump()) + "'");
    REQUIRE(ci.status == 0);
    CHECK(json::parse(ci.out).at("arming_time_s") == c.at("arming_time_s"));
    CHECK(c.at("pass") == true);
  }
  check_rejected(run_sadfor(s, "simulate '" + s.path("t2/best.json").string() + "'"), "best.input.json");
  // The requirement's report: each constraint with its value and limit, and the active one.
  REQUIRE(best.at("constraints").size() == 3);
  CHECK(best["constraints"][0]["name"] == "min_distance");
  CHECK(best["constraints"][0]["value"] == best.at("min_distance_m"));
  CHECK(best.at("active_constraint") == "min_distance");
  CHECK(best.at("max_distance_m").get<double>() >= best.at("min_distance_m").get<double>());
  CHECK(best.at("sadfor").contains("git_revision"));
  // history.csv: per scenario status, message, s in m and calibres, forces and skips.
  const std::string hist = read(s.path("t2/history.csv"));
  for (const char* col : {"status [min acceleration e_r=0]", "message [max acceleration e_r=0.3]", "s_calibers [min acceleration e_r=0.3]",
                          "Pn_N [max acceleration e_r=0]", "tooth_skips [max acceleration e_r=0]", "active_constraint"})
    CHECK(hist.find(col) != std::string::npos);
  CHECK(best.at("evaluation_summary").at("evaluations") == best.at("evaluations"));
  CHECK(best.at("evaluation_summary").contains("failed_share"));
  const Run one = run_sadfor(s, "optimize '" + file + "' --out '" + s.path("t1").string() + "' --threads 1 --quiet");
  REQUIRE(one.status == 0);
  CHECK(read(s.path("t1/best.json")) == read(s.path("t2/best.json")));
  CHECK(read(s.path("t1/history.csv")) == read(s.path("t2/history.csv")));
  // A rerun without --resume is refused and leaves the log alone; --resume repeats the runs from the
  // log and writes the same files.
  const std::string log = read(s.path("t1/evaluations.log"));
  check_rejected(run_sadfor(s, "optimize '" + file + "' --out '" + s.path("t1").string() + "' --quiet"), "--resume");
  CHECK(read(s.path("t1/evaluations.log")) == log);
  const Run resumed = run_sadfor(s, "optimize '" + file + "' --out '" + s.path("t1").string() + "' --resume");
  INFO(resumed.out << resumed.err);
  REQUIRE(resumed.status == 0);
  CHECK(resumed.out.find("simulations reused from the log") != std::string::npos);
  // The same best.json but for its log_audit, which says what this resume's audit checked.
  json resumed_best = json::parse(read(s.path("t1/best.json"))), fresh_best = json::parse(read(s.path("t2/best.json")));
  CHECK(fresh_best.at("log_audit").at("status") == "not resumed");
  const json audit = resumed_best.at("log_audit");
  CHECK(audit.at("status") == "bit-identical");
  CHECK(audit.at("reused").get<int>() > 0);
  CHECK(audit.at("audited") == std::min(8, audit.at("reused").get<int>()));
  resumed_best.erase("log_audit");
  fresh_best.erase("log_audit");
  CHECK(resumed_best == fresh_best);
  CHECK(read(s.path("t1/history.csv")) == read(s.path("t2/history.csv")));
  CHECK(read(s.path("t1/evaluations.log")) == log);  // nothing was simulated again
}

TEST_CASE("optimize: a two-sided window and a force limit are constraints of the optimization") {
  Scratch s("optimize_window");
  json d = example_76mm();
  d["requirement"] = {{"min_calibers", 400}, {"margin_m", 0.0}, {"max_calibers", 500}, {"target_distance_m", 35.0}, {"max_force_N", 1.5}};
  d["optimizer"]["starts"] = 2;
  d["optimizer"]["max_evaluations"] = 20;
  // The calibre may sit in each case's launch, as in study files.
  d.erase("caliber_mm");
  for (json& c : d["cases"]) c["launch"]["caliber_mm"] = 76;
  const Run r = run_sadfor(s, "optimize '" + s.write("w.json", d.dump()) + "' --out '" + s.path("o").string() + "' --quiet");
  INFO(r.out << r.err);
  REQUIRE(r.status == 0);
  const json best = json::parse(read(s.path("o/best.json")));
  REQUIRE(best.at("constraints").size() == 4);
  CHECK(best["constraints"][1]["name"] == "max_distance");
  CHECK(best["constraints"][1]["limit"].get<double>() == Approx(38.0));
  CHECK(best.at("allowed_distance_m").get<double>() == Approx(38.0));
  CHECK(best.at("feasible") == true);
  for (const json& c : best.at("cases")) {
    CHECK(c.at("safety_distance_calibers").get<double>() >= 400);
    CHECK(c.at("safety_distance_calibers").get<double>() <= 500);
    CHECK(c.at("peak_force_N").get<double>() <= 1.5);
  }
  const std::string hist = read(s.path("o/history.csv"));
  CHECK(hist.find("c_max_distance") != std::string::npos);
}

TEST_CASE("optimize: bounds are checked at parse time against simulate's rules - undeclared variables come from base") {
  Scratch s("optimize_bounds");
  auto rejected = [&](const json& d, const std::string& what) {
    check_rejected(run_sadfor(s, "optimize '" + s.write("b.json", d.dump()) + "' --out '" + s.path("o").string() + "'"), what);
  };
  json d = example_76mm();
  d["bounds"]["b_mm"] = {4.2, 5.5};  // the wheel would overlap the pallet pivot at 5.5 mm
  rejected(d, "bounds.b_mm: value [4.2,5.5]: the upper bound gives an invalid design");
  d = example_76mm();
  d["bounds"]["L_prime_mm"] = {1, 4};
  rejected(d, "bounds.L_prime_mm: value [1,4]: the lower bound gives an invalid design");
  d = example_76mm();
  d["bounds"] = json::object();
  rejected(d, "bounds: value {}: must declare at least one");
  d.erase("bounds");
  rejected(d, "b.json: bounds: value missing: required");
  CHECK_FALSE(fs::exists(s.path("o/best.json")));
  // L_prime_mm left out: it keeps base.design.L_prime_mm in every evaluation.
  d = example_76mm();
  d["bounds"].erase("L_prime_mm");
  d["base"]["design"] = {{"L_prime_mm", 2.28}};
  d["optimizer"]["starts"] = 1;
  d["optimizer"]["max_evaluations"] = 6;
  const Run r = run_sadfor(s, "optimize '" + s.write("fixed.json", d.dump()) + "' --out '" + s.path("f").string() + "' --quiet");
  INFO(r.out << r.err);
  REQUIRE(r.status == 0);
  const json best = json::parse(read(s.path("f/best.json")));
  CHECK(best.at("design").at("L_prime_mm") == 2.28);
  CHECK_FALSE(best.at("variables").contains("L_prime_mm"));
  const std::string hist = read(s.path("f/history.csv"));
  CHECK(hist.find("L_prime_mm") == std::string::npos);
}

TEST_CASE("optimize and study say what a file of the other command is") {
  Scratch s("optimize_kind");
  const std::string opt_file = std::string(SADFOR_SOURCE_DIR) + "/studies/optimize_76mm.json";
  const std::string study_file = std::string(SADFOR_SOURCE_DIR) + "/studies/table7.json";
  check_rejected(run_sadfor(s, "optimize '" + study_file + "' --out '" + s.path("o").string() + "'"), "is a study file");
  check_rejected(run_sadfor(s, "study '" + opt_file + "' --out '" + s.path("o").string() + "'"), "this is an optimize file");
  const Run v = run_sadfor(s, "--version");
  CHECK(v.status == 0);
  CHECK(v.out.find("git revision") != std::string::npos);
  CHECK(v.out.find("nlopt") != std::string::npos);
}

TEST_CASE("optimize: a Pareto front is mutually non-dominated and lists its objectives") {
  Scratch s("optimize_pareto");
  json d = pareto_76mm();
  d["pareto"]["samples"] = 24;
  d["pareto"].erase("nsga2");  // the sampled front alone
  d["variants"] = {"V1"};
  d["requirement"]["max_calibers"] = 650;
  d["requirement"]["max_force_N"] = 0.72;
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
    // ... and the rest of the requirement: the window's upper end and the force limit.
    CHECK(a.at("max_distance_m").get<double>() <= 650 * 0.076);
    CHECK(a.at("peak_force_N").get<double>() <= 0.72);
    CHECK(a.at("objectives")[1] == a.at("max_distance_m"));
    CHECK(a.at("constraints").size() == 4);
    CHECK(a.at("active_constraint").is_string());
    for (const json& c : a.at("cases")) {
      CHECK(c.at("pass") == true);
      CHECK(c.at("input").contains("design"));
    }
    CHECK(a.contains("design"));
    CHECK(a.at("cases").size() == 4);
    for (const json& b : pts) CHECK_FALSE(dominates(a.at("objectives"), b.at("objectives")));
  }
  const std::string md = read(s.path("p/pareto.md"));
  CHECK(md.find("| No. | variant | b_mm | lambda_deg | L_prime_mm | alpha_en (deg) | alpha_ex (deg) | c (mm)") != std::string::npos);
  CHECK(md.find("s (cal) [1]") != std::string::npos);
  CHECK(p.at("designs_outside_the_window_or_force_limit").get<int>() > 0);  // the limits took designs off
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

TEST_CASE("optimize: a case may set any model key (friction, impact law, restitution) as a robust scenario") {
  Scratch s("optimize_case_model");
  json d = example_76mm();
  d["cases"].push_back({{"name", "min acceleration, rough pallet"},
                        {"launch", {{"spin_rpm", 7000}, {"muzzle_velocity_mps", 222}}},
                        {"model", {{"mu1", 0.15}, {"restitution", 0.1}, {"impact_law", "paper"}}}});
  d["optimizer"]["starts"] = 1;
  d["optimizer"]["max_evaluations"] = 4;
  const Run r = run_sadfor(s, "optimize '" + s.write("m.json", d.dump()) + "' --out '" + s.path("o").string() + "' --quiet");
  INFO(r.out << r.err);
  REQUIRE(r.status == 0);
  const json best = json::parse(read(s.path("o/best.json")));
  REQUIRE(best.at("cases").size() == 5);  // 2 cases x 2 restitution values + the case with its own e_r
  const json& c = best["cases"][4];
  CHECK(c.at("name") == "min acceleration, rough pallet");
  CHECK(c.at("restitution") == 0.1);
  CHECK(c.at("input").at("model").at("mu1") == 0.15);
  CHECK(c.at("input").at("model").at("impact_law") == "paper");
  CHECK(best["cases"][0].at("input").at("model").at("impact_law") == "newton");
  CHECK(read(s.path("o/history.csv")).find("status [min acceleration, rough pallet e_r=0.1]") != std::string::npos);
  d["cases"][2]["model"] = {{"mu_typo", 0.15}};
  check_rejected(run_sadfor(s, "optimize '" + s.write("bad.json", d.dump()) + "' --out '" + s.path("b").string() + "'"), "cases[2]");
}

TEST_CASE("optimize: NSGA-II's front sits next to the sampled one, both with their hypervolume at one reference point") {
  Scratch s("optimize_nsga2");
  json d = pareto_76mm();
  d["pareto"]["samples"] = 24;
  d["pareto"]["nsga2"] = {{"population", 8}, {"generations", 2}, {"seed", 3}};
  d["pareto"]["reference_point"] = {{"max_distance_m", 80.0}};
  d["variants"] = {"V1"};
  const std::string f = s.write("n.json", d.dump());
  optimize_ok(s, f, "a", 2);
  const json sampled = json::parse(read(s.path("a/pareto.json")));
  const json moo = json::parse(read(s.path("a/pareto_nsga2.json")));
  CHECK(moo.at("evaluated") == 24);  // population 8 x (1 + 2 generations): the sample's budget
  const json& ref = moo.at("hypervolume").at("reference_point");
  CHECK(ref.at("safety_margin") == 1.0);  // from the requirement
  CHECK(ref.at("max_distance_m") == 80.0);  // from the file
  CHECK(ref.at("peak_force_N") == 2.0);
  CHECK(sampled.at("hypervolume").at("reference_point") == ref);
  CHECK(moo.at("baseline").at("hypervolume") == sampled.at("hypervolume").at("value"));
  CHECK(moo.at("hypervolume").at("value").get<double>() > 0);
  for (const json& p : moo.at("points")) {
    CHECK(p.at("feasible").get<bool>() == true);
    CHECK(p.at("objectives")[0].get<double>() >= 1.0);
  }
  // Independent of the thread count (every generation is one batch of the evaluator).
  optimize_ok(s, f, "b", 1);
  CHECK(read(s.path("a/pareto_nsga2.json")) == read(s.path("b/pareto_nsga2.json")));
  d["pareto"]["nsga2"]["population"] = 10;
  check_rejected(run_sadfor(s, "optimize '" + s.write("bad.json", d.dump()) + "' --out '" + s.path("c").string() + "'"),
                 "pareto.nsga2.population");
}

TEST_CASE("optimize: the epsilon-constraint sweep's front meets the requirement and reports its hypervolume") {
  Scratch s("optimize_epsilon");
  json d = pareto_76mm();
  d["pareto"]["samples"] = 8;
  d["pareto"].erase("nsga2");
  d["pareto"]["epsilon"] = {{"levels", 3}, {"starts", 1}, {"max_evaluations", 8}};
  d["variants"] = {"V1"};
  const std::string f = s.write("e.json", d.dump());
  optimize_ok(s, f, "a", 2);
  const json e = json::parse(read(s.path("a/pareto_epsilon.json")));
  CHECK(e.at("evaluations").get<int>() <= 3 * 8);
  CHECK(e.at("evaluations").get<int>() >= 3);
  CHECK(e.at("hypervolume").contains("value"));
  REQUIRE(e.at("points").size() >= 1);
  for (const json& p : e.at("points")) CHECK(p.at("feasible") == true);
  optimize_ok(s, f, "b", 1);
  CHECK(read(s.path("a/pareto_epsilon.json")) == read(s.path("b/pareto_epsilon.json")));
}

TEST_CASE("optimize: mode pareto refuses optimizer settings it would not use") {
  Scratch s("optimize_pareto_optimizer");
  const json pareto = pareto_76mm();
  auto rejected = [&](const json& doc, const std::string& what) {
    INFO(doc.dump());
    check_rejected(run_sadfor(s, "optimize '" + s.write("bad.json", doc.dump()) + "' --out '" + s.path("o").string() + "'"), what);
  };
  json d = pareto;
  d["optimizer"] = {{"algorithm", "GN_ISRES"}, {"max_evaluations", 200}};
  rejected(d, "bad.json: optimizer: value {\"algorithm\":\"GN_ISRES\",\"max_evaluations\":200}: mode \"pareto\" runs NLopt only in the pareto.epsilon sweep");
  // With the epsilon sweep the algorithm and tolerances apply, its budget and seed do not.
  d["pareto"]["epsilon"] = {{"levels", 2}};
  rejected(d, "bad.json: optimizer.max_evaluations: value 200: mode \"pareto\" takes it from pareto.epsilon.max_evaluations");
  d["optimizer"] = {{"seed", 4}};
  rejected(d, "optimizer.seed: value 4");
  d["optimizer"] = {{"starts", 4}};
  rejected(d, "optimizer.starts: value 4");
}

TEST_CASE("optimize: a Pareto reference point must lie where a front can be") {
  Scratch s("optimize_pareto_reference");
  const json pareto = pareto_76mm();
  auto rejected = [&](const json& reference, const std::string& what) {
    json d = pareto;
    d["pareto"]["reference_point"] = reference;
    INFO(d.dump());
    check_rejected(run_sadfor(s, "optimize '" + s.write("bad.json", d.dump()) + "' --out '" + s.path("o").string() + "'"), what);
  };
  rejected({{"safety_margin", -2}}, "pareto.reference_point.safety_margin: value -2: must be >= 0");
  rejected({{"max_distance_m", -5}}, "pareto.reference_point.max_distance_m: value -5: must be greater than the requirement's s_req = 30.4 m");
  rejected({{"max_distance_m", 30.4}}, "pareto.reference_point.max_distance_m: value 30.4");  // 400 calibres of 76 mm
  rejected({{"peak_force_N", 0}}, "pareto.reference_point.peak_force_N: value 0: must be > 0");
  rejected({{"peak_force_N", -1.5}}, "pareto.reference_point.peak_force_N: value -1.5");
}

TEST_CASE("optimize: an output directory in use by another run is refused") {
  Scratch s("optimize_locked");
  fs::create_directories(s.path("o"));
  HeldDirectoryLock lock(s.path("o"));
  const std::string file = std::string(SADFOR_SOURCE_DIR) + "/studies/optimize_76mm.json";
  check_rejected(run_sadfor(s, "optimize '" + file + "' --out '" + s.path("o").string() + "' --quiet"), "in use by another sadfor run");
  lock.release();
  CHECK_FALSE(fs::exists(s.path("o/evaluations.log")));
}

TEST_CASE("optimize: the chosen design's tolerance check is reported beside it, recountable from its samples.csv") {
  Scratch s("optimize_tolerance");
  // The 105 mm deterministic optimum's neighbourhood runs away for part of the default set's
  // builds: a short search in a narrow box around it, and a 32-point check.
  json d = json::parse(read(fs::path(SADFOR_SOURCE_DIR) / "studies/optimize_105mm.json"));
  d["variants"] = json::array({"V3"});
  d["bounds"] = {{"b_mm", {4.178, 4.18}}, {"lambda_deg", {95.05, 95.07}}, {"L_prime_mm", {2.283, 2.285}}};
  d["optimizer"]["starts"] = 1;
  d["optimizer"]["max_evaluations"] = 4;
  d["tolerance_check"] = {{"samples", 32}, {"seed", 3}};
  const Run r = run_sadfor(s, "optimize '" + s.write("o.json", d.dump()) + "' --out '" + s.path("o").string() + "' --quiet");
  INFO(r.out << r.err);
  REQUIRE(r.status == 0);
  const json best = json::parse(read(s.path("o/best.json")));
  const json& tc = best.at("tolerance_check");
  CHECK(tc.at("inputs_from") == "the default set");
  CHECK(tc.at("samples") == 32);
  const std::size_t early = tc.at("probabilities").at("early").at("count");
  CHECK(early > 0);
  CHECK(tc.at("near_cliff") == true);
  // With early points among the builds, the engagement margin's 1 % quantile is at or below 0.
  CHECK(tc.at("engagement_margin_q01_mm").get<double>() <= 0);
  CHECK(r.out.find("tolerance check (32 Sobol points x 2 cases, the default set): P(early) = ") != std::string::npos);
  CHECK(r.err.find("sadfor: warning: the chosen design may sit near the runaway cliff") != std::string::npos);
  // Recount: a point is early when one of its two cases' rows is.
  std::istringstream lines(read(s.path("o/tolerance_check/samples.csv")));
  std::string line;
  std::getline(lines, line);
  std::set<std::string> early_points;
  std::size_t rows = 0;
  while (std::getline(lines, line)) {
    ++rows;
    std::vector<std::string> f;
    std::stringstream ls(line);
    for (std::string x; std::getline(ls, x, ',');) f.push_back(x);
    if (line.find(",early,") != std::string::npos) early_points.insert(f.at(1));
  }
  CHECK(rows == 64);
  CHECK(early_points.size() == early);
  // The summary of the check is a uq summary with the design as its base.
  const json sum = json::parse(read(s.path("o/tolerance_check/summary.json")));
  CHECK(sum.at("input").at("base").at("design").at("b_mm") == best.at("design").at("b_mm"));

  // Its inputs are checked before the search, and it belongs to deterministic optimize only.
  json bad = d;
  bad["tolerance_check"]["inputs"] = json::array({{{"key", "design.no_such_key"}, {"distribution", "uniform"}, {"lower", 0}, {"upper", 1}}});
  const Run rb = run_sadfor(s, "optimize '" + s.write("bad.json", bad.dump()) + "' --out '" + s.path("b").string() + "'");
  check_rejected(rb, "tolerance_check: inputs[0]");
  CHECK_FALSE(fs::exists(s.path("b/evaluations.log")));
  json pareto = json::parse(read(fs::path(SADFOR_SOURCE_DIR) / "studies/pareto_76mm.json"));
  pareto["tolerance_check"] = {{"samples", 16}};
  check_rejected(run_sadfor(s, "optimize '" + s.write("p.json", pareto.dump()) + "' --out '" + s.path("p").string() + "'"),
                 "tolerance_check: value {\"samples\":16}: only in mode \"optimize\" without requirement.probability");
}

TEST_CASE("optimize: impact_laws puts every case under every law, in the search and in the tolerance check") {
  Scratch s("optimize_laws");
  json d = json::parse(read(fs::path(SADFOR_SOURCE_DIR) / "studies/optimize_105mm.json"));
  d["variants"] = json::array({"V3"});
  d["bounds"] = {{"b_mm", {4.178, 4.18}}, {"lambda_deg", {95.05, 95.07}}, {"L_prime_mm", {2.283, 2.285}}};
  d["restitution"] = json::array({0.3});
  d["optimizer"]["starts"] = 1;
  d["optimizer"]["max_evaluations"] = 3;
  d["tolerance_check"] = {{"samples", 16}, {"seed", 3}};
  d["impact_laws"] = json::array({"newton", "paper"});
  const Run r = run_sadfor(s, "optimize '" + s.write("o.json", d.dump()) + "' --out '" + s.path("o").string() + "' --quiet");
  INFO(r.out << r.err);
  REQUIRE(r.status == 0);
  const json best = json::parse(read(s.path("o/best.json")));
  REQUIRE(best.at("cases").size() == 4);
  CHECK(best.at("cases")[0].at("name") == "min acceleration [newton]");
  CHECK(best.at("cases")[3].at("name") == "max acceleration [paper]");
  CHECK(best.at("cases")[3].at("input").at("model").at("impact_law") == "paper");
  // The law acts on the same design.
  CHECK(best.at("cases")[0].at("safety_distance_m") != best.at("cases")[2].at("safety_distance_m"));
  CHECK(best.at("tolerance_check").at("cases") == 4);
  json bad = d;
  bad["cases"][1]["model"] = {{"impact_law", "paper"}};
  check_rejected(run_sadfor(s, "optimize '" + s.write("bad.json", bad.dump()) + "' --out '" + s.path("b").string() + "'"),
                 "cases[1].model.impact_law: value \"paper\": the file lists impact_laws");
}

TEST_CASE("optimize: a bad tolerance_check directory or an earlier check's log is refused before the search") {
  Scratch s("optimize_tolerance_dir");
  json d = json::parse(read(fs::path(SADFOR_SOURCE_DIR) / "studies/tour_optimize.json"));
  d["optimizer"]["starts"] = 1;
  d["optimizer"]["max_evaluations"] = 2;
  d["tolerance_check"] = {{"samples", 16}};
  const std::string file = s.write("t.json", d.dump());
  fs::create_directories(s.path("link"));
  fs::create_directory_symlink(s.path("elsewhere"), s.path("link/tolerance_check"));
  const Run linked = run_sadfor(s, "optimize '" + file + "' --out '" + s.path("link").string() + "' --quiet");
  check_rejected(linked, "tolerance_check exists and is not a directory (a link or a file)");
  CHECK_FALSE(fs::exists(s.path("link/evaluations.log")));
  CHECK_FALSE(fs::exists(s.path("elsewhere")));
  // An earlier run's check log survives a rerun that gives neither --resume nor --restart.
  REQUIRE(run_sadfor(s, "optimize '" + file + "' --out '" + s.path("o").string() + "' --quiet").status == 0);
  fs::remove(s.path("o/evaluations.log"));
  const std::string before = read(s.path("o/tolerance_check/evaluations.log"));
  const Run again = run_sadfor(s, "optimize '" + file + "' --out '" + s.path("o").string() + "' --quiet");
  check_rejected(again, "tolerance_check/evaluations.log holds the evaluations of an earlier run");
  CHECK(read(s.path("o/tolerance_check/evaluations.log")) == before);
  CHECK(run_sadfor(s, "optimize '" + file + "' --out '" + s.path("o").string() + "' --quiet --restart").status == 0);
}

TEST_CASE("optimize: a tolerance check where every sampled input is refused reports them invalid") {
  Scratch s("optimize_tolerance_invalid");
  json d = json::parse(read(fs::path(SADFOR_SOURCE_DIR) / "studies/tour_optimize.json"));
  d["optimizer"]["starts"] = 1;
  d["optimizer"]["max_evaluations"] = 2;
  // Inside design.a_mm's own range, but too short for the wheel (b must stay below a - rho_p): every
  // point fails the geometry rules. (A marginal outside its key's range is refused before the search.)
  d["tolerance_check"] = {{"samples", 16}, {"inputs", {{{"key", "design.a_mm"}, {"distribution", "uniform"}, {"lower", 1.0}, {"upper", 1.5}}}}};
  const Run r = run_sadfor(s, "optimize '" + s.write("t.json", d.dump()) + "' --out '" + s.path("o").string() + "' --quiet");
  INFO(r.out << r.err);
  REQUIRE(r.status == 0);
  const json tc = json::parse(read(s.path("o/best.json"))).at("tolerance_check");
  CHECK(tc.at("probabilities").at("invalid").at("estimate") == 1.0);
  CHECK(tc.at("probabilities").at("early").at("count") == 0);
  CHECK(tc.at("engagement_margin_q01_mm").is_null());
}

// ---- reproducers of the adversarial pass (issue 22) --------------------------------------------

TEST_CASE("optimize: a 400 000-value restitution list is counted before it is compared (issue 22 item 5)") {
  Scratch s("optimize_many_restitutions");
  json d = example_76mm();
  json er = json::array();
  for (int i = 0; i < 400000; ++i) er.push_back(i / 400000.0);
  d["restitution"] = er;
  // The quadratic comparison took 64 s before anything was counted; the hang guard is far above.
  const Run r = run_sadfor(s, "optimize '" + s.write("many.json", d.dump()) + "' --out '" + s.path("o").string() + "'", 60);
  check_rejected(r, "restitution: value ");
  CHECK(r.err.find("at most 2000000 simulations") != std::string::npos);
  CHECK_FALSE(fs::exists(s.path("o")));
}

TEST_CASE("optimize: the total work of every mode is bounded before anything runs (issue 22 item 10)") {
  Scratch s("optimize_work_bound");
  auto refused = [&](const json& d, const std::string& what) {
    INFO(d.dump().substr(0, 400));
    // The parent commit accepted both files and ran them for days: the hang guard ends that.
    const Run r = run_sadfor(s, "optimize '" + s.write("big.json", d.dump()) + "' --out '" + s.path("o").string() + "'", 60);
    check_rejected(r, what);
    CHECK(r.err.find("at most 2000000 simulations") != std::string::npos);
  };
  json d = example_76mm();
  d["optimizer"]["starts"] = 1000;
  d["optimizer"]["max_evaluations"] = 1000000;
  refused(d, "optimizer.max_evaluations: value 1000000");
  json p = pareto_76mm();
  p["pareto"]["nsga2"]["population"] = 10000;
  p["pareto"]["nsga2"]["generations"] = 10000;
  refused(p, "pareto.nsga2.generations: value 10000");
}

TEST_CASE("optimize: a Pareto reference point beyond its range is refused, never an infinite hypervolume (issue 22 item 12)") {
  Scratch s("optimize_reference_range");
  auto rejected = [&](const json& reference, const std::string& what) {
    json d = pareto_76mm();
    d["pareto"]["samples"] = 4;
    d["pareto"].erase("nsga2");
    d["pareto"].erase("epsilon");
    d["pareto"]["reference_point"] = reference;
    INFO(d.dump().substr(0, 400));
    check_rejected(run_sadfor(s, "optimize '" + s.write("bad.json", d.dump()) + "' --out '" + s.path("o").string() + "'", 300), what);
  };
  rejected({{"max_distance_m", 1e308}}, "pareto.reference_point.max_distance_m: value 1e+308: must be in (30.4, 1e+08]");
  rejected({{"peak_force_N", 1e308}}, "pareto.reference_point.peak_force_N: value 1e+308: must be in (0, 1e+06]");
  rejected({{"safety_margin", 1e308}}, "pareto.reference_point.safety_margin: value 1e+308: must be in [0, 1e+08]");
  json d = example_76mm();
  d["requirement"]["min_calibers"] = 1e308;
  check_rejected(run_sadfor(s, "optimize '" + s.write("req.json", d.dump()) + "' --out '" + s.path("q").string() + "'", 300),
                 "requirement.min_calibers: value 1e+308: must be in (0, 1e+08]");
}

TEST_CASE("optimize: one rule, one wording: every refused NSGA-II population reads the same rule (issue 22 item 14)") {
  Scratch s("optimize_population_wording");
  std::set<std::string> rules;
  for (const json& population : {json(1000000000), json(0), json(10), json(-4), json(8.5)}) {
    json d = pareto_76mm();
    d["pareto"]["nsga2"]["population"] = population;
    const Run r = run_sadfor(s, "optimize '" + s.write("pop.json", d.dump()) + "' --out '" + s.path("o").string() + "'", 120);
    check_rejected(r, "pareto.nsga2.population: value " + population.dump() + ": ");
    rules.insert(r.err.substr(r.err.find(population.dump() + ": ") + population.dump().size() + 2));
  }
  CHECK(rules.size() == 1);
}

TEST_CASE("optimize: SIGINT abandons the runs in flight in every mode: none is logged, and the command stops at once") {
  Scratch s("optimize_cancel_in_flight");
  // RK4 at its finest step and a pallet of 1000 g mm^2 (a slow escapement): each run takes seconds,
  // so the two threads are inside a run when the signal comes. The box holds designs that arm
  // regularly (elsewhere in the tour's box some jam or run away within milliseconds).
  const json slow = json::parse(R"({"model": {"integrator": "rk4", "rk4_step": 1e-3, "stop_on_tooth_skip": false},
                                    "train": {"pallet_inertia_g_mm2": 1000}})");
  std::ifstream tour_in(std::string(SADFOR_SOURCE_DIR) + "/studies/tour_optimize.json");
  json search = json::parse(tour_in);
  search["base"] = slow;
  search["cases"].erase(1);
  search["optimizer"]["starts"] = 2;
  search["optimizer"]["max_evaluations"] = 4;
  search["bounds"] = json::parse(R"({"b_mm": [4.24, 4.26], "lambda_deg": [94.0, 95.0], "L_prime_mm": [2.29, 2.3]})");
  json pareto = search;
  pareto["mode"] = "pareto";
  pareto.erase("optimizer");
  pareto.erase("tolerance_check");
  pareto["pareto"] = {{"method", "sobol"}, {"samples", 4}, {"seed", 1}};
  std::ifstream rbdo_in(std::string(SADFOR_SOURCE_DIR) + "/studies/rbdo_76mm.json");
  json rbdo = json::parse(rbdo_in);
  json inputs = json::array();
  for (const json& in : rbdo.at("inputs"))
    if (in.at("key") == "design.b_mm" || in.at("key") == "model.mu") inputs.push_back(in);
  rbdo["inputs"] = inputs;
  rbdo["requirement"]["probability"]["samples"] = 2;
  rbdo["requirement"]["probability"]["verify"]["samples"] = 16;
  rbdo["optimizer"]["starts"] = 1;
  rbdo["optimizer"]["max_evaluations"] = 4;
  rbdo["base"]["model"].update(slow.at("model"));
  rbdo["base"]["train"] = slow.at("train");
  for (const auto& [name, doc] : {std::pair{"search", search}, std::pair{"pareto", pareto}, std::pair{"rbdo", rbdo}}) {
    INFO(name);
    const std::string out = s.path(name).string();
    const Run r = run_interrupted(s, {"optimize", s.write(std::string(name) + ".json", doc.dump()), "--out", out, "--quiet", "--threads", "2"},
                                  std::chrono::milliseconds(300), 60);
    INFO(r.err);
    CHECK(r.status == 130);
    // The command's own message, not the watchdog's: before, the runs in flight went on, and the
    // command either logged them after the signal or was ended by the 5 s watchdog.
    CHECK(r.err.rfind("sadfor: interrupted", 0) == 0);
    CHECK(r.err.find("did not stop within 5 s") == std::string::npos);
    const std::string log = fs::exists(fs::path(out) / "evaluations.log") ? read(fs::path(out) / "evaluations.log") : "";
    std::size_t records = 0;
    for (std::size_t at = log.find("\"key\":"); at != std::string::npos; at = log.find("\"key\":", at + 1)) ++records;
    CHECK(records == 0);
    CHECK_FALSE(fs::exists(fs::path(out) / "best.json"));
    CHECK_FALSE(fs::exists(fs::path(out) / "pareto.json"));
  }
}
