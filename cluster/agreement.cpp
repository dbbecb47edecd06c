#include "cluster/agreement.h"

#include <algorithm>
#include <cstdio>
#include <cstring>

namespace sadfor::cluster {
namespace {

std::string command_of(const StartRecord& r) { return std::string(r.command, strnlen(r.command, sizeof r.command)); }

std::string hex(std::uint64_t v) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

std::string quoted(const std::string& s) { return "\"" + s + "\""; }

}  // namespace

std::uint64_t fingerprint(std::string_view bytes, std::uint64_t seed) {
  std::uint64_t h = seed;
  for (const char c : bytes) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001b3ULL;
  }
  return h;
}

StartRecord start_record(std::string_view command, bool ok, RankThreads threads, std::uint64_t build, std::uint64_t plan,
                         std::uint64_t options) {
  StartRecord r;
  if (!command.empty()) std::memcpy(r.command, command.data(), std::min(command.size(), sizeof r.command - 1));
  r.ok = ok ? 1 : 0;
  r.threads = threads.threads;
  r.usable_cores = threads.cores;
  if (ok) {
    r.build = build;
    r.plan = plan;
    r.options = options;
  }
  return r;
}

StartVerdict judge_start(const std::vector<StartRecord>& records) {
  using Kind = StartVerdict::Kind;
  for (std::size_t r = 0; r < records.size(); ++r)
    if (records[r].ok != 1) return {Kind::Failed, static_cast<int>(r)};
  for (std::size_t r = 1; r < records.size(); ++r) {
    const StartRecord& a = records[0];
    const StartRecord& b = records[r];
    const int rank = static_cast<int>(r);
    if (command_of(a) != command_of(b)) return {Kind::Command, rank};
    if (a.build != b.build) return {Kind::Build, rank};
    if (a.plan != b.plan) return {Kind::Plan, rank};
    if (a.options != b.options) return {Kind::Options, rank};
  }
  return {};
}

std::string start_message(const StartVerdict& v, const std::vector<StartRecord>& records, const std::string& failure_message,
                          const StartLabels& labels) {
  using Kind = StartVerdict::Kind;
  if (v.kind == Kind::Agreed) return "";
  // Rank 0's own failure reads as it does in one process: every rank usually fails the same way.
  if (v.kind == Kind::Failed && v.rank == 0) return failure_message;
  const std::string who = "sadfor: rank " + std::to_string(v.rank) + ": ";
  const StartRecord& a = records.at(0);
  const StartRecord& b = records.at(static_cast<std::size_t>(v.rank));
  switch (v.kind) {
    case Kind::Failed: {
      const std::string prefix = "sadfor: ";
      const bool has_prefix = failure_message.compare(0, prefix.size(), prefix) == 0;
      return who + (has_prefix ? failure_message.substr(prefix.size()) : failure_message);
    }
    case Kind::Command:
      return who + "command " + quoted(command_of(b)) + ": differs from rank 0's " + quoted(command_of(a)) +
             ": every rank must run the same command line";
    case Kind::Build:
      return who + "sadfor build: differs from rank 0's (fingerprint " + hex(b.build) + ", rank 0's " + hex(a.build) +
             "): every rank must run the same sadfor binary";
    case Kind::Plan:
      return who + labels.plan + ": differs from rank 0's (fingerprint " + hex(b.plan) + ", rank 0's " + hex(a.plan) +
             "): every rank must read identical inputs";
    case Kind::Options:
      return who + labels.options + ": differ from rank 0's: every rank must run the same command line";
    case Kind::Agreed:
      break;
  }
  return "";
}

static_assert(sizeof(StartRecord) == 24 + 4 * 4 + 3 * 8, "a start record has no padding");

StartAgreement agree_on_start(const Session& session, const StartRecord& mine, const std::string& failure_message,
                              const StartLabels& labels) {
  StartAgreement result;
  std::vector<StartRecord> records(static_cast<std::size_t>(session.size()));
  session.all_gather(&mine, sizeof mine, records.data());
  for (const StartRecord& r : records) result.threads.push_back({r.threads, r.usable_cores});
  const StartVerdict verdict = judge_start(records);
  if (verdict.kind == StartVerdict::Kind::Agreed) return result;
  std::string message;
  if (verdict.kind == StartVerdict::Kind::Failed) {
    // Every rank knows from the records which rank failed first: that one sends its message.
    char buffer[kStartMessageBytes] = {};
    if (session.rank() == verdict.rank)
      std::memcpy(buffer, failure_message.data(), std::min(failure_message.size(), sizeof buffer - 1));
    session.broadcast_from(verdict.rank, buffer, sizeof buffer);
    message = session.rank() == verdict.rank ? failure_message : std::string(buffer, strnlen(buffer, sizeof buffer));
  }
  result.agreed = false;
  result.message = start_message(verdict, records, message, labels);
  return result;
}

}  // namespace sadfor::cluster
