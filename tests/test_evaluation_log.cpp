// Tests of optimizer/evaluation_log: the FNV-1a hash against its published test vectors, bit-exact
// round trip of a result summary, and the crash cases of the log (torn last line, resume, truncate).
#include <catch2/catch.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <vector>
#include <unistd.h>

#include "optimizer/evaluation_log.h"

using namespace sadfor;
namespace fs = std::filesystem;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

SimulationResult sample_result(double t) {
  SimulationResult r;
  r.status = RunStatus::Armed;
  r.message = "armed, \"quoted\"\nsecond line";
  r.arming_time_s = t;
  r.revolutions_to_arm = t * 3200.0 / 60.0;
  r.safety_distance_m = 207.0 * t;
  r.cycles = 17;
  r.impacts = 182;
  r.tooth_skips = 1;
  r.max_F12_N = 0.1 + 1e-17;
  r.max_Pn_N = 1.0 / 3.0;
  r.energy.balance_rel_error = 2.4e-10;
  return r;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

}  // namespace

TEST_CASE("evaluation log: FNV-1a 64 test vectors") {
  // Published FNV-1a 64-bit values (Fowler/Noll/Vo test suite).
  CHECK(opt::fnv1a64("") == 0xcbf29ce484222325ull);
  CHECK(opt::fnv1a64("a") == 0xaf63dc4c8601ec8cull);
  CHECK(opt::fnv1a64("foobar") == 0x85944171f73967e8ull);
  CHECK(opt::key_hex(0x00000000000000abull) == "00000000000000ab");
  CHECK(opt::key_hex(0xcbf29ce484222325ull) == "cbf29ce484222325");
}

TEST_CASE("evaluation log: a summary survives the JSON round trip bit for bit") {
  const SimulationResult r = sample_result(0.1 + 0.2);
  const SimulationResult b = opt::summary_from_json(nlohmann::json::parse(opt::summary_to_json(r).dump()));
  CHECK(b.status == r.status);
  CHECK(b.message == r.message);
  CHECK(same_bits(b.arming_time_s, r.arming_time_s));
  CHECK(same_bits(b.revolutions_to_arm, r.revolutions_to_arm));
  CHECK(same_bits(b.max_F12_N, r.max_F12_N));
  CHECK(same_bits(b.max_Pn_N, r.max_Pn_N));
  CHECK(same_bits(b.energy.balance_rel_error, r.energy.balance_rel_error));
  CHECK(b.cycles == 17);
  CHECK(b.tooth_skips == 1);
  RunStatus st;
  CHECK(opt::parse_status("tooth_skip", st));
  CHECK(st == RunStatus::ToothSkip);
  CHECK_FALSE(opt::parse_status("armd", st));
  CHECK_THROWS_AS(opt::summary_from_json(nlohmann::json{{"status", "armed"}}), std::invalid_argument);
}

// The regulation margin (docs/model.md 9.7) travels with a cached result: a value with its tooth,
// time and arm bit for bit, an absent one as null (not 0); a record without the keys (an older
// format) or with a partly null margin is malformed, never read as a run without a margin.
TEST_CASE("evaluation log: the regulation margin survives the round trip, null stays null") {
  SimulationResult r = sample_result(0.3);
  r.engagement_margin_mm = -0.1 / 3.0;
  r.engagement_margin_tooth = -14;
  r.engagement_margin_time_s = 0.1 + 0.2;
  r.engagement_margin_arm = "entrance";
  const nlohmann::json j = opt::summary_to_json(r);
  CHECK(j.at("double_contact_clearance_mm").is_null());
  const SimulationResult b = opt::summary_from_json(nlohmann::json::parse(j.dump()));
  REQUIRE(b.engagement_margin_mm.has_value());
  CHECK(same_bits(*b.engagement_margin_mm, *r.engagement_margin_mm));
  CHECK(b.engagement_margin_tooth == -14);
  CHECK(same_bits(b.engagement_margin_time_s, r.engagement_margin_time_s));
  CHECK(b.engagement_margin_arm == "entrance");
  CHECK_FALSE(b.double_contact_clearance_mm.has_value());

  nlohmann::json old = j;
  old.erase("engagement_margin_mm");
  CHECK_THROWS_AS(opt::summary_from_json(old), std::invalid_argument);
  nlohmann::json partly = j;
  partly["double_contact_clearance_tooth"] = 3;
  CHECK_THROWS_AS(opt::summary_from_json(partly), std::invalid_argument);
  nlohmann::json bad_arm = j;
  bad_arm["engagement_margin_arm"] = "pallet";
  CHECK_THROWS_AS(opt::summary_from_json(bad_arm), std::invalid_argument);
}

TEST_CASE("evaluation log: resume keeps whole records, drops a torn line, and continues on a new line") {
  const fs::path p = fs::temp_directory_path() / ("sadfor_test_log_" + std::to_string(::getpid()) + ".log");
  const std::string in1 = R"({"x":1})", in2 = R"({"x":2})", in3 = R"({"x":3})";
  {
    opt::EvaluationLog log(p.string(), false);
    log.append(in1, sample_result(0.5));
    log.append(in2, sample_result(0.25));
  }
  // A killed process: half of a third record without its newline.
  const std::string whole = slurp(p);
  {
    std::ofstream(p, std::ios::binary | std::ios::app) << "{\"key\":\"" << opt::evaluation_key(in3) << "\",\"result\":{\"status\":\"ar";
  }
  {
    opt::EvaluationLog log(p.string(), true);
    REQUIRE(log.size() == 2);
    REQUIRE(log.find(in1));
    CHECK(log.find(in1)->arming_time_s == 0.5);
    CHECK(log.find(in2)->arming_time_s == 0.25);
    CHECK(!log.find(in3));
    log.append(in3, sample_result(0.125));
  }
  {
    opt::EvaluationLog log(p.string(), true);
    CHECK(log.size() == 3);
    REQUIRE(log.find(in3));
    CHECK(log.find(in3)->arming_time_s == 0.125);
  }
  {
    opt::EvaluationLog log(p.string(), false);  // a fresh run truncates
    CHECK(log.size() == 0);
  }
  CHECK(slurp(p).empty());
  CHECK(whole.find('\n') != std::string::npos);
  fs::remove(p);
  CHECK_THROWS_AS(opt::EvaluationLog("/nonexistent_dir_sadfor/x.log", false), std::runtime_error);
}

TEST_CASE("evaluation log: the key covers the model version and the input") {
  const std::string in = R"({"design":{"b_mm":4.25}})";
  CHECK(opt::evaluation_key(in) == opt::key_hex(opt::fnv1a64(std::string(opt::kModelVersion) + "\n" + in)));
  CHECK(opt::evaluation_key(in) != opt::key_hex(opt::fnv1a64(in)));
  CHECK(opt::evaluation_key(in) != opt::evaluation_key(R"({"design":{"b_mm":4.2}})"));
}

TEST_CASE("evaluation log: tampered, foreign-version and mismatched records are not reused") {
  const fs::path p = fs::temp_directory_path() / ("sadfor_test_log_tamper_" + std::to_string(::getpid()) + ".log");
  const std::string in1 = R"({"x":1})", in2 = R"({"x":2})";
  {
    opt::EvaluationLog log(p.string(), false);
    log.append(in1, sample_result(0.5));
  }
  const std::string good = slurp(p);
  const std::size_t second = good.find('\n') + 1;  // the header, then the record
  const std::string header = good.substr(0, second), record = good.substr(second);
  auto reopen_with = [&](const std::string& text) {
    std::ofstream(p, std::ios::binary | std::ios::trunc) << text;
    opt::EvaluationLog log(p.string(), true);
    return log.size();
  };
  REQUIRE(reopen_with(good) == 1);
  // The result edited by hand: still parseable, but the checksum no longer matches.
  nlohmann::json j = nlohmann::json::parse(record);
  j["result"]["arming_time_s"] = 0.75;
  CHECK(reopen_with(header + j.dump() + "\n") == 0);
  // Another model version: the checksum covers it, so its records are run again.
  j = nlohmann::json::parse(record);
  j["check"] = opt::key_hex(opt::fnv1a64(std::string(opt::kLogFormat) + "\nsadfor-0.0 an older model\n" + j.at("key").get<std::string>() +
                                          "\n" + j.at("patch").dump() + "\n" + j.at("result").dump()));
  CHECK(reopen_with(header + j.dump() + "\n") == 0);
  // A record moved to another input's key: indexed, but its input is not the one looked up.
  j = nlohmann::json::parse(record);
  {
    std::ofstream(p, std::ios::binary | std::ios::trunc) << header << record;
    opt::EvaluationLog log(p.string(), true);
    CHECK(!log.find(in2));
  }
  // A deeply nested line is skipped, not a crash.
  CHECK(reopen_with(header + std::string(100000, '[') + "\n" + record) == 1);
  CHECK(reopen_with(header + record.substr(0, record.size() - 2) + ",\"extra\":" + std::string(100000, '[') + std::string(100000, ']') + "}\n") == 0);
  // A line longer than the bound is skipped without being held; the next line still counts.
  CHECK(reopen_with(header + std::string(opt::kMaxLogLineBytes + 10, 'x') + "\n" + record) == 1);
  // A damaged header or one of another format is refused (its records' inputs cannot be known).
  CHECK_THROWS_AS(reopen_with(R"({"format":"sadfor-evaluation-log-9","base":{}})" "\n" + record), opt::LogError);
  nlohmann::json h = nlohmann::json::parse(header);
  h["base"]["x"] = 5;
  CHECK_THROWS_AS(reopen_with(h.dump() + "\n" + record), opt::LogError);
  REQUIRE(reopen_with(good) == 1);
  {
    opt::EvaluationLog log(p.string(), true);
    CHECK(!log.find(in2));
    REQUIRE(log.find(in1));
  }
  fs::remove(p);
}

TEST_CASE("evaluation log: a record holds a patch against the header's base that restores its input byte for byte") {
  const fs::path p = fs::temp_directory_path() / ("sadfor_test_log_patch_" + std::to_string(::getpid()) + ".log");
  const std::string base = R"({"a":{"b":1.0,"c":[1,2,3],"d":"x"},"e/f~":0.0})";
  // 1 for 1.0, -0.0 for 0.0, arrays of other lengths, added and removed keys, keys with '/' and '~'.
  const std::vector<std::string> inputs = {R"({"a":{"b":1,"c":[1,2,3],"d":"x"},"e/f~":0.0})", R"({"a":{"b":1.0,"c":[1,2],"d":"x"},"e/f~":-0.0})",
                                           R"({"a":{"b":1.0,"c":[1,2,3,4]},"e/f~":0.0,"g":null})", base};
  {
    opt::EvaluationLog log(p.string(), false, base);
    for (std::size_t i = 0; i < inputs.size(); ++i) log.append(inputs[i], sample_result(0.1 * static_cast<double>(i + 1)));
  }
  const std::string text = slurp(p);
  CHECK(std::count(text.begin(), text.end(), '\n') == 5);
  CHECK(text.find(R"("format":"sadfor-evaluation-log-4")") != std::string::npos);
  CHECK(text.find(R"("d":"x")") == text.rfind(R"("d":"x")"));  // the base is written once
  opt::EvaluationLog log(p.string(), true, "{}");
  REQUIRE(log.size() == inputs.size());
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    INFO(inputs[i]);
    REQUIRE(log.find(inputs[i]));
    CHECK(same_bits(log.find(inputs[i])->arming_time_s, 0.1 * static_cast<double>(i + 1)));
  }
  CHECK(!log.find(R"({"a":{"b":1.0,"c":[1,2,3],"d":"x"},"e/f~":0})"));
  fs::remove(p);
}

TEST_CASE("evaluation log: a log-3 file (whole records, no header) is still read and continued as such") {
  const fs::path p = fs::temp_directory_path() / ("sadfor_test_log_v3_" + std::to_string(::getpid()) + ".log");
  const std::string in1 = R"({"x":1})", in2 = R"({"x":2})";
  const std::string old = opt::EvaluationLog::record_line(in1, sample_result(0.5));
  std::ofstream(p, std::ios::binary) << old;
  {
    opt::EvaluationLog log(p.string(), true, R"({"x":0})");
    REQUIRE(log.size() == 1);
    CHECK(log.find(in1)->arming_time_s == 0.5);
    log.append(in2, sample_result(0.25));
  }
  CHECK(slurp(p) == old + opt::EvaluationLog::record_line(in2, sample_result(0.25)));
  opt::EvaluationLog log(p.string(), true);
  CHECK(log.size() == 2);
  fs::remove(p);
}

TEST_CASE("evaluation log: the audit re-runs max(8, 1 %) of the reused records chosen by its seed and names the first that differs") {
  const fs::path p = fs::temp_directory_path() / ("sadfor_test_log_audit_" + std::to_string(::getpid()) + ".log");
  const auto input = [](int i) { return R"({"x":)" + std::to_string(i) + "}"; };
  const auto truth = [](const std::string& doc) { return sample_result(nlohmann::json::parse(doc).at("x").get<double>() / 1024.0); };
  {
    opt::EvaluationLog log(p.string(), false);
    for (int i = 0; i < 1000; ++i) log.append(input(i), truth(input(i)));
  }
  std::vector<std::string> seen;
  std::mutex m;
  const opt::Rerun counting = [&](const std::string& doc) {
    std::lock_guard<std::mutex> lk(m);
    seen.push_back(doc);
    return truth(doc);
  };
  const auto x_of = [](const std::string& doc) { return nlohmann::json::parse(doc).at("x").get<int>(); };
  opt::AuditOptions ao;
  ao.seed = 42;
  ao.evaluator.threads = 2;
  // The run reuses 900 of the 1000 records: 9 of those 900 are re-run, none of the other 100.
  const auto audit_of_900 = [&](const opt::AuditOptions& options, const opt::Rerun& rerun) {
    opt::EvaluationLog log(p.string(), true);
    for (int i = 0; i < 900; ++i) REQUIRE(log.find(input(i)));
    return log.audit(rerun, options);
  };
  const opt::AuditReport r = audit_of_900(ao, counting);
  CHECK(r.records == 1000);
  CHECK(r.reused == 900);
  CHECK(r.sample == 9);
  CHECK(r.audited == 9);
  CHECK(r.seed == 42);
  REQUIRE(seen.size() == 9);
  for (const std::string& doc : seen) CHECK(x_of(doc) < 900);
  std::sort(seen.begin(), seen.end());
  std::vector<std::string> first = seen;
  seen.clear();
  audit_of_900(ao, counting);  // the same seed and the same lookups, the same sample
  std::sort(seen.begin(), seen.end());
  CHECK(seen == first);
  seen.clear();
  ao.seed = 43;
  audit_of_900(ao, counting);
  std::sort(seen.begin(), seen.end());
  CHECK(seen != first);
  // One bit off in one re-run result: refused, naming that record's line and field.
  const std::string victim = first.front();
  const opt::Rerun off_by_one_bit = [&](const std::string& doc) {
    SimulationResult s = truth(doc);
    if (doc == victim) s.safety_distance_m = std::nextafter(s.safety_distance_m, 1e300);
    return s;
  };
  ao.seed = 42;
  try {
    audit_of_900(ao, off_by_one_bit);
    FAIL("the audit accepted a record that does not reproduce");
  } catch (const opt::LogError& e) {
    const std::string what = e.what();
    CHECK(what.find("line " + std::to_string(x_of(victim) + 2)) != std::string::npos);
    CHECK(what.find("safety_distance_m") != std::string::npos);
    CHECK(what.find('\n') == std::string::npos);
  }
  // Disabled: the reused records are counted, none is re-run.
  ao.enabled = false;
  seen.clear();
  const opt::AuditReport off = audit_of_900(ao, counting);
  CHECK(off.reused == 900);
  CHECK(off.audited == 0);
  CHECK(seen.empty());
  fs::remove(p);
}

TEST_CASE("evaluation log: each audit round draws from the records reused since the last one") {
  const fs::path p = fs::temp_directory_path() / ("sadfor_test_log_rounds_" + std::to_string(::getpid()) + ".log");
  const auto input = [](int i) { return R"({"x":)" + std::to_string(i) + "}"; };
  {
    opt::EvaluationLog log(p.string(), false);
    for (int i = 0; i < 100; ++i) log.append(input(i), sample_result(0.5));
  }
  std::vector<std::string> seen;
  std::mutex m;
  const opt::Rerun counting = [&](const std::string&) {
    std::lock_guard<std::mutex> lk(m);
    seen.emplace_back();
    return sample_result(0.5);
  };
  opt::EvaluationLog log(p.string(), true);
  opt::AuditOptions ao;
  ao.seed = 7;
  for (int i = 0; i < 5; ++i) REQUIRE(log.find(input(i)));
  CHECK(log.audit(counting, ao).audited == 5);
  // Found again, the 5 are not drawn again; 20 new ones give a round of 8.
  for (int i = 0; i < 25; ++i) REQUIRE(log.find(input(i)));
  seen.clear();
  const opt::AuditReport r = log.audit(counting, ao);
  CHECK(seen.size() == 8);
  CHECK(r.reused == 25);
  CHECK(r.sample == 13);
  CHECK(r.audited == 13);
  // A record another rank replayed is marked by its key; a key the log does not hold marks nothing.
  CHECK(log.mark_reused(opt::evaluation_key(input(50))));
  CHECK_FALSE(log.mark_reused(opt::evaluation_key(R"({"x":1000})")));
  CHECK_FALSE(log.mark_reused("not a key"));
  seen.clear();
  CHECK(log.audit(counting, ao).reused == 26);
  CHECK(seen.size() == 1);
  fs::remove(p);
}

TEST_CASE("evaluation log: a small pool of reused records is audited with 8 of them, or all when it has fewer") {
  const fs::path p = fs::temp_directory_path() / ("sadfor_test_log_audit8_" + std::to_string(::getpid()) + ".log");
  for (const int n : {5, 300}) {
    {
      opt::EvaluationLog log(p.string(), false);
      for (int i = 0; i < n; ++i) log.append(R"({"x":)" + std::to_string(i) + "}", sample_result(0.5));
    }
    opt::EvaluationLog log(p.string(), true);
    for (int i = 0; i < n; ++i) REQUIRE(log.find(R"({"x":)" + std::to_string(i) + "}"));
    std::atomic<int> calls{0};
    const opt::AuditReport r = log.audit([&](const std::string&) { ++calls; return sample_result(0.5); }, {});
    CHECK(r.sample == static_cast<std::size_t>(std::min(n, 8)));
    CHECK(calls == std::min(n, 8));
  }
  // Nothing reused, nothing re-run.
  opt::EvaluationLog log(p.string(), true);
  std::atomic<int> calls{0};
  const opt::AuditReport r = log.audit([&](const std::string&) { ++calls; return sample_result(0.5); }, {});
  CHECK(r.records == 300);
  CHECK(r.reused == 0);
  CHECK(r.sample == 0);
  CHECK(calls == 0);
  fs::remove(p);
}

TEST_CASE("evaluation log: a record moved to another key is neither found nor sent to another rank") {
  // Sent, it would be replayed on another rank under a key that marks no record for the audit.
  const fs::path p = fs::temp_directory_path() / ("sadfor_test_log_moved_" + std::to_string(::getpid()) + ".log");
  const std::string a = R"({"x":1})", b = R"({"x":2})";
  {
    opt::EvaluationLog log(p.string(), false);
    log.append(a, sample_result(0.5));
    log.append(b, sample_result(0.25));
  }
  // Record a's line under b's key, its check recomputed (the rule is in evaluation_log.cpp).
  std::istringstream in(slurp(p));
  std::string line, moved;
  for (int n = 0; std::getline(in, line); ++n) {
    if (n != 1) {
      if (n != 2) moved += line + "\n";
      continue;
    }
    nlohmann::json j = nlohmann::json::parse(line);
    j["key"] = opt::evaluation_key(b);
    const std::string bytes = std::string(opt::kLogFormat) + '\n' + std::string(opt::kModelVersion) + '\n' + j.at("key").get<std::string>() +
                              '\n' + j.at("patch").dump() + '\n' + j.at("result").dump();
    j["check"] = opt::key_hex(opt::fnv1a64(bytes));
    moved += j.dump() + "\n";
  }
  {
    std::ofstream out(p, std::ios::binary | std::ios::trunc);
    out << moved;
  }
  opt::EvaluationLog log(p.string(), true);
  REQUIRE(log.size() == 1);  // indexed under b's key
  CHECK_FALSE(log.find(a));
  CHECK_FALSE(log.find(b));
  int visited = 0;
  log.for_each_record([&](const std::string&, const SimulationResult&) { ++visited; });
  CHECK(visited == 0);
  fs::remove(p);
}

TEST_CASE("evaluation log: records the run does not reuse cannot dilute the audit of those it reuses (issue 22 review)") {
  // A forger appends many genuine records that the run never reuses and alters a few that it does
  // (their checks recomputed, here by appending them with another result). Drawn from the whole log,
  // a sample of 20 of 2000 records would almost never meet the 5 reused ones; drawn from the reused
  // ones, every one of them is re-run, whatever the seed.
  const fs::path p = fs::temp_directory_path() / ("sadfor_test_log_dilution_" + std::to_string(::getpid()) + ".log");
  const auto input = [](int i) { return R"({"x":)" + std::to_string(i) + "}"; };
  const auto truth = [](const std::string& doc) { return sample_result(nlohmann::json::parse(doc).at("x").get<double>() / 4096.0); };
  const std::vector<int> reused = {3, 700, 1201, 1500, 1999};
  {
    opt::EvaluationLog log(p.string(), false);
    for (int i = 0; i < 2000; ++i) {
      SimulationResult r = truth(input(i));
      if (std::find(reused.begin(), reused.end(), i) != reused.end()) r.safety_distance_m *= 2.0;  // forged
      log.append(input(i), r);
    }
  }
  const opt::Rerun rerun = [&](const std::string& doc) { return truth(doc); };
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    INFO("seed " << seed);
    opt::EvaluationLog log(p.string(), true);
    for (const int i : reused) REQUIRE(log.find(input(i)));
    opt::AuditOptions ao;
    ao.seed = seed;
    ao.evaluator.threads = 2;
    CHECK_THROWS_AS(log.audit(rerun, ao), opt::LogError);
  }
  fs::remove(p);
}
