// Tests of commands/simulate: the command returns the same summary as the core run it wraps, applies
// overrides in order, refuses a result file and an unwritable --history target before simulating,
// and writes both history files when asked.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include "commands/simulate/simulate.h"
#include "core/simulator.h"
#include "io/config_json.h"
#include "io/output.h"

using namespace sadfor;
using namespace sadfor::app;
namespace fs = std::filesystem;

namespace {

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("sadfor_test_simulate_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

}  // namespace

TEST_CASE("simulate command: the nominal summary equals the core run's") {
  const SimulationInput in = checked_input(default_input_json());
  const nlohmann::json expected = result_to_json(simulate(in, RunOptions{}), in);
  CHECK(run_simulate(SimulateRequest{}) == expected);
}

TEST_CASE("simulate command: overrides apply in order, the last one wins") {
  SimulateRequest r;
  r.sets = {"design.b_mm=4.0", "design.b_mm=4.3"};
  nlohmann::json doc = default_input_json();
  apply_override(doc, "design.b_mm=4.3");
  const SimulationInput in = checked_input(doc);
  CHECK(run_simulate(r) == result_to_json(simulate(in, RunOptions{}), in));
}

TEST_CASE("simulate command: a best.json is refused with a pointer to best.input.json") {
  const fs::path dir = scratch("best");
  const std::string file = (dir / "best.json").string();
  std::ofstream(file) << R"({"cases": [], "nlopt_runs": []})";
  SimulateRequest r;
  r.file = file;
  REQUIRE_THROWS_AS(run_simulate(r), InputError);
  try {
    run_simulate(r);
  } catch (const InputError& e) {
    CHECK(std::string(e.what()).find("best.input.json") != std::string::npos);
  }
  fs::remove_all(dir);
}

TEST_CASE("simulate command: history files are written, a bad target is refused first") {
  const fs::path dir = scratch("history");
  SimulateRequest r;
  r.history = (dir / "h.csv").string();
  run_simulate(r);
  CHECK(fs::file_size(dir / "h.csv") > 0);
  CHECK(fs::file_size(impacts_path_for(r.history)) > 0);

  r.history = (dir / "missing_folder" / "h.csv").string();
  REQUIRE_THROWS_AS(run_simulate(r), InputError);
  CHECK_FALSE(fs::exists(dir / "missing_folder"));
  fs::remove_all(dir);
}
