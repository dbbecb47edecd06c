// The pipeline of every command that keeps a crash-safe evaluation log (study, optimize, uq):
// parse the input, agree on it across the ranks (fingerprint), claim --out, evaluate, report. The
// command tail (the claim, the mapping of errors, the interrupted state, the writer's summary)
// exists here once; a command supplies its steps as a LoggedCommand and gets a CommandResult,
// which the command line turns into output and an exit status.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "cluster/session.h"
#include "commands/common/output_claim.h"
#include "optimizer/evaluation_log.h"

namespace sadfor::app {

/// The options of a logged run, as the command line gives them.
struct LoggedRunOptions {
  int threads = 0;       ///< 0 = all hardware threads
  bool resume = false;   ///< reuse the evaluations in DIR/evaluations.log (the runs then repeat exactly)
  bool restart = false;  ///< discard DIR/evaluations.log; without either, a non-empty log is refused
  bool progress = true;  ///< progress on stderr (bar on a terminal, a line per 10 % otherwise)
  const std::atomic<bool>* cancel = nullptr;
  /// The process group; nullptr or a single process: evaluated here. Distributed: every rank runs
  /// the command, the ranks share its evaluations and rank 0 alone writes the outputs.
  const cluster::Session* session = nullptr;
};

/// How a command ended: its outputs are written (Done), its outputs are written but the design it
/// reports is not confirmed by its own verification and is reported infeasible (NotVerified: a
/// reliability-based optimize), it was interrupted and its finished evaluations stay in the log for
/// --resume (Interrupted), or its input, options or --out were refused (BadInput, with the one-line
/// reason in notice), or an output or the log could not be written (WriteFailed: a full disk, a
/// file-size limit, an I/O error or gnuplot failing, with the one-line reason in notice).
enum class CommandStatus { Done, NotVerified, Interrupted, BadInput, WriteFailed };

/// What a command reports. The texts are empty on a rank that does not write.
struct CommandResult {
  CommandStatus status = CommandStatus::Done;
  std::string summary;  ///< for stdout: the summary lines and the files written
  std::string notice;   ///< for stderr: why it stopped (interrupted, refused) and warnings
};

/// What the ranks of a logged command must agree on before any work.
struct StartCheck {
  std::string command;  ///< "study", "optimize" or "uq"
  std::string file;     ///< the input file as given (named in rank 0's message)
  std::string out_dir;
  bool resume = false, restart = false;
  int threads = 0;  ///< --threads (0 = all hardware threads); not agreed on, it does not change results
};

/// Refuses --resume with --restart, then runs parse: the command's reading and checking of its
/// input. In one process that is all (an exception from parse goes on unchanged) and the result is
/// the threads of the run. Under MPI every rank then takes part in the start agreement
/// (cluster/agreement) whether parse succeeded or threw: its build, plan_fingerprint() (called after
/// a successful parse: a cluster::fingerprint of what determines the work, the resolved plan) and
/// the options --out, --resume and --restart must match rank 0's, and every rank's parse must have
/// succeeded; otherwise every rank throws InputError with one message naming the first offending
/// rank. The result is then the threads the job has (cluster/rank_threads), and on rank 0 a
/// warning line when a rank has fewer cores than --threads (for the command's notice).
struct StartDecision {
  int threads = 0;
  std::string warning;  ///< "" or one line ending in a newline
};
StartDecision parse_and_agree(const cluster::Session* session, const StartCheck& check, const std::function<void()>& parse,
                              const std::function<std::uint64_t()>& plan_fingerprint);

/// The base of the evaluation log's record patches: the resolved default input document, so that
/// a record holds only what its input changes.
std::string log_base_document();

/// What --resume's audit of a log checked: the line for the command's summary ("" without --resume
/// or with an empty log), the log_audit object of the command's JSON summary (summary.json,
/// best.json: docs/studies.md, section 3) and whether the interrupt stopped the audit (then the
/// command writes no output).
struct LogAudit {
  std::string line;
  nlohmann::json report;
  bool interrupted = false;
};

/// The log_audit object of a run without --resume (nothing reused, nothing audited).
nlohmann::json unaudited_log_report();

/// SADFOR_LOG_AUDIT_SEED's value when set (to repeat an audit); throws InputError when it is not an
/// integer from 0 to 2^64 - 1. Checked at start, so that a malformed seed refuses the run before any work.
std::optional<std::uint64_t> given_audit_seed();

/// --resume's audit (docs/studies.md, section 3), called once the records the run reuses are known
/// (after its lookups or its evaluations) and before any output: re-runs max(8, 1 %) of the records
/// reused since the previous call, chosen by a seed (SADFOR_LOG_AUDIT_SEED when set, else a random
/// one), on the run's threads, each from its stored input, and throws opt::LogError naming the first
/// record whose result is not bit-identical. Records of the log that the run did not reuse are not
/// drawn. The test hook SADFOR_TEST_SKIP_LOG_AUDIT=1 turns the audit off (for a synthesized log
/// whose results are not real); the line and the report then say so.
LogAudit audit_log(opt::EvaluationLog& log, const LoggedRunOptions& options);

/// The steps of one logged command. Each may throw InputError for a refusal.
struct LoggedCommand {
  std::string name;                                 ///< "study", "optimize" or "uq"
  std::function<void()> parse;                      ///< reads and checks the input file
  std::function<std::uint64_t()> plan_fingerprint;  ///< what determines the work (see parse_and_agree)
  std::function<OutputClaim()> outputs;             ///< after parse: the run's owner and files in --out
  /// Runs the evaluations on `threads` threads (every rank); an Interrupted result carries its notice.
  std::function<CommandResult(int threads)> evaluate;
  /// On the writer only, after a finished evaluate: writes the outputs and adds the summary.
  std::function<void(int threads, CommandResult&)> report;
};

/// Runs command on the input file into out_dir: parse_and_agree, then --out must be given, then
/// claim_on_writer (lock, claim, log check), evaluate (an OutputError or LogError of the log or the
/// outputs becomes an InputError naming --out) and, unless interrupted and only on the writer,
/// report. Any InputError ends the run as BadInput with its message as the notice (on every rank:
/// the ranks agree on the verdict); a PlanningInterrupted from parse (the interrupt flag seen while
/// the input is read or planned) ends it as Interrupted, nothing written. From the claim on, the
/// interrupt flag is bound to out_dir (bind_output_interrupt), so that an interrupt in the output
/// phase stops it (OutputInterrupted) and also ends the run as Interrupted; an Interrupted run
/// leaves only its logs and owner file (remove_interrupted_outputs). On a rank that does not write,
/// the texts are empty.
CommandResult run_logged(const LoggedCommand& command, const std::string& file, const std::string& out_dir,
                         const LoggedRunOptions& options);

}  // namespace sadfor::app
