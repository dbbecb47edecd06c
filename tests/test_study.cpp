// Tests of commands/study/study and commands/study/study_outputs: study-file errors (exit 2, one line naming the key
// path), the expansion order of a design space, seeded sampling, bit-identical results for 1 and 2
// threads, resume after a torn log and after SIGINT, and the table and figure outputs.
#include <catch2/catch.hpp>

#include <csignal>
#include <fcntl.h>
#include <thread>

#include <nlohmann/json.hpp>

#include "commands/study/study.h"
#include "io/config_json.h"
#include "tests/cli_support.h"

using namespace sadfor_test;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

/// A small, fast study: 2 lambdas x 2 variants x 2 cases (8 simulations at plot accuracy).
json small_study() {
  return json::parse(R"({
    "name": "small",
    "base": {"model": {"rel_tol": 1e-6}},
    "variables": [{"key": "design.variant", "values": ["V1", "V2"]},
                  {"key": "design.lambda_deg", "min": 93.0, "max": 95.0, "count": 2}],
    "cases": [{"name": "min", "launch": {"spin_rpm": 3200, "muzzle_velocity_mps": 207}},
              {"name": "max", "launch": {"spin_rpm": 18000, "muzzle_velocity_mps": 900, "caliber_mm": 76}}],
    "layout": "variants"
  })");
}

std::string study_with(const Scratch& s, const std::string& name, const json& doc) { return s.write(name, doc.dump()); }

size_t lines_of(const fs::path& p) {
  const std::string t = read(p);
  return static_cast<size_t>(std::count(t.begin(), t.end(), '\n'));
}

}  // namespace

TEST_CASE("study: bad study files exit 2 naming the key path") {
  Scratch s("study_errors");
  auto rejected = [&](json doc, const std::string& what) {
    INFO(doc.dump());
    check_rejected(run_sadfor(s, "study '" + study_with(s, "bad.json", doc) + "' --out '" + s.path("o").string() + "'"), what);
    CHECK_FALSE(fs::exists(s.path("o/evaluations.csv")));
  };
  json d = small_study();
  d["colour"] = 1;
  rejected(d, "colour");
  d = small_study();
  d["variables"][1]["key"] = "launch.spin_rpm";
  rejected(d, "variables[1].key");
  d = small_study();
  d["variables"][1]["max"] = 90.0;
  rejected(d, "variables[1].max");
  d = small_study();
  d["variables"][1].erase("count");
  rejected(d, "variables[1]");  // a sampled variable needs lhs or sobol
  d["sampling"] = {{"method", "lhs"}};
  rejected(d, "sampling.samples");
  d["sampling"] = {{"method", "random"}, {"samples", 4}};
  rejected(d, "sampling.method");
  d = small_study();
  d["cases"][0]["launch"]["spin_rp"] = 3200;
  rejected(d, "launch.spin_rp");
  d = small_study();
  d["cases"][1]["name"] = "min";
  rejected(d, "cases[1].name");
  // A value listed twice would run the same designs twice; numbers compare by value.
  d = small_study();
  d["variables"][1] = json::parse(R"({"key": "model.restitution", "values": [0.3, 0, 0.30]})");
  rejected(d, "bad.json: variables[1].values[2]: value 0.3: repeats variables[1].values[0]");
  d["variables"][0]["values"] = {"V1", "V2", "V1"};
  rejected(d, "variables[0].values[2]: value \"V1\": repeats variables[0].values[0]");
  d = small_study();
  d.erase("cases");
  rejected(d, "cases");
  d = small_study();
  d["layout"] = "tabular";
  rejected(d, "layout");
  d = small_study();
  d["variables"][0]["key"] = "design.b_mm";
  d["variables"][0]["values"] = {4.25, -1.0};
  rejected(d, "design.b_mm");  // the resolved input fails validation
  d = small_study();
  d["figure"] = {{"x", "design.c_mm"}};
  d["layout"] = "list";
  rejected(d, "figure.x");
  d = small_study();
  d["rows"] = {{{"design", {{"b_mm", 4.25}}}}};
  d["variables"].erase(1);
  d["paper"] = {{"V1", {{1, 2}}}, {"V2", {nullptr}}};
  d["cases"].erase(1);
  rejected(d, "paper.V1[0]");
  d = small_study();
  d["rows_from"] = "no_such_rows.json";
  rejected(d, "no_such_rows.json");
  // Found in review: type mismatches deep inside a section, paths through scalars, names that
  // would escape --out, duplicate rows, paper lists of the wrong length, grid settings that mean nothing.
  d = small_study();
  d["base"] = {{"design", {{"b_mm", {{"a", 1}}}}}};
  rejected(d, "design.b_mm");
  d = small_study();
  d["cases"][0]["launch"]["spin_rpm"] = {{"a", 1}};
  rejected(d, "launch.spin_rpm");
  d = small_study();
  d["variables"][1]["key"] = "design.b_mm.x";
  rejected(d, "design.b_mm.x");
  for (const char* name : {"../escaped", "a/b", "evaluations", "", "a\nb", "a b"}) {
    d = small_study();
    d["name"] = name;
    rejected(d, "name");
  }
  CHECK_FALSE(fs::exists(s.path("escaped.md")));
  d = small_study();
  d["rows"] = {{{"no", 1}, {"design", {{"b_mm", 4.2}}}}, {{"no", 1}, {"design", {{"b_mm", 4.25}}}}};
  rejected(d, "rows[1].no");
  d = small_study();
  d["rows"] = {{{"design", {{"b_mm", 4.2}}}}, {{"design", {{"b_mm", 4.25}}}}};
  d["cases"].erase(1);
  d["variables"].erase(1);
  d["paper"] = {{"V1", {{0.5, 30, 100}}}, {"V2", {{0.5, 30, 100}, nullptr}}};
  rejected(d, "paper.V1");
  d["paper"] = {{"V1", {{0.5, 30, 100}, nullptr}}, {"V2", {nullptr, nullptr}}};
  d["variables"].push_back({{"key", "model.mu"}, {"values", {0.1, 0.2}}});
  rejected(d, "paper");  // paper values belong to Table 6's layout: rows x variants only
  d = small_study();
  d["variables"][0]["values"] = {"V1", "V1"};
  rejected(d, "variables[0].values");
  d = small_study();
  d["sampling"] = {{"method", "grid"}, {"seed", 3}};
  rejected(d, "sampling");
  d = small_study();
  d["variables"][1]["count"] = 3000;
  d["variables"].push_back({{"key", "design.b_mm"}, {"min", 4.2}, {"max", 4.3}, {"count", 3000}});
  rejected(d, "variables");
  {
    const std::string rows = s.write("rows.json", R"({"rows": [{"design": 5}]})");
    d = small_study();
    d["rows_from"] = "rows.json";
    rejected(d, "rows.json: rows[0].design");
  }
  check_rejected(run_sadfor(s, "study '" + s.path("missing.json").string() + "' --out '" + s.path("o").string() + "'"), "missing.json");
  check_rejected(run_sadfor(s, "study '" + study_with(s, "ok.json", small_study()) + "' --out '" + s.path("o").string() + "' --threads 0"),
                 "--threads");
  // --out naming an existing regular file.
  s.write("plainfile", "x");
  check_rejected(run_sadfor(s, "study '" + study_with(s, "ok.json", small_study()) + "' --out '" + s.path("plainfile").string() + "'"),
                 "--out");
}

TEST_CASE("study: design order is grid (first variable slowest), then rows, then samples - cases innermost") {
  Scratch s("study_order");
  json d = json::parse(R"({
    "name": "order",
    "rows": [{"no": 7, "model": {"restitution": 0}}, {"no": 8, "model": {"restitution": 0.3}}],
    "variables": [{"key": "design.variant", "values": ["V1", "V3"]},
                  {"key": "design.b_mm", "min": 4.2, "max": 4.3, "count": 3}],
    "cases": [{"name": "a", "launch": {}}, {"name": "b", "launch": {"spin_rpm": 7000}}]
  })");
  const sadfor::app::StudyPlan p = sadfor::app::load_study_plan(study_with(s, "order.json", d));
  REQUIRE(p.designs == 2 * 3 * 2);
  REQUIRE(p.evaluations.size() == 24);
  // design = (variant * 3 + b) * 2 + row
  CHECK(p.design_values[0]["design.variant"] == "V1");
  CHECK(p.design_values[0]["design.b_mm"] == 4.2);
  CHECK(p.design_row[0] == 7);
  CHECK(p.design_row[1] == 8);
  CHECK(p.design_values[2]["design.b_mm"] == Approx(4.25));
  CHECK(p.design_values[6]["design.variant"] == "V3");
  CHECK(p.design_values[11]["design.b_mm"] == 4.3);
  CHECK(p.evaluations[1].design == 0);
  CHECK(p.evaluations[1].case_index == 1);
  CHECK(p.evaluations[1].input.launch.spin_rpm == 7000);
  CHECK(p.evaluations[3].input.model.restitution == 0.3);
  CHECK(p.evaluations[0].key != p.evaluations[1].key);

  // Sampled variables: seeded, inside their bounds, crossed with the listed ones.
  d.erase("rows");
  d["variables"][1] = {{"key", "design.lambda_deg"}, {"min", 93.0}, {"max", 95.0}};
  d["sampling"] = {{"method", "lhs"}, {"samples", 5}, {"seed", 3}};
  const auto a = sadfor::app::load_study_plan(study_with(s, "lhs.json", d));
  const auto b = sadfor::app::load_study_plan(study_with(s, "lhs.json", d));
  REQUIRE(a.designs == 10);
  for (std::size_t i = 0; i < a.designs; ++i) {
    const double l = a.design_values[i]["design.lambda_deg"].get<double>();
    CHECK(l >= 93.0);
    CHECK(l <= 95.0);
    CHECK(l == b.design_values[i]["design.lambda_deg"].get<double>());
  }
  d["sampling"]["seed"] = 4;
  const auto c = sadfor::app::load_study_plan(study_with(s, "lhs.json", d));
  CHECK(c.design_values[0]["design.lambda_deg"] != a.design_values[0]["design.lambda_deg"]);
}

TEST_CASE("study: 1 and 2 threads write identical outputs") {
  Scratch s("study_threads");
  const std::string f = study_with(s, "small.json", small_study());
  const Run one = run_sadfor(s, "study '" + f + "' --out '" + s.path("t1").string() + "' --threads 1");
  const Run two = run_sadfor(s, "study '" + f + "' --out '" + s.path("t2").string() + "' --threads 2");
  INFO(one.err << two.err);
  REQUIRE(one.status == 0);
  REQUIRE(two.status == 0);
  const std::string csv = read(s.path("t1/evaluations.csv"));
  CHECK(csv == read(s.path("t2/evaluations.csv")));
  CHECK(read(s.path("t1/small.md")) == read(s.path("t2/small.md")));
  CHECK(lines_of(s.path("t1/evaluations.csv")) == 9);
  CHECK(csv.rfind("index,design,row,variant,b_mm,L_prime_mm,lambda_deg", 0) == 0);
  for (const char* col : {",case,", ",status,", ",arming_time_s,", ",revolutions_to_arm,", ",safety_distance_m,",
                          ",safety_distance_calibers,", ",max_Pn_N,", ",restitution,"})
    CHECK(csv.find(col) != std::string::npos);
  CHECK(csv.find(",armed,") != std::string::npos);
  // The variants layout puts V1 and V2 side by side, one section per case.
  const std::string md = read(s.path("t1/small.md"));
  CHECK(md.find("t (s) V1") != std::string::npos);
  CHECK(md.find("t (s) V2") != std::string::npos);
  CHECK(md.find("## max") != std::string::npos);
  CHECK(fs::exists(s.path("t1/study.resolved.json")));
  // stderr is not a terminal here: a progress line per 10 %, the last one at 100 %, then the total.
  CHECK(one.err.find("study small: 50% (4/8)") != std::string::npos);
  CHECK(one.err.find("study small: 100% (8/8)") != std::string::npos);
  CHECK(one.err.find("study small: 8/8 evaluations in") != std::string::npos);
}

TEST_CASE("study: resume after a torn log repeats no finished evaluation and ends identical") {
  Scratch s("study_resume");
  const std::string f = study_with(s, "small.json", small_study());
  REQUIRE(run_sadfor(s, "study '" + f + "' --out '" + s.path("ref").string() + "' --quiet").status == 0);
  // The log's header, the first three records and a torn fourth, as a killed run leaves them.
  std::istringstream log(read(s.path("ref/evaluations.log")));
  std::string line, partial;
  for (int i = 0; i < 4 && std::getline(log, line); ++i) partial += line + "\n";
  std::getline(log, line);
  partial += line.substr(0, line.size() / 2);
  fs::create_directories(s.path("cut"));
  s.write("cut/evaluations.log", partial);
  const Run r = run_sadfor(s, "study '" + f + "' --out '" + s.path("cut").string() + "' --resume --quiet");
  INFO(r.out << r.err);
  REQUIRE(r.status == 0);
  CHECK(r.out.find("5 run, 3 reused") != std::string::npos);
  CHECK(read(s.path("cut/evaluations.csv")) == read(s.path("ref/evaluations.csv")));
  // Without --resume a rerun is refused (the log is kept), and --restart starts over.
  const std::string kept = read(s.path("cut/evaluations.log"));
  check_rejected(run_sadfor(s, "study '" + f + "' --out '" + s.path("cut").string() + "' --quiet"), "pass --resume to reuse them or --restart");
  CHECK(read(s.path("cut/evaluations.log")) == kept);
  const Run again = run_sadfor(s, "study '" + f + "' --out '" + s.path("cut").string() + "' --quiet --restart");
  CHECK(again.out.find("8 run, 0 reused") != std::string::npos);
  CHECK(read(s.path("cut/evaluations.csv")) == read(s.path("ref/evaluations.csv")));
}

TEST_CASE("study: SIGINT stops cleanly, keeps finished evaluations, and --resume completes identically") {
  Scratch s("study_sigint");
  json d = small_study();
  d["variables"][1]["count"] = 60;  // 240 simulations: long enough to be interrupted
  const std::string f = study_with(s, "long.json", d);
  const std::string out = s.path("int").string();
  // Interrupt once a few evaluations are logged.
  const fs::path log = fs::path(out) / "evaluations.log";
  const Run stopped = run_interrupted(s, {"study", f, "--out", out, "--threads", "2"}, std::chrono::milliseconds(0), 60,
                                      [&] { return fs::exists(log) && lines_of(log) >= 5; });
  CHECK(stopped.status == 130);
  CHECK_FALSE(fs::exists(fs::path(out) / "evaluations.csv"));  // no partial output
  const size_t kept = lines_of(log) - 1;  // the header line, then the records
  CHECK(kept >= 4);
  CHECK(kept < 240);
  const Run r = run_sadfor(s, "study '" + f + "' --out '" + out + "' --resume --quiet");
  REQUIRE(r.status == 0);
  CHECK(r.out.find(std::to_string(kept) + " reused") != std::string::npos);
  REQUIRE(run_sadfor(s, "study '" + f + "' --out '" + s.path("ref").string() + "' --quiet --threads 1").status == 0);
  CHECK(read(fs::path(out) / "evaluations.csv") == read(s.path("ref/evaluations.csv")));
}

TEST_CASE("study: a figure writes its data and, with gnuplot, a PNG and an SVG") {
  Scratch s("study_figure");
  json d = small_study();
  d["layout"] = "list";
  d["cases"].erase(1);
  d["figure"] = {{"x", "design.lambda_deg"}, {"curves", {"design.variant"}}, {"hlines", {{{"y", 30.5}, {"label", "400 cal"}}}}};
  const Run r = run_sadfor(s, "study '" + study_with(s, "fig.json", d) + "' --out '" + s.path("f").string() + "' --quiet");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const std::string csv = read(s.path("f/small.csv"));
  CHECK(csv.rfind("curve,design.lambda_deg,safety_distance_m,status,case\n", 0) == 0);
  CHECK(csv.find("\"V1\",93,") != std::string::npos);
  if (std::system("command -v gnuplot >/dev/null 2>&1") == 0) {
    CHECK(read(s.path("f/small.png")).substr(1, 3) == "PNG");
    CHECK(read(s.path("f/small.svg")).find("<svg") != std::string::npos);
  } else {
    CHECK(r.err.find("gnuplot not found") != std::string::npos);
  }
  // Without gnuplot on the PATH: the data still, no image, and one line saying so.
  const std::string cmd = "PATH=/nonexistent '" + std::string(SADFOR_BINARY) + "' study '" + s.path("fig.json").string() + "' --out '" +
                          s.path("g").string() + "' --quiet >/dev/null 2>'" + s.path("g.err").string() + "'";
  REQUIRE(std::system(cmd.c_str()) == 0);
  CHECK(fs::exists(s.path("g/small.csv")));
  CHECK_FALSE(fs::exists(s.path("g/small.png")));
  const std::string err = read(s.path("g.err"));
  CHECK(err.find("gnuplot not found") != std::string::npos);
  CHECK(std::count(err.begin(), err.end(), '\n') == 1);
}

// ---- reproducers of the adversarial pass (issue 13) --------------------------------------------

namespace {

/// One design, one case: the cheapest study that writes every kind of output file.
json tiny_study(const std::string& name) {
  return json{{"name", name},
              {"base", {{"model", {{"rel_tol", 1e-6}}}}},
              {"cases", json::array({{{"name", "c"}, {"launch", {{"spin_rpm", 3200}, {"muzzle_velocity_mps", 207}}}}})}};
}

}  // namespace

TEST_CASE("study: the evaluation log is never written through a symbolic link") {
  Scratch s("study_log_link");
  const std::string victim = s.write("victim", "precious\n");
  fs::create_directories(s.path("o"));
  fs::create_symlink(victim, s.path("o/evaluations.log"));
  const std::string f = study_with(s, "tiny.json", tiny_study("tiny"));
  check_rejected(run_sadfor(s, "study '" + f + "' --out '" + s.path("o").string() + "' --quiet"), "evaluations.log");
  check_rejected(run_sadfor(s, "study '" + f + "' --out '" + s.path("o").string() + "' --quiet --resume"), "evaluations.log");
  CHECK(read(victim) == "precious\n");
  CHECK_FALSE(fs::exists(s.path("o/evaluations.csv")));
}

TEST_CASE("study: an output that cannot be written is found before the run") {
  Scratch s("study_preflight");
  fs::create_directories(s.path("o/study.resolved.json"));
  const std::string f = study_with(s, "tiny.json", tiny_study("tiny"));
  check_rejected(run_sadfor(s, "study '" + f + "' --out '" + s.path("o").string() + "' --quiet"), "study.resolved.json");
  CHECK_FALSE(fs::exists(s.path("o/evaluations.log")));
  CHECK_FALSE(fs::exists(s.path("o/evaluations.csv")));
}

TEST_CASE("study: a name too long for a file name is rejected before the run, naming the key") {
  Scratch s("study_long_name");
  const std::string f = study_with(s, "long.json", tiny_study(std::string(250, 'n')));
  const Run r = run_sadfor(s, "study '" + f + "' --out '" + s.path("o").string() + "' --quiet");
  check_rejected(r, ": name: value");
  CHECK_FALSE(fs::exists(s.path("o/evaluations.log")));
}

TEST_CASE("study: two different studies cannot share an output directory") {
  Scratch s("study_two_in_one");
  const std::string out = s.path("o").string();
  REQUIRE(run_sadfor(s, "study '" + study_with(s, "a.json", tiny_study("first")) + "' --out '" + out + "' --quiet").status == 0);
  const std::string csv = read(s.path("o/evaluations.csv"));
  check_rejected(run_sadfor(s, "study '" + study_with(s, "b.json", tiny_study("second")) + "' --out '" + out + "' --quiet"),
                 "holds the outputs of the study \"first\"");
  CHECK(read(s.path("o/evaluations.csv")) == csv);
  // The same study again is a rerun and may overwrite its own outputs (--restart: its log is not kept).
  CHECK(run_sadfor(s, "study '" + study_with(s, "a.json", tiny_study("first")) + "' --out '" + out + "' --quiet --restart").status == 0);
}

TEST_CASE("study: an output directory in use by another run is refused") {
  Scratch s("study_locked");
  fs::create_directories(s.path("o"));
  HeldDirectoryLock lock(s.path("o"));
  const std::string f = study_with(s, "tiny.json", tiny_study("tiny"));
  check_rejected(run_sadfor(s, "study '" + f + "' --out '" + s.path("o").string() + "' --quiet"), "in use by another sadfor run");
  lock.release();
  CHECK(run_sadfor(s, "study '" + f + "' --out '" + s.path("o").string() + "' --quiet").status == 0);
}

TEST_CASE("study: a tampered log record is run again on --resume, not reused") {
  Scratch s("study_tampered");
  const std::string f = study_with(s, "tiny.json", tiny_study("tiny"));
  const std::string out = s.path("o").string();
  REQUIRE(run_sadfor(s, "study '" + f + "' --out '" + out + "' --quiet").status == 0);
  const std::string csv = read(s.path("o/evaluations.csv"));
  // The log: its header line, then the one record.
  const std::string log = read(s.path("o/evaluations.log"));
  const std::size_t second = log.find('\n') + 1;
  json rec = json::parse(log.substr(second));
  rec["result"]["arming_time_s"] = 1.0;
  s.write("o/evaluations.log", log.substr(0, second) + rec.dump() + "\n");
  const Run r = run_sadfor(s, "study '" + f + "' --out '" + out + "' --quiet --resume");
  REQUIRE(r.status == 0);
  CHECK(r.out.find("1 run, 0 reused") != std::string::npos);
  CHECK(read(s.path("o/evaluations.csv")) == csv);
}

TEST_CASE("study: planning a large study shows its progress") {
  Scratch s("study_planning");
  json d = tiny_study("planned");
  d["variables"] = json::array({{{"key", "design.lambda_deg"}, {"min", 93.0}, {"max", 95.0}, {"count", 10000}}});
  const std::string f = study_with(s, "big.json", d);
  // The run itself is not wanted: --out names a path below a regular file, which fails after planning.
  s.write("file", "x");
  const Run r = run_sadfor(s, "study '" + f + "' --out '" + s.path("file/o").string() + "'");
  INFO(r.err);
  CHECK(r.status == 2);
  CHECK(r.err.find("planning study planned") != std::string::npos);
  CHECK(r.err.find("--out") != std::string::npos);
}

TEST_CASE("study: a sampled study's table keeps the sampled inputs, s in calibres and pass/fail against its requirement") {
  Scratch s("study_requirement");
  const json doc = json::parse(R"({
    "name": "window",
    "base": {"model": {"rel_tol": 1e-6}},
    "variables": [{"key": "design.lambda_deg", "min": 93.0, "max": 95.0},
                  {"key": "model.mu1", "min": 0.08, "max": 0.14}],
    "sampling": {"method": "lhs", "samples": 6, "seed": 3},
    "cases": [{"name": "min", "launch": {"spin_rpm": 3200, "muzzle_velocity_mps": 207, "caliber_mm": 76}}],
    "requirement": {"min_calibers": 1450, "max_calibers": 1550},
    "layout": "cases"
  })");
  const Run r = run_sadfor(s, "study '" + study_with(s, "w.json", doc) + "' --out '" + s.path("o").string() + "' --quiet");
  INFO(r.out << r.err);
  REQUIRE(r.status == 0);
  const std::string md = read(s.path("o/window.md"));
  CHECK(md.find("| model.mu1") != std::string::npos);
  CHECK(md.find("s (cal) [1]") != std::string::npos);
  CHECK(md.find("designs pass the requirement in every case") != std::string::npos);
  // Every row's verdict follows the rule from its own numbers in evaluations.csv.
  std::istringstream csv(read(s.path("o/evaluations.csv")));
  std::string header, line;
  std::getline(csv, header);
  CHECK(header.find(",pass,failed_rule") != std::string::npos);
  int rows = 0, passes = 0;
  while (std::getline(csv, line)) {
    ++rows;
    const bool pass = line.find(",pass,") != std::string::npos;
    passes += pass;
    CHECK((pass || line.find(",fail,") != std::string::npos));
  }
  CHECK(rows == 6);
  CHECK(passes > 0);  // the window [1450, 1550] calibres splits this sample
  CHECK(passes < 6);
  CHECK(md.find(std::to_string(passes) + " of 6 designs pass") != std::string::npos);
  json bad = doc;
  bad["requirement"]["max_calibers"] = 1000;
  check_rejected(run_sadfor(s, "study '" + study_with(s, "bad.json", bad) + "' --out '" + s.path("b").string() + "'"),
                 "requirement.max_calibers");
}

namespace {

/// gnuplot wrote both images and reported no error (render_plot never leaves gnuplot's script or
/// messages; a failure is one "gnuplot failed" line and exit 4).
void check_plot(const Scratch& s, const std::string& dir, const std::string& name, const Run& r) {
  INFO(r.out << r.err);
  CHECK(r.err.find("gnuplot failed") == std::string::npos);
  for (const char* ext : {".png", ".svg"}) {
    CHECK(fs::exists(s.path(dir + "/" + name + ext)));
    CHECK(fs::file_size(s.path(dir + "/" + name + ext)) > 1000);
    CHECK_FALSE(fs::exists(s.path(dir + "/" + name + ext + ".gp.err")));
  }
}

}  // namespace

TEST_CASE("study: a 2-D grid gives a heat map with the requirement's contours and the failed cells marked") {
  Scratch s("study_map");
  const json doc = json::parse(R"({
    "name": "map",
    "base": {"model": {"rel_tol": 1e-6, "stop_on_tooth_skip": false}, "design": {"variant": "V2", "L_prime_mm": 2.3}},
    "variables": [{"key": "design.b_mm", "min": 4.15, "max": 4.3, "count": 4},
                  {"key": "design.lambda_deg", "min": 92.0, "max": 96.0, "count": 5}],
    "cases": [{"name": "min", "launch": {"spin_rpm": 7000, "muzzle_velocity_mps": 222, "caliber_mm": 76}}],
    "requirement": {"min_calibers": 400, "margin_m": 3, "max_calibers": 500},
    "figure": {"type": "map", "x": "design.b_mm", "y": "design.lambda_deg"}
  })");
  const Run r = run_sadfor(s, "study '" + study_with(s, "m.json", doc) + "' --out '" + s.path("o").string() + "' --quiet");
  REQUIRE(r.status == 0);
  check_plot(s, "o", "map", r);
  const std::string csv = read(s.path("o/map.csv"));
  CHECK(static_cast<int>(std::count(csv.begin(), csv.end(), '\n')) == 21);  // header + 4 x 5 cells
  const std::string gp_data = read(s.path("o/map.dat"));
  CHECK(gp_data.find("\n\n") != std::string::npos);  // scan lines per b
  json bad = doc;
  bad["figure"]["y"] = "design.b_mm";
  check_rejected(run_sadfor(s, "study '" + study_with(s, "bad.json", bad) + "' --out '" + s.path("b").string() + "'"), "figure.y");
  bad = doc;
  bad["variables"][1] = {{"key", "design.lambda_deg"}, {"min", 92.0}, {"max", 96.0}};
  bad["sampling"] = {{"method", "lhs"}, {"samples", 4}};
  check_rejected(run_sadfor(s, "study '" + study_with(s, "bad2.json", bad) + "' --out '" + s.path("b").string() + "'"), "figure.y");
}

TEST_CASE("study: a sampled x is drawn as a scatter, coloured by a chosen input, failed runs as their own markers") {
  Scratch s("study_scatter");
  const json doc = json::parse(R"({
    "name": "scatter",
    "base": {"model": {"rel_tol": 1e-6, "stop_on_tooth_skip": false}, "design": {"L_prime_mm": 2.3, "b_mm": 4.16}},
    "variables": [{"key": "design.variant", "values": ["V2", "V3"]},
                  {"key": "design.lambda_deg", "min": 94.5, "max": 97},
                  {"key": "model.mu1", "min": 0.05, "max": 0.15}],
    "sampling": {"method": "sobol", "samples": 8, "seed": 2},
    "cases": [{"name": "min", "launch": {"spin_rpm": 7000, "muzzle_velocity_mps": 222, "caliber_mm": 76}}],
    "figure": {"x": "design.lambda_deg", "curves": ["design.variant"], "color": "model.mu1"}
  })");
  const Run r = run_sadfor(s, "study '" + study_with(s, "sc.json", doc) + "' --out '" + s.path("o").string() + "' --quiet");
  REQUIRE(r.status == 0);
  check_plot(s, "o", "scatter", r);
  // This sample has runs that did not arm (V2 at large lambda): they get a data file of their own.
  const std::string evals = read(s.path("o/evaluations.csv"));
  const bool any_failed = evals.find(",runaway,") != std::string::npos || evals.find(",jam,") != std::string::npos;
  CHECK(any_failed);
  CHECK(fs::exists(s.path("o/scatter_failed.dat")) == any_failed);
  json bad = doc;
  bad["figure"]["color"] = "design.variant";
  check_rejected(run_sadfor(s, "study '" + study_with(s, "bad.json", bad) + "' --out '" + s.path("b").string() + "'"), "figure.color");
}

TEST_CASE("study: the variants table keeps a sampled input as a column of its own") {
  Scratch s("study_variants_extra");
  const json doc = json::parse(R"({
    "name": "vs", "base": {"model": {"rel_tol": 1e-6}},
    "variables": [{"key": "design.variant", "values": ["V1", "V2"]}, {"key": "model.mu", "min": 0.08, "max": 0.12}],
    "sampling": {"method": "lhs", "samples": 3, "seed": 1},
    "cases": [{"name": "min", "launch": {"spin_rpm": 3200, "muzzle_velocity_mps": 207}}], "layout": "variants"
  })");
  const Run r = run_sadfor(s, "study '" + study_with(s, "v.json", doc) + "' --out '" + s.path("o").string() + "' --quiet");
  INFO(r.out << r.err);
  REQUIRE(r.status == 0);
  CHECK(read(s.path("o/vs.md")).find("| e_r | model.mu | t (s) V1") != std::string::npos);
  const std::string csv = read(s.path("o/vs.csv"));
  CHECK(csv.find("restitution,\"model.mu\",status V1") != std::string::npos);
  CHECK(static_cast<int>(std::count(csv.begin(), csv.end(), '\n')) == 4);  // header + one row per sampled mu
}

TEST_CASE("study: the variants table gives s in calibres when the case has a calibre") {
  Scratch s("study_variants_calibres");
  json doc = json::parse(R"({
    "name": "vc", "base": {"model": {"rel_tol": 1e-6}},
    "variables": [{"key": "design.variant", "values": ["V1", "V2"]}],
    "cases": [{"name": "76 mm", "launch": {"spin_rpm": 7000, "muzzle_velocity_mps": 222, "caliber_mm": 76}}],
    "layout": "variants"
  })");
  Run r = run_sadfor(s, "study '" + study_with(s, "v.json", doc) + "' --out '" + s.path("o").string() + "' --quiet");
  INFO(r.out << r.err);
  REQUIRE(r.status == 0);
  CHECK(read(s.path("o/vc.md")).find("| s (m) V1 | s (cal) V1 | t (s) V2") != std::string::npos);
  const std::string csv = read(s.path("o/vc.csv"));
  CHECK(csv.find("s_m V1,s_cal V1,status V2") != std::string::npos);
  // The calibre column is s / d of the same run: read both back from the one data row.
  const std::string row = csv.substr(csv.find('\n') + 1);
  std::vector<std::string> cells;
  std::stringstream ss(row.substr(0, row.find('\n')));
  for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
  const std::string header = csv.substr(0, csv.find('\n'));
  std::vector<std::string> names;
  std::stringstream hs(header);
  for (std::string c; std::getline(hs, c, ',');) names.push_back(c);
  REQUIRE(names.size() == cells.size());
  const auto at = [&](const std::string& n) {
    return std::stod(cells[static_cast<std::size_t>(std::find(names.begin(), names.end(), n) - names.begin())]);
  };
  CHECK(at("s_cal V2") == Approx(at("s_m V2") / 0.076).epsilon(1e-9));
  // Without a calibre the Markdown table has no calibre columns and the CSV's are empty.
  doc["cases"][0]["launch"].erase("caliber_mm");
  doc["name"] = "vn";
  r = run_sadfor(s, "study '" + study_with(s, "n.json", doc) + "' --out '" + s.path("n").string() + "' --quiet");
  REQUIRE(r.status == 0);
  CHECK(read(s.path("n/vn.md")).find("s (cal)") == std::string::npos);
  CHECK(read(s.path("n/vn.csv")).find(",armed,0,") != std::string::npos);
}

TEST_CASE("logged commands: --resume with --restart is refused before the input is read or --out is made") {
  Scratch s("resume_with_restart");
  for (const std::string command : {"study", "optimize", "uq"}) {
    INFO(command);
    // The input does not exist: the flag conflict is found first, as bad usage.
    const Run r = run_sadfor(s, command + " '" + s.path("missing.json").string() + "' --out '" + s.path("o").string() +
                                    "' --resume --restart --quiet");
    check_rejected(r, "--restart: value true: give --resume or --restart, not both");
    CHECK_FALSE(fs::exists(s.path("o")));
  }
}

TEST_CASE("study: the requirement names each run's failure mode: a runaway is early whatever its s, a stall a dud") {
  sadfor::app::StudyRequirement req;
  req.min_calibers = 400;
  req.max_calibers = 600;
  req.max_force_N = 2.0;
  const double caliber_mm = 100;  // the window is [40 m, 60 m]
  sadfor::SimulationResult r;
  r.status = sadfor::RunStatus::Armed;
  r.safety_distance_m = 50;
  r.max_Pn_N = 1.0;
  CHECK(req.failure(r, caliber_mm).empty());
  r.max_Pn_N = 3.0;
  CHECK(req.failure(r, caliber_mm) == "force over max_force_N");
  r.max_Pn_N = 1.0;
  r.safety_distance_m = 39;
  CHECK(req.failure(r, caliber_mm) == "early: below min_calibers");
  r.safety_distance_m = 61;
  CHECK(req.failure(r, caliber_mm) == "late: beyond max_calibers");
  // Inside the window but unregulated: early, not a pass and not a dud.
  r.safety_distance_m = 50;
  r.status = sadfor::RunStatus::Runaway;
  CHECK(req.failure(r, caliber_mm) == "early: runaway");
  r.status = sadfor::RunStatus::ToothSkip;
  CHECK(req.failure(r, caliber_mm) == "early: tooth_skip");
  r.status = sadfor::RunStatus::Stalled;
  CHECK(req.failure(r, caliber_mm) == "dud: stalled");
  r.status = sadfor::RunStatus::TimeLimit;
  CHECK(req.failure(r, caliber_mm) == "dud: time_limit");
  r.status = sadfor::RunStatus::Penetration;
  CHECK(req.failure(r, caliber_mm) == "invalid: penetration");
}

TEST_CASE("study: impact_laws runs every case under every law, and the requirement must hold under each") {
  Scratch s("study_laws");
  json d = small_study();
  d["layout"] = "list";
  d["cases"] = json::parse(R"([{"name": "min", "launch": {"spin_rpm": 7000, "muzzle_velocity_mps": 222, "caliber_mm": 76}}])");
  d["impact_laws"] = json::array({"newton", "paper"});
  d["base"]["model"]["restitution"] = 0.3;
  const Run r = run_sadfor(s, "study '" + study_with(s, "laws.json", d) + "' --out '" + s.path("o").string() + "' --quiet");
  INFO(r.out << r.err);
  REQUIRE(r.status == 0);
  CHECK(r.out.find("8 evaluations (4 designs x 2 cases)") != std::string::npos);
  std::istringstream csv(read(s.path("o/evaluations.csv")));
  std::string line;
  std::getline(csv, line);
  std::vector<std::string> newton, paper;
  while (std::getline(csv, line)) {
    if (line.find("\"min [newton]\"") != std::string::npos) newton.push_back(line);
    if (line.find("\"min [paper]\"") != std::string::npos) paper.push_back(line);
  }
  REQUIRE(newton.size() == 4);
  REQUIRE(paper.size() == 4);
  // The law acts: the same design arms at another distance under the other law (the rows differ
  // in more than the case name and the key).
  CHECK(newton[0].substr(newton[0].find("\"min [newton]\"") + 14, 60) != paper[0].substr(paper[0].find("\"min [paper]\"") + 13, 60));
  json bad = d;
  bad["variables"].push_back(json::parse(R"({"key": "model.impact_law", "values": ["newton", "paper"]})"));
  check_rejected(run_sadfor(s, "study '" + study_with(s, "bad.json", bad) + "' --out '" + s.path("b").string() + "'"),
                 "impact_laws: value [\"newton\",\"paper\"]: a variable varies model.impact_law already");
  json dup = d;
  dup["impact_laws"] = json::array({"paper", "paper"});
  check_rejected(run_sadfor(s, "study '" + study_with(s, "dup.json", dup) + "' --out '" + s.path("d").string() + "'"),
                 "impact_laws[1]: value \"paper\": impact law listed twice");
}

// ---- reproducers of the adversarial pass (issue 22) --------------------------------------------

namespace {

/// `sadfor study FILE --out OUT --quiet` started in the background: SIGINT after `delay`, then the
/// exit status, or -1 when it has not ended `guard_seconds` after the signal (run_interrupted).
int status_after_sigint(const Scratch& s, const std::string& file, const std::string& out, std::chrono::milliseconds delay,
                        int guard_seconds) {
  return run_interrupted(s, {"study", file, "--out", out, "--quiet"}, delay, guard_seconds).status;
}

}  // namespace

TEST_CASE("study: 400 000 values of one key are counted before they are compared, and refused at once (issue 22 item 5)") {
  Scratch s("study_many_values");
  json d = small_study();
  json values = json::array();
  for (int i = 0; i < 400000; ++i) values.push_back(60.5 + i * 1e-4);
  d["variables"] = json::array({{{"key", "design.lambda_deg"}, {"values", values}}});
  json cases = json::array();
  for (int c = 0; c < 6; ++c) cases.push_back({{"name", "c" + std::to_string(c)}, {"launch", {{"spin_rpm", 3200 + c}}}});
  d["cases"] = cases;
  d["layout"] = "list";
  // 2.4e6 evaluations: refused by the count. The quadratic comparison of the values took 64 s before
  // the count was made; the hang guard (60 s) is far above the parse of the 5 MB file.
  const Run r = run_sadfor(s, "study '" + study_with(s, "many.json", d) + "' --out '" + s.path("o").string() + "'", 60);
  check_rejected(r, "variables: value \"2400000 evaluations\": the study would plan 2400000 simulations");
  CHECK(r.err.find("at most 2000000 simulations") != std::string::npos);
  // A repeat among many values is still found, at its first index, naming the one it repeats.
  values = json::array();
  for (int i = 0; i < 100000; ++i) values.push_back(60.5 + i * 1e-4);
  values[70001] = values[123];
  values[90000] = values[5];
  d["variables"][0]["values"] = values;
  d["cases"] = json::array({cases[0]});
  const Run repeat = run_sadfor(s, "study '" + study_with(s, "repeat.json", d) + "' --out '" + s.path("r").string() + "'", 60);
  check_rejected(repeat, "variables[0].values[70001]: value ");
  CHECK(repeat.err.find(": repeats variables[0].values[123]: each value is listed once") != std::string::npos);
}

TEST_CASE("study: SIGINT while a large study is planned ends it with status 130, nothing written (issue 22 item 6)") {
  Scratch s("study_plan_sigint");
  json d = small_study();
  // 2e6 evaluations: planning alone (every input resolved and checked) takes minutes.
  d["variables"] = json::parse(R"([{"key": "design.lambda_deg", "min": 90, "max": 99, "count": 100000},
                                   {"key": "model.mu", "min": 0.05, "max": 0.15, "count": 20}])");
  d["cases"].erase(1);
  d["layout"] = "list";
  const std::string out = s.path("o").string();
  // The parent commit ignored this SIGINT until the plan was complete (about 250 s).
  CHECK(status_after_sigint(s, study_with(s, "large.json", d), out, std::chrono::milliseconds(1500), 30) == 130);
  CHECK_FALSE(fs::exists(fs::path(out) / "evaluations.log"));
  CHECK_FALSE(fs::exists(fs::path(out) / "evaluations.csv"));
}

TEST_CASE("study: a requirement value beyond its range is refused, never written as null (issue 22 item 12)") {
  Scratch s("study_requirement_range");
  json d = small_study();
  d["cases"].erase(0);
  d["requirement"] = {{"min_calibers", 1e308}};
  check_rejected(run_sadfor(s, "study '" + study_with(s, "huge.json", d) + "' --out '" + s.path("o").string() + "'", 120),
                 "requirement.min_calibers: value 1e+308: must be in (0, 1e+08]");
  d["requirement"] = {{"min_calibers", 400}, {"max_force_N", 1e300}};
  check_rejected(run_sadfor(s, "study '" + study_with(s, "force.json", d) + "' --out '" + s.path("f").string() + "'", 120),
                 "requirement.max_force_N: value 1e+300: must be in (0, 1e+06]");
  d["requirement"] = {{"min_calibers", 400}, {"margin_m", 1e200}};
  check_rejected(run_sadfor(s, "study '" + study_with(s, "margin.json", d) + "' --out '" + s.path("m").string() + "'", 120),
                 "requirement.margin_m: value 1e+200: must be in [0, 1e+08]");
}

TEST_CASE("study: SIGINT abandons the runs in flight: none is logged, and --resume runs them to identical outputs") {
  Scratch s("study_cancel_in_flight");
  json d = small_study();
  // RK4 at its finest step and a pallet of 1000 g mm^2 (a slow escapement: about 500 revolutions to
  // arm): each run takes about 3.5 s, so both threads are inside a run when the signal comes.
  d["base"]["model"] = {{"integrator", "rk4"}, {"rk4_step", 1e-3}};
  d["base"]["train"] = {{"pallet_inertia_g_mm2", 1000}};
  d["variables"] = json::parse(R"([{"key": "design.lambda_deg", "values": [93, 95]}])");
  d["cases"].erase(1);
  d["layout"] = "list";
  const std::string f = study_with(s, "rk4.json", d);
  const std::string out = s.path("o").string();
  CHECK(status_after_sigint(s, f, out, std::chrono::milliseconds(300), 60) == 130);
  // The cancelled runs have no result: nothing reached the log (the parent commit finished them
  // after the signal and logged both).
  const fs::path log = fs::path(out) / "evaluations.log";
  CHECK((!fs::exists(log) || lines_of(log) == 0));
  const Run r = run_sadfor(s, "study '" + f + "' --out '" + out + "' --resume --quiet", 300);
  REQUIRE(r.status == 0);
  CHECK(r.out.find("2 run, 0 reused") != std::string::npos);
  REQUIRE(run_sadfor(s, "study '" + f + "' --out '" + s.path("ref").string() + "' --quiet", 300).status == 0);
  CHECK(read(fs::path(out) / "evaluations.csv") == read(s.path("ref/evaluations.csv")));
}
