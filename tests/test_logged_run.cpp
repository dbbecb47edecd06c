// Tests of commands/common/logged_run: the one pipeline of study, optimize and uq. A fake command
// shows the tail's mapping (done, not verified, interrupted, refused input, refused --out) and its order; the three
// real commands, called in this process as a binding would call them, end interrupted and refuse a
// foreign directory through the same function.
#include <catch2/catch.hpp>

#include <atomic>
#include <string>
#include <vector>

#include "cli/exit_status.h"
#include "commands/common/logged_run.h"
#include "commands/optimize/optimize.h"
#include "commands/study/study.h"
#include "commands/uq/uq.h"
#include "io/config_json.h"
#include "io/safe_output.h"
#include "io/text_format.h"
#include "tests/cli_support.h"

using namespace sadfor::app;
using namespace sadfor_test;

namespace {

/// A command whose steps record their order and behave as told.
struct FakeCommand {
  std::vector<std::string> steps;
  bool bad_input = false, interrupted = false, not_verified = false;
  LoggedCommand command() {
    LoggedCommand c;
    c.name = "fake";
    c.parse = [this] {
      steps.push_back("parse");
      if (bad_input) throw InputError("fake.json: cases: value missing: required");
    };
    c.plan_fingerprint = [] { return std::uint64_t{1}; };
    c.outputs = [this] {
      steps.push_back("outputs");
      return OutputClaim{"study", "fake", {"fake.txt", "evaluations.log"}};
    };
    c.evaluate = [this](int threads) {
      steps.push_back("evaluate");
      CHECK(threads >= 1);
      if (interrupted) return CommandResult{CommandStatus::Interrupted, "", "sadfor: interrupted: 3 evaluations are kept\n"};
      if (not_verified) return CommandResult{CommandStatus::NotVerified, "", ""};
      return CommandResult{};
    };
    c.report = [this](int, CommandResult& r) {
      steps.push_back("report");
      r.summary = "fake: done\n";
    };
    return c;
  }
};

}  // namespace

TEST_CASE("run_logged: a finished run is reported once, with exit status 0") {
  Scratch s("logged_done");
  FakeCommand fake;
  const CommandResult r = run_logged(fake.command(), "fake.json", s.path("out").string(), {});
  CHECK(r.status == CommandStatus::Done);
  CHECK(exit_status(r.status) == 0);
  CHECK(r.summary == "fake: done\n");
  CHECK(fake.steps == std::vector<std::string>{"parse", "outputs", "evaluate", "report"});
}

TEST_CASE("run_logged: a finished run whose design is not verified is reported in full, with exit status 3") {
  Scratch s("logged_not_verified");
  FakeCommand fake;
  fake.not_verified = true;
  const CommandResult r = run_logged(fake.command(), "fake.json", s.path("out").string(), {});
  CHECK(r.status == CommandStatus::NotVerified);
  CHECK(exit_status(r.status) == 3);
  CHECK(r.summary == "fake: done\n");
  CHECK(fake.steps == std::vector<std::string>{"parse", "outputs", "evaluate", "report"});
}

TEST_CASE("run_logged: an interrupted run writes no report and exits 130") {
  Scratch s("logged_interrupted");
  FakeCommand fake;
  fake.interrupted = true;
  const CommandResult r = run_logged(fake.command(), "fake.json", s.path("out").string(), {});
  CHECK(r.status == CommandStatus::Interrupted);
  CHECK(exit_status(r.status) == 130);
  CHECK(r.notice == "sadfor: interrupted: 3 evaluations are kept\n");
  CHECK(fake.steps == std::vector<std::string>{"parse", "outputs", "evaluate"});
}

TEST_CASE("run_logged: bad input is one line and exit status 2, before --out is claimed") {
  Scratch s("logged_bad_input");
  FakeCommand fake;
  fake.bad_input = true;
  const CommandResult r = run_logged(fake.command(), "fake.json", s.path("out").string(), {});
  CHECK(r.status == CommandStatus::BadInput);
  CHECK(exit_status(r.status) == 2);
  CHECK(r.notice == "fake.json: cases: value missing: required");
  CHECK(fake.steps == std::vector<std::string>{"parse"});
  CHECK_FALSE(fs::exists(s.path("out")));
}

TEST_CASE("run_logged: --resume with --restart and an empty --out are refused before the input is used") {
  Scratch s("logged_flags");
  FakeCommand fake;
  LoggedRunOptions both;
  both.resume = both.restart = true;
  const CommandResult r = run_logged(fake.command(), "fake.json", s.path("out").string(), both);
  CHECK(r.status == CommandStatus::BadInput);
  CHECK(r.notice == "--restart: value true: give --resume or --restart, not both");
  CHECK(fake.steps.empty());
  const CommandResult empty = run_logged(fake.command(), "fake.json", "", {});
  CHECK(empty.notice == "--out: value \"\": required (the output directory)");
}

TEST_CASE("run_logged: a directory that holds another run's outputs, or an earlier log, is refused before evaluating") {
  Scratch s("logged_claim");
  fs::create_directories(s.path("other"));
  s.write("other/study.resolved.json", R"({"study": {"name": "someone_else"}})");
  FakeCommand fake;
  const CommandResult r = run_logged(fake.command(), "fake.json", s.path("other").string(), {});
  CHECK(r.status == CommandStatus::BadInput);
  CHECK(r.notice.find("holds the outputs of the study \"someone_else\"; the study \"fake\" needs a directory of its own") !=
        std::string::npos);
  CHECK(fake.steps == std::vector<std::string>{"parse", "outputs"});

  fs::create_directories(s.path("logged"));
  s.write("logged/evaluations.log", "{}\n");
  FakeCommand again;
  const CommandResult kept = run_logged(again.command(), "fake.json", s.path("logged").string(), {});
  CHECK(kept.status == CommandStatus::BadInput);
  CHECK(kept.notice.find("holds the evaluations of an earlier run") != std::string::npos);
  LoggedRunOptions restart;
  restart.restart = true;
  CHECK(run_logged(again.command(), "fake.json", s.path("logged").string(), restart).status == CommandStatus::Done);
  CHECK_FALSE(fs::exists(s.path("logged/evaluations.log")));
}

TEST_CASE("run_logged: study, optimize and uq end through it: interrupted at once, and refused on a foreign directory") {
  Scratch s("logged_commands");
  using RunFn = CommandResult (*)(const std::string&, const std::string&, const LoggedRunOptions&);
  const std::string studies = std::string(SADFOR_SOURCE_DIR) + "/studies/";
  const std::vector<std::pair<RunFn, std::string>> commands = {{&run_study_command, studies + "table7.json"},
                                                               {&run_optimize_command, studies + "optimize_76mm.json"},
                                                               {&run_uq_command, studies + "uq_76mm.json"}};
  fs::create_directories(s.path("foreign"));
  s.write("foreign/study.resolved.json", R"({"study": {"name": "someone_else"}})");
  int k = 0;
  for (const auto& [run, file] : commands) {
    INFO(file);
    std::atomic<bool> cancel{true};
    LoggedRunOptions opt;
    opt.progress = false;
    opt.cancel = &cancel;
    const CommandResult stopped = run(file, s.path("out" + std::to_string(k++)).string(), opt);
    CHECK(stopped.status == CommandStatus::Interrupted);
    CHECK(stopped.notice.rfind("sadfor: interrupted", 0) == 0);
    // Without the interrupt: a study sees a set flag already while it plans, before any directory.
    opt.cancel = nullptr;
    const CommandResult refused = run(file, s.path("foreign").string(), opt);
    CHECK(refused.status == CommandStatus::BadInput);
    CHECK(refused.notice.find("holds the outputs of the study \"someone_else\"") != std::string::npos);
  }
}

TEST_CASE("study, optimize and uq name a missing top-level key in one form: FILE: cases: value missing: required") {
  Scratch s("logged_missing_key");
  const std::string file = s.write("missing.json", R"({"name": "x"})");
  for (const auto run : {&run_study_command, &run_optimize_command, &run_uq_command}) {
    const CommandResult r = run(file, s.path("out").string(), {});
    CHECK(r.status == CommandStatus::BadInput);
    CHECK(r.notice == file + ": cases: value missing: required");
  }
}

TEST_CASE("run_logged: an interrupt in the output phase ends the run with 130 and removes the outputs it wrote") {
  Scratch s("logged_output_interrupted");
  const std::string out = s.path("out").string();
  std::atomic<bool> flag{false};
  FakeCommand fake;
  LoggedCommand c = fake.command();
  // The report writes one output, the interrupt comes, the next write stops.
  c.report = [&](int, CommandResult&) {
    write_file_atomically(path_in(out, "fake.txt"), "first\n");
    flag = true;
    write_file_atomically(path_in(out, "second.txt"), "never\n");
  };
  LoggedRunOptions o;
  o.cancel = &flag;
  const CommandResult r = run_logged(c, "fake.json", out, o);
  CHECK(r.status == CommandStatus::Interrupted);
  CHECK(exit_status(r.status) == 130);
  CHECK(r.notice.find("interrupted while the outputs were written") != std::string::npos);
  CHECK(r.notice.find("--resume") != std::string::npos);
  CHECK_FALSE(fs::exists(s.path("out/fake.txt")));
  CHECK_FALSE(fs::exists(s.path("out/second.txt")));
  CHECK_FALSE(fs::exists(s.path("out/manifest.json")));
  CHECK(fs::exists(s.path("out/owner.json")));
  for (const auto& e : fs::directory_iterator(s.path("out"))) CHECK(e.path().filename().string().find(".tmp") == std::string::npos);
}

TEST_CASE("run_logged: an interrupted run leaves only its logs and owner file, also of an earlier set") {
  Scratch s("logged_interrupted_removes");
  const std::string out = s.path("out").string();
  FakeCommand fake;
  REQUIRE(run_logged(fake.command(), "fake.json", out, {}).status == CommandStatus::Done);
  s.write("out/fake.txt", "an earlier run's output\n");
  s.write("out/evaluations.log", "");
  s.write("out/notes.txt", "the user's own\n");
  fake.interrupted = true;
  LoggedRunOptions o;
  o.resume = true;
  CHECK(run_logged(fake.command(), "fake.json", out, o).status == CommandStatus::Interrupted);
  CHECK_FALSE(fs::exists(s.path("out/fake.txt")));
  CHECK(fs::exists(s.path("out/evaluations.log")));
  CHECK(fs::exists(s.path("out/owner.json")));
  CHECK(read(s.path("out/notes.txt")) == "the user's own\n");  // not the run's: never removed
}
