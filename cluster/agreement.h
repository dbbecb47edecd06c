// The start agreement of a distributed command: before any work, every rank states what it is about
// to run (its command, fingerprints of its build, of its parsed plan and of the options that change
// results or outputs, whether its own parsing succeeded, and its threads and usable cores, which
// are reported, not agreed on: cluster/rank_threads) in one fixed-size record, and the ranks
// gather all records in one collective call. A rank that runs another subcommand, read another copy
// of the input or failed to read it therefore meets the others in the same call instead of leaving
// them waiting in a different one, and every rank reaches the same verdict: go on, or stop with one
// message (printed by rank 0) naming the first offending rank and what differs.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "cluster/rank_threads.h"
#include "cluster/session.h"

namespace sadfor::cluster {

/// 64-bit FNV-1a of bytes, continued from seed (pass a previous fingerprint to extend it). Detects
/// accidental differences (an edited or stale copy), not deliberate ones.
std::uint64_t fingerprint(std::string_view bytes, std::uint64_t seed = 0xcbf29ce484222325ULL);

/// What one rank is about to run, as sent to the others (plain bytes, the same size on every rank).
struct StartRecord {
  char command[24] = {};   ///< the subcommand, NUL-padded (longer names are cut)
  std::int32_t ok = 0;     ///< 1: this rank's parsing succeeded; 0: it failed (its message follows)
  std::int32_t threads = 0;       ///< this rank's --threads, resolved (not agreed on: ranks may differ)
  std::int32_t usable_cores = 0;  ///< cores this rank may run on (its CPU affinity)
  std::int32_t unused = 0;        ///< explicit, so that no byte sent is uninitialised padding
  std::uint64_t build = 0, plan = 0, options = 0;  ///< fingerprints; meaningful only when ok
};

/// A record of command with the given fingerprints (ok) or of a rank whose parsing failed.
StartRecord start_record(std::string_view command, bool ok, RankThreads threads, std::uint64_t build, std::uint64_t plan,
                         std::uint64_t options);

/// How rank 0 names the parts of its own command line in a message, e.g. plan "input file
/// \"studies/x.json\"" and options "--out, --resume, --restart".
struct StartLabels {
  std::string plan = "input";
  std::string options = "options";
};

/// The verdict on the gathered records (records[r] from rank r).
struct StartVerdict {
  enum class Kind { Agreed, Failed, Command, Build, Plan, Options };
  Kind kind = Kind::Agreed;
  int rank = -1;  ///< the first offending rank: the first that failed, else the first that differs from rank 0
};

/// Pure: the first rank whose parsing failed, else the first rank whose command, build, plan or
/// options (checked in this order) differ from rank 0's, else Agreed.
StartVerdict judge_start(const std::vector<StartRecord>& records);

/// The one line rank 0 prints for a verdict other than Agreed. failure_message is the failing
/// rank's own message (Kind::Failed); labels are rank 0's.
std::string start_message(const StartVerdict& verdict, const std::vector<StartRecord>& records, const std::string& failure_message,
                          const StartLabels& labels);

/// The failing rank's message is sent in this many bytes at most (longer ones are cut).
constexpr std::size_t kStartMessageBytes = 1024;

struct StartAgreement {
  bool agreed = true;
  std::string message;            ///< when not agreed: the line for rank 0 to print (every rank gets it)
  std::vector<RankThreads> threads;  ///< per rank, from the records
};

/// The collective: every rank of session calls it exactly once, with its own record and, when its
/// record is not ok, its own failure message; every rank gets the same result. A single process is
/// not asked (its own record decides: agreed exactly when ok, with failure_message unchanged).
StartAgreement agree_on_start(const Session& session, const StartRecord& mine, const std::string& failure_message,
                              const StartLabels& labels);

}  // namespace sadfor::cluster
