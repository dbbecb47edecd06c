#include "commands/common/logged_run.h"

#include <optional>

#include <nlohmann/json.hpp>

#include "cluster/agreement.h"
#include "cluster/rank_threads.h"
#include "commands/common/version.h"
#include "io/config_json.h"
#include "io/safe_output.h"
#include "optimizer/evaluation_log.h"
#include "optimizer/evaluator.h"

namespace sadfor::app {

StartDecision parse_and_agree(const cluster::Session* session, const StartCheck& check, const std::function<void()>& parse,
                              const std::function<std::uint64_t()>& plan_fingerprint) {
  const int threads = opt::resolved_threads({check.threads, nullptr});
  // Before anything is created: a flag conflict is bad usage, not a reason to make --out.
  const auto checked_parse = [&] {
    refuse_resume_with_restart(check.resume, check.restart);
    parse();
  };
  if (session == nullptr || !session->distributed()) {
    checked_parse();
    return {threads, ""};
  }
  std::string failure;
  std::uint64_t plan = 0;
  bool ok = true;
  try {
    checked_parse();
    plan = plan_fingerprint();
  } catch (const InputError& e) {
    ok = false;
    failure = e.what();
  } catch (const std::exception& e) {
    ok = false;
    failure = std::string("sadfor: error: ") + e.what();
  }
  const std::string options = nlohmann::json{{"out", check.out_dir}, {"resume", check.resume}, {"restart", check.restart}}.dump();
  const cluster::StartRecord mine =
      cluster::start_record(check.command, ok, {threads, cluster::usable_cores()}, cluster::fingerprint(version_text()),
                            plan, cluster::fingerprint(options));
  const cluster::StartLabels labels{"input file " + nlohmann::json(check.file).dump(), "--out, --resume, --restart"};
  const cluster::StartAgreement agreement = cluster::agree_on_start(*session, mine, failure, labels);
  if (!agreement.agreed) throw InputError(agreement.message);
  const std::string warning = session->root() ? cluster::binding_warning(agreement.threads) : std::string();
  return {cluster::threads_available(agreement.threads), warning.empty() ? "" : warning + "\n"};
}

namespace {

/// The steps up to a finished (or interrupted) evaluation and, on the writer, the report; every
/// refusal is an InputError.
CommandResult run_steps(const LoggedCommand& command, const std::string& file, const std::string& out_dir,
                        const LoggedRunOptions& options, bool writer) {
  const StartDecision start = parse_and_agree(options.session, {command.name, file, out_dir, options.resume, options.restart, options.threads},
                                      [&] {
                                        command.parse();
                                        if (out_dir.empty()) throw InputError("--out: value \"\": required (the output directory)");
                                      },
                                      command.plan_fingerprint);
  std::optional<OutputDirectoryLock> lock;
  OutputClaim claim = command.outputs();
  claim.input = file;
  claim_on_writer(options.session, out_dir, options.resume, options.restart, lock, claim);
  const std::string where = "--out: value " + nlohmann::json(out_dir).dump() + ": ";
  CommandResult result;
  try {
    result = command.evaluate(start.threads);
  } catch (const OutputWriteError& e) {
    return {CommandStatus::WriteFailed, "", where + e.what()};
  } catch (const opt::LogWriteError& e) {
    return {CommandStatus::WriteFailed, "", where + e.what()};
  } catch (const OutputError& e) {
    throw InputError(where + e.what());
  } catch (const opt::LogError& e) {
    throw InputError(where + e.what());
  }
  const bool finished = result.status == CommandStatus::Done || result.status == CommandStatus::NotVerified;
  if (finished && writer) {
    // The output phase: a failure here leaves the files written so far but no manifest, exit 4.
    try {
      command.report(start.threads, result);
      write_output_manifest(out_dir, claim);
    } catch (const OutputError& e) {
      return {CommandStatus::WriteFailed, "", where + e.what()};
    }
  }
  result.notice = start.warning + result.notice;
  return result;
}

}  // namespace

CommandResult run_logged(const LoggedCommand& command, const std::string& file, const std::string& out_dir,
                         const LoggedRunOptions& options) {
  const bool writer = options.session == nullptr || options.session->root();
  CommandResult result;
  try {
    result = run_steps(command, file, out_dir, options, writer);
  } catch (const InputError& e) {
    result = {CommandStatus::BadInput, "", e.what()};
  }
  if (!writer) {
    result.summary.clear();
    result.notice.clear();
  }
  return result;
}

}  // namespace sadfor::app
