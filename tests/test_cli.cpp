// The sadfor binary end to end: every bad-input class exits 2 with exactly one stderr line naming
// the key path or option, and successful runs print JSON and write complete CSV files.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "tests/cli_support.h"

namespace fs = std::filesystem;
using namespace sadfor_test;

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
  const Run r = run_sadfor(s, "bench --json --repeats 1");
  INFO("stderr: " << r.err);
  REQUIRE(r.status == 0);
  const nlohmann::json j = nlohmann::json::parse(r.out);
  const nlohmann::json::object_t expected_keys = {
      {"sims_per_second", 0}, {"rk4_sims_per_second", 0}, {"arming_time_rel_error", 0},
      {"rk4_arming_time_rel_error", 0}, {"speedup", 0}, {"rk4_step", 0},
      {"reference_arming_time_s", 0}, {"repeats", 0}, {"dopri_rel_tol", 0}};
  CHECK(j.size() == expected_keys.size());
  for (const auto& [key, unused] : expected_keys) CHECK(j.contains(key));
  CHECK(j["repeats"] == 1);
  // The RK4 step is one of the halvings of 0.2, or the 1e-5 floor.
  const double step = j["rk4_step"].get<double>();
  CHECK(step <= 0.2);
  CHECK(step >= 1e-5);
  CHECK(j["reference_arming_time_s"].get<double>() > 0);
  CHECK(j["speedup"].get<double>() ==
        Approx(j["sims_per_second"].get<double>() / j["rk4_sims_per_second"].get<double>()));
}
