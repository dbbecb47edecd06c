// Tests of the pagmo module's loading (optimizer/pagmo_loader): the commands that need no pagmo
// never load it, and a program without its module refuses NSGA-II and the hypervolume with one line
// that names the module, while every other command still runs. NSGA-II and the hypervolume
// themselves are tested through the module in tests/test_nsga2.cpp and tests/test_hypervolume.cpp.
// An embedding (the Python module) names the module's path instead of the program's directory.
#include <catch2/catch.hpp>

#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "optimizer/pagmo_loader.h"
#include "tests/cli_support.h"

using namespace sadfor_test;
using nlohmann::json;

namespace {

/// Runs `PREFIX BINARY ARGS` (PREFIX: environment assignments) with stdout and stderr captured.
Run run_program(const Scratch& s, const std::string& prefix, const std::string& binary, const std::string& args) {
  const std::string cmd = prefix + " '" + binary + "' " + args + " >'" + s.path("o.txt").string() + "' 2>'" + s.path("e.txt").string() +
                          "' </dev/null";
  const int raw = std::system(cmd.c_str());
  Run r;
  r.status = (raw != -1 && WIFEXITED(raw)) ? WEXITSTATUS(raw) : -1;
  r.out = read(s.path("o.txt"));
  r.err = read(s.path("e.txt"));
  return r;
}

}  // namespace

TEST_CASE("pagmo module: --version and simulate load no pagmo, and --version still names pagmo's version") {
  Scratch s("pagmo_not_loaded");
  // The dynamic loader's own record of every library it opens.
  const Run v = run_program(s, "LD_DEBUG=files", SADFOR_BINARY, "--version");
  REQUIRE(v.status == 0);
  CHECK(v.out.find("\npagmo ") != std::string::npos);
  CHECK(v.err.find("libc.so") != std::string::npos);  // LD_DEBUG took effect
  CHECK(v.err.find("libpagmo") == std::string::npos);
  CHECK(v.err.find("libsadfor_pagmo") == std::string::npos);
  const Run sim = run_program(s, "LD_DEBUG=files", SADFOR_BINARY, "simulate");
  REQUIRE(sim.status == 0);
  CHECK(sim.err.find("libpagmo") == std::string::npos);
}

TEST_CASE("pagmo module: without it the Pareto mode stops with one line naming it, and simulate runs") {
  Scratch s("pagmo_missing");
  // A copy of the program in a directory without the module.
  const fs::path copy = s.path("sadfor");
  fs::copy_file(SADFOR_BINARY, copy);
  CHECK(run_program(s, "", copy.string(), "simulate").status == 0);
  std::ifstream in(std::string(SADFOR_SOURCE_DIR) + "/studies/pareto_76mm.json");
  json d = json::parse(in);
  d["pareto"]["samples"] = 24;
  d["pareto"].erase("nsga2");  // the sampled front's hypervolume already needs the module
  d["variants"] = {"V1"};
  const Run r = run_program(s, "", copy.string(), "optimize '" + s.write("p.json", d.dump()) + "' --out '" + s.path("p").string() + "' --quiet");
  INFO("stderr: " << r.err);
  CHECK(r.status == 2);
  CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
  CHECK(r.err.find("pagmo module " + (s.dir() / "libsadfor_pagmo.so").string()) != std::string::npos);
}

TEST_CASE("pagmo module: an embedding's path replaces the program's directory") {
  // This process's program is the test, beside which the module lies; the path named wins.
  sadfor::opt::use_pagmo_module_path("/nonexistent/libsadfor_pagmo.so");
  try {
    (void)sadfor::opt::pagmo_api();
    FAIL("a module was loaded from a path that does not exist");
  } catch (const std::runtime_error& e) {
    CHECK(std::string(e.what()).find("/nonexistent/libsadfor_pagmo.so") != std::string::npos);
  }
  const std::string binary = SADFOR_BINARY;
  sadfor::opt::use_pagmo_module_path(binary.substr(0, binary.rfind('/') + 1) + "libsadfor_pagmo.so");
  CHECK(sadfor::opt::pagmo_api().api_version == sadfor::opt::kPagmoApiVersion);
}
