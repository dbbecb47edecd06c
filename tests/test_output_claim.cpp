// Tests of commands/common/output_claim: each command's marker file names the run that owns a
// directory, a second run of the same study may reuse it, and the log is kept unless told.
#include <catch2/catch.hpp>

#include <string>

#include "commands/common/output_claim.h"
#include "io/config_json.h"
#include "tests/cli_support.h"

using namespace sadfor::app;
using namespace sadfor_test;

TEST_CASE("previous_owner: every command's marker names its run") {
  Scratch s("claim_owner");
  std::string kind;
  CHECK(previous_owner(s.dir().string(), kind).empty());
  const std::pair<const char*, const char*> cases[][3] = {
      {{"study.resolved.json", R"({"study": {"name": "a"}})"}, {"study", "a"}},
      {{"best.json", R"({"input": {"optimize": {"name": "b"}}})"}, {"optimization", "b"}},
      {{"pareto.json", R"({"input": {"optimize": {"name": "c"}}})"}, {"Pareto study", "c"}},
      {{"summary.json", R"({"name": "d"})"}, {"uq study", "d"}},
  };
  for (const auto& c : cases) {
    Scratch one(std::string("claim_owner_") + c[0].first);
    one.write(c[0].first, c[0].second);
    std::string k;
    CHECK(previous_owner(one.dir().string(), k) == c[1].second);
    CHECK(k == c[1].first);
  }
  s.write("summary.json", "not json");
  CHECK(previous_owner(s.dir().string(), kind) == "(unreadable summary.json)");
  CHECK(kind == "uq study");
}

TEST_CASE("claim_output_directory: the same run may reuse its directory, another run may not") {
  Scratch s("claim_dir");
  s.write("summary.json", R"({"name": "mine"})");
  CHECK_NOTHROW(claim_output_directory(s.dir().string(), {"uq study", "mine", {"summary.json"}}));
  CHECK_THROWS_WITH(claim_output_directory(s.dir().string(), {"uq study", "yours", {"summary.json"}}),
                    Catch::Contains("holds the outputs of the uq study \"mine\"; the uq study \"yours\" needs a directory of its own"));
  CHECK_THROWS_WITH(claim_output_directory(s.dir().string(), {"study", "mine", {}}), Catch::StartsWith("--out: value "));
}

TEST_CASE("refuse_to_truncate_log: a log with records needs --resume or --restart, and --restart removes it") {
  Scratch s("claim_log");
  const std::string dir = s.dir().string();
  CHECK_NOTHROW(refuse_to_truncate_log(dir, false, false));
  s.write("evaluations.log", "{}\n");
  CHECK_THROWS_WITH(refuse_to_truncate_log(dir, false, false), Catch::Contains("pass --resume to reuse them or --restart"));
  CHECK_NOTHROW(refuse_to_truncate_log(dir, true, false));
  CHECK(fs::exists(s.path("evaluations.log")));
  CHECK_THROWS_WITH(refuse_to_truncate_log(dir, true, true), "--restart: value true: give --resume or --restart, not both");
  CHECK_NOTHROW(refuse_to_truncate_log(dir, false, true));
  CHECK_FALSE(fs::exists(s.path("evaluations.log")));
}

TEST_CASE("previous_owner: the owner file names the run before any other marker") {
  Scratch s("claim_owner_file");
  s.write("owner.json", R"({"kind": "uq study", "name": "u"})");
  s.write("study.resolved.json", R"({"study": {"name": "a"}})");
  std::string kind;
  CHECK(previous_owner(s.dir().string(), kind) == "u");
  CHECK(kind == "uq study");
  CHECK_THROWS_WITH(claim_output_directory(s.dir().string(), {"study", "a", {}}),
                    Catch::Contains("holds the outputs of the uq study \"u\""));
}

TEST_CASE("claim_output_directory: an output may not be the input") {
  Scratch s("claim_input");
  const std::string in = s.write("summary.json", R"({"name": "mine"})");
  CHECK_THROWS_WITH(claim_output_directory(s.dir().string(), {"uq study", "mine", {"summary.json"}, in}),
                    Catch::Contains("summary.json is the input file"));
  CHECK_NOTHROW(claim_output_directory(s.dir().string(), {"uq study", "mine", {"summary.md"}, in}));
}
