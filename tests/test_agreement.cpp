#include <catch2/catch.hpp>

#include <string>
#include <string_view>
#include <vector>

#include "cluster/agreement.h"

using namespace sadfor::cluster;
using Kind = StartVerdict::Kind;

namespace {

StartRecord study(std::uint64_t plan = 7, std::uint64_t options = 9, std::uint64_t build = 5) {
  return start_record("study", true, {2, 2}, build, plan, options);
}

StartRecord failed(const char* command = "study") { return start_record(command, false, {2, 2}, 0, 0, 0); }

const StartLabels kLabels{"input file \"studies/x.json\"", "--out, --resume, --restart"};

}  // namespace

TEST_CASE("fingerprint is 64-bit FNV-1a and can be continued", "[agreement]") {
  // Reference values of FNV-1a 64 (the offset basis for "", and the published value for "a").
  CHECK(fingerprint("") == 0xcbf29ce484222325ULL);
  CHECK(fingerprint("a") == 0xaf63dc4c8601ec8cULL);
  CHECK(fingerprint("b", fingerprint("a")) == fingerprint("ab"));
  CHECK(fingerprint("{\"b_mm\":4.2}") != fingerprint("{\"b_mm\":4.3}"));
}

TEST_CASE("a start record is fixed-size plain bytes, and a failed one carries no fingerprints", "[agreement]") {
  const StartRecord r = start_record("a-command-name-longer-than-the-field", true, {4, 3}, 1, 2, 3);
  CHECK(std::string(r.command) == std::string("a-command-name-longer-than-the-field").substr(0, sizeof r.command - 1));
  CHECK(r.ok == 1);
  CHECK(r.threads == 4);
  CHECK(r.usable_cores == 3);
  CHECK(r.plan == 2);
  CHECK(std::string(start_record(std::string_view(), false, {}, 0, 0, 0).command).empty());
  const StartRecord f = start_record("uq", false, {1, 1}, 1, 2, 3);
  CHECK(f.ok == 0);
  CHECK(f.build == 0);
  CHECK(f.plan == 0);
  CHECK(f.options == 0);
}

TEST_CASE("judge_start: agreement needs every rank ok and equal to rank 0", "[agreement]") {
  CHECK(judge_start({study()}).kind == Kind::Agreed);
  CHECK(judge_start({study(), study(), study()}).kind == Kind::Agreed);

  // A failed rank comes first, whatever else differs, and the first failed one is named.
  StartVerdict v = judge_start({study(), start_record("uq", true, {2, 2}, 5, 1, 1), failed(), failed()});
  CHECK(v.kind == Kind::Failed);
  CHECK(v.rank == 2);
  v = judge_start({failed(), study()});
  CHECK(v.kind == Kind::Failed);
  CHECK(v.rank == 0);

  v = judge_start({study(), study(), start_record("uq", true, {2, 2}, 5, 7, 9)});
  CHECK(v.kind == Kind::Command);
  CHECK(v.rank == 2);
  v = judge_start({study(), study(7, 9, 6)});
  CHECK(v.kind == Kind::Build);
  CHECK(v.rank == 1);
  v = judge_start({study(), study(8)});
  CHECK(v.kind == Kind::Plan);
  CHECK(v.rank == 1);
  v = judge_start({study(), study(7, 10)});
  CHECK(v.kind == Kind::Options);
  CHECK(v.rank == 1);
  // The lowest offending rank, with its most basic difference (the command before the plan).
  v = judge_start({study(), study(), start_record("optimize", true, {2, 2}, 5, 8, 9), study(8)});
  CHECK(v.kind == Kind::Command);
  CHECK(v.rank == 2);
  // Threads and usable cores are reported, not agreed on.
  CHECK(judge_start({study(), start_record("study", true, {8, 1}, 5, 7, 9)}).kind == Kind::Agreed);
}

TEST_CASE("start_message names the offending rank and what differs", "[agreement]") {
  const std::vector<StartRecord> plan = {study(0x1234), study(0xabcd)};
  CHECK(start_message(judge_start(plan), plan, "", kLabels) ==
        "sadfor: rank 1: input file \"studies/x.json\": differs from rank 0's (fingerprint 000000000000abcd, rank 0's "
        "0000000000001234): every rank must read identical inputs");

  const std::vector<StartRecord> command = {study(), start_record("uq", true, {2, 2}, 5, 7, 9)};
  CHECK(start_message(judge_start(command), command, "", kLabels) ==
        "sadfor: rank 1: command \"uq\": differs from rank 0's \"study\": every rank must run the same command line");

  const std::vector<StartRecord> options = {study(), study(7, 1)};
  CHECK(start_message(judge_start(options), options, "", kLabels) ==
        "sadfor: rank 1: --out, --resume, --restart: differ from rank 0's: every rank must run the same command line");

  const std::vector<StartRecord> build = {study(), study(7, 9, 1)};
  CHECK(start_message(judge_start(build), build, "", kLabels).find("sadfor: rank 1: sadfor build: differs") == 0);

  // Another rank's failure is its own line behind its rank; rank 0's reads as in one process.
  const std::vector<StartRecord> other = {study(), failed()};
  CHECK(start_message(judge_start(other), other, "studies/x.json: cannot read the file", kLabels) ==
        "sadfor: rank 1: studies/x.json: cannot read the file");
  CHECK(start_message(judge_start(other), other, "sadfor: error: out of memory", kLabels) ==
        "sadfor: rank 1: error: out of memory");
  const std::vector<StartRecord> own = {failed(), study()};
  CHECK(start_message(judge_start(own), own, "studies/x.json: cannot read the file", kLabels) ==
        "studies/x.json: cannot read the file");

  CHECK(start_message(judge_start({study(), study()}), {study(), study()}, "", kLabels).empty());
}

TEST_CASE("one process: the agreement is its own record, with the failure message unchanged", "[agreement]") {
  const Session one;
  StartAgreement a = agree_on_start(one, study(), "", kLabels);
  CHECK(a.agreed);
  REQUIRE(a.threads.size() == 1);
  CHECK(a.threads[0].threads == 2);
  CHECK(a.threads[0].cores == 2);
  const std::string long_message(3 * kStartMessageBytes, 'x');
  a = agree_on_start(one, failed(), long_message, kLabels);
  CHECK_FALSE(a.agreed);
  CHECK(a.message == long_message);
}
