// The sadfor binary end to end: every bad-input class exits 2 with exactly one stderr line naming
// the key path or option, and successful runs print JSON and write complete CSV files.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "tests/cli_support.h"

namespace fs = std::filesystem;
using namespace sadfor_test;
using nlohmann::json;

namespace {

/// A minimal input document (defaults elsewhere) whose design object holds one key, as file text.
std::string design_with(const std::string& key, const std::string& json_text) {
  return "{\"design\": {\"" + key + "\": " + json_text + "}, \"model\": {}, \"launch\": {}}";
}

}  // namespace

TEST_CASE("cli: malformed JSON file") {
  Scratch s("malformed");
  const std::string file = s.write("bad.json", "{\"design\": {\"b_mm\": 4.2,, }");
  const Run r = run_sadfor(s, "simulate '" + file + "'");
  check_rejected(r, file);
  CHECK(r.err.find("malformed JSON at byte") != std::string::npos);
}

TEST_CASE("cli: unknown key is named with its full path") {
  Scratch s("unknown_key");
  const Run r = run_sadfor(s, "simulate '" + s.write("typo.json", design_with("b_m", "4.2")) + "'");
  check_rejected(r, "design.b_m:");
  check_rejected(run_sadfor(s, "simulate --set design.b_m=4.2"), "design.b_m:");
}

TEST_CASE("cli: wrong type in a file") {
  Scratch s("wrong_type");
  check_rejected(run_sadfor(s, "simulate '" + s.write("t.json", design_with("b_mm", "\"abc\"")) + "'"),
                 "design.b_mm");
}

TEST_CASE("cli: null value in a file") {
  Scratch s("null_value");
  check_rejected(run_sadfor(s, "simulate '" + s.write("n.json", design_with("b_mm", "null")) + "'"),
                 "design.b_mm");
}

TEST_CASE("cli: nan and inf through --set are rejected") {
  Scratch s("nan_inf_set");
  check_rejected(run_sadfor(s, "simulate --set design.b_mm=nan"), "design.b_mm");
  check_rejected(run_sadfor(s, "simulate --set design.b_mm=inf"), "design.b_mm");
  check_rejected(run_sadfor(s, "simulate --set design.b_mm=-inf"), "design.b_mm");
}

TEST_CASE("cli: a number beyond double range in a file is rejected as not finite") {
  Scratch s("huge_number");
  const Run r = run_sadfor(s, "simulate '" + s.write("h.json", design_with("b_mm", "1e999")) + "'");
  check_rejected(r, "design.b_mm");
  CHECK(r.err.find("finite") != std::string::npos);
}

TEST_CASE("cli: non-positive length") {
  Scratch s("nonpositive_length");
  check_rejected(run_sadfor(s, "simulate --set design.b_mm=-1"), "design.b_mm: value -1: must be > 0");
  check_rejected(run_sadfor(s, "simulate --set design.b_mm=0"), "design.b_mm: value 0: must be > 0");
}

TEST_CASE("cli: non-positive inertia") {
  Scratch s("nonpositive_inertia");
  check_rejected(run_sadfor(s, "simulate --set train.pallet_inertia_g_mm2=0"), "train.pallet_inertia_g_mm2");
}

TEST_CASE("cli: angle out of range") {
  Scratch s("angle_range");
  check_rejected(run_sadfor(s, "simulate --set design.lambda_deg=200"), "design.lambda_deg");
}

TEST_CASE("cli: coefficient out of range") {
  Scratch s("coefficient_range");
  check_rejected(run_sadfor(s, "simulate --set model.mu=1.5"), "model.mu");
  check_rejected(run_sadfor(s, "simulate --set model.restitution=-0.1"), "model.restitution");
}

TEST_CASE("cli: the wheel cannot reach the pallet") {
  Scratch s("wheel_reach");
  check_rejected(run_sadfor(s, "simulate --set design.c_mm=0.5 --set design.alpha_en_deg=42.7 --set design.alpha_ex_deg=30.3"),
                 "design.c_mm");
}

TEST_CASE("cli: partial pallet angles name the missing key") {
  Scratch s("partial_angles");
  check_rejected(run_sadfor(s, "simulate --set design.c_mm=3.3"), "design.alpha_en_deg");
}

TEST_CASE("cli: the wheel overlaps the pallet pivot") {
  Scratch s("wheel_overlap");
  check_rejected(run_sadfor(s, "simulate --set design.b_mm=5.5"), "design.b_mm");
}

TEST_CASE("cli: bad option syntax") {
  Scratch s("bad_options");
  check_rejected(run_sadfor(s, "simulate --set foo"), "--set");
  check_rejected(run_sadfor(s, "simulate --set =3"), "--set");
  check_rejected(run_sadfor(s, "simulate --frobnicate"), "--frobnicate");
  check_rejected(run_sadfor(s, "simulate --set"), "--set");
  check_rejected(run_sadfor(s, ""), "subcommand");
  check_rejected(run_sadfor(s, "frobnicate"), "frobnicate");
  check_rejected(run_sadfor(s, "bench --repeats 0"), "--repeats");
}

TEST_CASE("cli: missing input file") {
  Scratch s("missing_file");
  const std::string file = s.path("no_such_input.json").string();
  check_rejected(run_sadfor(s, "simulate '" + file + "'"), file);
}

TEST_CASE("cli: unwritable --history path creates no file") {
  Scratch s("unwritable_history");
  check_rejected(run_sadfor(s, "simulate --history /nonexistent/dir/h.csv"), "--history");
  CHECK_FALSE(fs::exists("/nonexistent/dir/h.csv"));
  CHECK_FALSE(fs::exists("/nonexistent/dir/h.impacts.csv"));

  // A directory where the file should go: rejected, and nothing is left in the scratch directory.
  fs::create_directory(s.path("taken.csv"));
  check_rejected(run_sadfor(s, "simulate --history '" + s.path("taken.csv").string() + "'"), "--history");
  int entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(s.dir())) ++entries;
  CHECK(entries == 1);
}

TEST_CASE("cli: simulate with --set prints one JSON object") {
  Scratch s("simulate_ok");
  const Run r = run_sadfor(s, "simulate --set design.b_mm=4.2");
  INFO("stderr: " << r.err);
  REQUIRE(r.status == 0);
  CHECK(r.out.find("\"status\"") != std::string::npos);
  const nlohmann::json j = nlohmann::json::parse(r.out);
  for (const char* key : {"status", "message", "arming_time_s", "revolutions_to_arm", "safety_distance_m", "cycles",
                          "impacts", "events", "steps", "max_force_N", "energy", "input"})
    CHECK(j.contains(key));
  CHECK_FALSE(j.contains("safety_distance_calibers"));  // no caliber given
  CHECK(j["input"]["design"]["b_mm"] == 4.2);
  CHECK(j["max_force_N"].contains("Pn"));
  CHECK(j["energy"].contains("balance_rel_error"));
}

TEST_CASE("cli: simulate reads a file, applies --set in order, reports calibers when given") {
  Scratch s("simulate_file");
  const std::string file = s.write("in.json", design_with("b_mm", "4.25"));
  const Run r = run_sadfor(s, "simulate '" + file + "' --set launch.caliber_mm=40 --set model.mu=0.2 --set model.mu=0.12");
  INFO("stderr: " << r.err);
  REQUIRE(r.status == 0);
  const nlohmann::json j = nlohmann::json::parse(r.out);
  CHECK(j.contains("safety_distance_calibers"));
  CHECK(j["input"]["model"]["mu"] == 0.12);
  CHECK(j["input"]["launch"]["caliber_mm"] == 40);
}

TEST_CASE("cli: --history writes both CSV files with headers") {
  Scratch s("history");
  const fs::path history = s.path("h.csv");
  const Run r = run_sadfor(s, "simulate --history '" + history.string() + "'");
  INFO("stderr: " << r.err);
  REQUIRE(r.status == 0);
  const std::string h = read(history);
  const std::string imp = read(s.path("h.impacts.csv"));
  CHECK(h.rfind("t_s,phi_rad,phidot_rad_s,psi_rad,psidot_rad_s,phi_cum_rad,F12_N,F23_N,Pn_N,phase,tooth,penetration_mm\n", 0) == 0);
  CHECK(imp.rfind("t_s,surface,tooth,vs_before_mps,vp_before_mps,vs_after_mps,vp_after_mps,energy_lost_J\n", 0) == 0);
  // Every row is complete: as many fields as the header.
  std::istringstream rows(h);
  std::string line;
  while (std::getline(rows, line)) CHECK(std::count(line.begin(), line.end(), ',') == 11);
  // No temporary file is left behind.
  int entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(s.dir())) ++entries;
  CHECK(entries == 2);
}

TEST_CASE("cli: bench --json prints exactly the report keys") {
  Scratch s("bench");
  // --max-run-rhs keeps the slow baselines' step searches short (they then report matched false);
  // the root-found RK4 needs about 30000 right-hand sides a run and is not cut.
  const Run r = run_sadfor(s, "bench --json --repeats 1 --max-run-rhs 200000");
  INFO("stderr: " << r.err);
  REQUIRE(r.status == 0);
  const nlohmann::json j = nlohmann::json::parse(r.out);
  CHECK(j.size() == 2);
  CHECK(j["reference_arming_time_s"].get<double>() > 0);
  REQUIRE(j["classes"].size() == 2);
  CHECK(j["classes"][0]["accuracy"] == 1e-6);
  CHECK(j["classes"][1]["accuracy"] == 1e-4);
  const nlohmann::json::object_t expected_keys = {{"name", 0},     {"setting", 0},         {"rel_error", 0},
                                                  {"matched", 0},  {"sims_per_second", 0}, {"rhs_evals", 0},
                                                  {"repeats", 0},  {"batches", 0},         {"speedup", 0}};
  for (const auto& c : j["classes"]) {
    const double accuracy = c["accuracy"].get<double>();
    REQUIRE(c["methods"].size() == 4);
    const char* names[] = {"dopri5", "rk4_root", "rk4_linear", "rk4_step_end"};
    for (int i = 0; i < 4; ++i) {
      const auto& m = c["methods"][i];
      CHECK(m["name"] == names[i]);
      CHECK(m.size() == expected_keys.size());
      for (const auto& [key, unused] : expected_keys) CHECK(m.contains(key));
      CHECK(m["repeats"] == 1);
      // A method reported as matched met the class; the speed-up is DOPRI5's rate over its own.
      if (m["matched"].get<bool>()) CHECK(std::abs(m["rel_error"].get<double>()) <= accuracy);
      CHECK(m["speedup"].get<double>() ==
            Approx(c["methods"][0]["sims_per_second"].get<double>() / m["sims_per_second"].get<double>()));
    }
    // DOPRI5 and the root-found RK4 reach both classes on the nominal design.
    CHECK(c["methods"][0]["matched"].get<bool>());
    CHECK(c["methods"][1]["matched"].get<bool>());
    const double step = c["methods"][1]["setting"].get<double>();
    CHECK(step <= 0.2);
    CHECK(step >= 1e-6);
  }
}

// ---- reproducers of the adversarial pass (issue 13) --------------------------------------------

TEST_CASE("cli: --history refuses FIFOs, devices and links instead of replacing them") {
  Scratch s("history_special");
  REQUIRE(::mkfifo(s.path("fifo.csv").c_str(), 0644) == 0);
  check_rejected(run_sadfor(s, "simulate --history '" + s.path("fifo.csv").string() + "'"), "FIFO");
  CHECK(fs::is_fifo(s.path("fifo.csv")));
  if (::mknod(s.path("null.csv").c_str(), S_IFCHR | 0666, makedev(1, 3)) == 0) {
    check_rejected(run_sadfor(s, "simulate --history '" + s.path("null.csv").string() + "'"), "character device");
    CHECK(fs::is_character_file(s.path("null.csv")));
  }
  const std::string victim = s.write("victim", "precious\n");
  fs::create_symlink(victim, s.path("link.csv"));
  check_rejected(run_sadfor(s, "simulate --history '" + s.path("link.csv").string() + "'"), "symbolic link");
  CHECK(read(victim) == "precious\n");
  for (const auto& e : fs::directory_iterator(s.dir())) CHECK(e.path().filename().string().find(".sadfor-tmp") == std::string::npos);
}

TEST_CASE("cli: deep nesting in a value or a --set key is one error line, not a crash") {
  Scratch s("deep_nesting");
  // Well-formed nesting: it used to parse, and then overflow the stack in the error path's dump.
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  const Run file = run_sadfor(s, "simulate '" + s.write("deep.json", "{\"design\": {\"b_mm\": " + deep + "}, \"model\": {}, \"launch\": {}}") + "'");
  check_rejected(file, "design.b_mm");
  CHECK(file.err.size() < 1000);
  // 60000 levels: as deep as one command-line argument (at most 128 KiB) allows.
  check_rejected(run_sadfor(s, "simulate --set 'design.b_mm=" + std::string(60000, '[') + std::string(60000, ']') + "'"), "--set");
  std::string key = "a";
  for (int i = 1; i < 60000; ++i) key += ".a";
  check_rejected(run_sadfor(s, "simulate --set '" + key + "=1'"), "--set");
}

TEST_CASE("cli: runs whose work is unbounded are rejected before they start") {
  Scratch s("unbounded_runs");
  // Each took 12 s to forever before; `timeout` only guards against a hang (status 124).
  const char* sets[] = {"--set model.integrator=rk4 --set model.rk4_step=1e-5",
                        "--set model.integrator=rk4 --set model.rk4_step=1e-300",
                        "--set model.rel_tol=1e-20 --set model.abs_tol=1e-25",
                        "--set design.n_teeth=2147483647",
                        "--set design.n_teeth=100000000"};
  const char* keys[] = {"model.rk4_step", "model.rk4_step", "model.rel_tol", "design.n_teeth", "design.n_teeth"};
  for (int i = 0; i < 5; ++i) {
    INFO(sets[i]);
    check_rejected(run_sadfor(s, std::string("simulate ") + sets[i], 120), keys[i]);
  }
}

TEST_CASE("cli: overflowing launch and inertia values are rejected") {
  Scratch s("overflow_values");
  check_rejected(run_sadfor(s, "simulate --set launch.spin_rpm=1e200"), "launch.spin_rpm");
  check_rejected(run_sadfor(s, "simulate --set launch.spin_rpm=4.9e-324"), "launch.spin_rpm");
  check_rejected(run_sadfor(s, "simulate --set train.wheel_inertia_g_mm2=1e300"), "train.wheel_inertia_g_mm2");
}

TEST_CASE("cli: an unknown key holding a million objects is rejected in one pass") {
  // 400000 objects took 42 s in the quadratic callback parser, so a million would take minutes:
  // the hang guard, far above the linear parser's time, turns that into a failure.
  Scratch s("many_objects");
  std::string text = "{\"design\": {}, \"model\": {}, \"launch\": {}, \"junk\": [";
  for (int i = 0; i < 1000000; ++i) text += i ? ",{\"a\":1}" : "{\"a\":1}";
  const Run r = run_sadfor(s, "simulate '" + s.write("junk.json", text + "]}") + "'", 120);
  check_rejected(r, "junk: value");
  CHECK(r.err.size() < 300);
}

TEST_CASE("cli: messages survive NUL bytes, escape sequences, huge values and empty files") {
  Scratch s("message_hygiene");
  const Run nul = run_sadfor(s, "simulate '" + s.write("nul.json", std::string("{\"design\": {\"b\\u0000x\": 1}, \"model\": {}, \"launch\": {}}")) + "'");
  check_rejected(nul, "design.b\\x00x");
  const Run esc = run_sadfor(s, "simulate '" + s.write("esc.json", "{\"design\": {\"\\u001b[31mred\": 1}, \"model\": {}, \"launch\": {}}") + "'");
  check_rejected(esc, "\\x1b[31mred");
  CHECK(esc.err.find('\x1b') == std::string::npos);
  const Run huge = run_sadfor(s, "simulate '" + s.write("huge.json", "{\"design\": {\"variant\": \"" + std::string(20 << 20, 'x') + "\"}}") + "'");
  check_rejected(huge, "huge.json");
  CHECK(huge.err.size() < 1000);
  const Run big_string = run_sadfor(s, "simulate '" + s.write("str.json", "{\"design\": {\"variant\": \"" + std::string(1 << 20, 'x') + "\"}}") + "'");
  check_rejected(big_string, "design.variant");
  CHECK(big_string.err.size() < 1000);
  const Run empty = run_sadfor(s, "simulate '" + s.write("empty.json", "") + "'");
  check_rejected(empty, "empty.json");
  CHECK(empty.err.find("is empty") != std::string::npos);
}

TEST_CASE("cli: duplicate keys are rejected") {
  Scratch s("duplicate_keys");
  check_rejected(run_sadfor(s, "simulate '" + s.write("dup.json", "{\"design\": {\"b_mm\": 4.2, \"b_mm\": 4.3}, \"model\": {}, \"launch\": {}}") + "'"),
                 "design.b_mm: value \"b_mm\": duplicate key");
}

// ---- reproducers of the adversarial pass (issue 22) --------------------------------------------

TEST_CASE("cli: a user's invalid UTF-8 is escaped in every message, never echoed raw (issue 22 item 14)") {
  Scratch s("cli_invalid_utf8");
  const auto no_raw_byte = [](const Run& r) {
    INFO(r.err);
    CHECK(r.status == 2);
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    CHECK(r.err.find('\xff') == std::string::npos);
    CHECK(r.err.find('\xfe') == std::string::npos);
    CHECK(r.err.find("\\xff") != std::string::npos);
  };
  // A file name, a --set key and value, a subcommand and an --out path.
  no_raw_byte(run_sadfor(s, "simulate '" + s.path("in\xff\xfe.json").string() + "'"));
  no_raw_byte(run_sadfor(s, "simulate --set 'design.\xff\xfe=1'"));
  no_raw_byte(run_sadfor(s, "simulate --set 'design.variant=\"V\xff\xfe\"'"));
  no_raw_byte(run_sadfor(s, "\xff\xfe"));
  no_raw_byte(run_sadfor(s, "study '" + s.path("st\xff\xfe.json").string() + "' --out o"));
  // A key inside a file: the JSON text holds the raw bytes.
  no_raw_byte(run_sadfor(s, "simulate '" + s.write("k.json", "{\"design\": {\"b\xff\xfe\": 1}, \"model\": {}, \"launch\": {}}") + "'"));
}

TEST_CASE("cli: SIGINT while a large input is read ends study, optimize and uq with status 130, not with its refusal") {
  // Each file, about 15 MB, is refused once it is read (exit 2): the study by its count (1.5e6
  // values x 6 cases), the others by an unknown key. Before, the signal came during the parse and
  // was seen only after it, if at all: each ended with its refusal, 1 to 2.5 s later.
  Scratch s("sigint_while_parsed");
  json values = json::array();
  for (int i = 0; i < 1500000; ++i) values.push_back(60.5 + i * 1e-5);
  std::map<std::string, json> docs;
  for (const char* command : {"study", "optimize", "uq"}) {
    std::ifstream in(std::string(SADFOR_SOURCE_DIR) + "/studies/tour_" + command + ".json");
    docs[command] = json::parse(in);
  }
  docs["study"]["variables"] = json::array({{{"key", "design.lambda_deg"}, {"values", values}}});
  json cases = json::array();
  for (int c = 0; c < 6; ++c) cases.push_back({{"name", "c" + std::to_string(c)}, {"launch", {{"spin_rpm", 3200 + c}}}});
  docs["study"]["cases"] = cases;
  docs["study"].erase("figure");
  docs["optimize"]["padding"] = values;
  docs["uq"]["padding"] = values;
  for (const auto& [command, doc] : docs) {
    INFO(command);
    const std::string file = s.write(command + ".json", doc.dump());
    const Run r = run_interrupted(s, {command, file, "--out", s.path(command + "_out").string(), "--quiet"},
                                  std::chrono::milliseconds(150), 60);
    INFO(r.err);
    CHECK(r.status == 130);
    CHECK(r.err.rfind("sadfor: interrupted", 0) == 0);
    CHECK(r.out.empty());
    CHECK_FALSE(fs::exists(s.path(command + "_out")));
  }
}
