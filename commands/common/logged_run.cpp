#include "commands/common/logged_run.h"

#include <cstdlib>
#include <optional>
#include <random>

#include <nlohmann/json.hpp>

#include "cluster/agreement.h"
#include "cluster/rank_threads.h"
#include "commands/common/version.h"
#include "core/simulator.h"
#include "io/config_json.h"
#include "io/safe_output.h"
#include "io/text_format.h"
#include "optimizer/evaluator.h"

namespace sadfor::app {

std::string log_base_document() { return input_to_json(input_from_json(default_input_json())).dump(); }

namespace {

/// A logged input run again: the document must map back to itself (else it is not the input that
/// was run) and is simulated with the options every logged simulation uses.
SimulationResult rerun_logged_input(const std::string& doc) {
  const SimulationInput in = input_from_json(nlohmann::json::parse(doc));
  if (input_to_json(in).dump() != doc) throw std::invalid_argument("the stored input does not map back to itself");
  return simulate(in);
}

/// The rule the audit follows, as the log_audit report states it.
constexpr const char* kAuditRule = "max(8, ceil(1 %)) of the records reused from the log (all when fewer than 8), re-run and compared bit for bit";

}  // namespace

std::optional<std::uint64_t> given_audit_seed() {
  const char* given = std::getenv("SADFOR_LOG_AUDIT_SEED");
  if (given == nullptr) return std::nullopt;
  const std::string s(given);
  std::size_t used = 0;
  unsigned long long v = 0;
  try {
    v = std::stoull(s, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (s.empty() || used != s.size() || s[0] == '-' || s[0] == '+' || s[0] == ' ')
    throw InputError("SADFOR_LOG_AUDIT_SEED: value " + value_text(nlohmann::json(s), 1000) + ": an integer from 0 to 18446744073709551615");
  return v;
}

nlohmann::json unaudited_log_report() {
  return {{"status", "not resumed"}, {"records_in_log", 0}, {"reused", 0}, {"sample", 0}, {"audited", 0}, {"seed", nullptr}, {"rule", kAuditRule}};
}

LogAudit audit_log(opt::EvaluationLog& log, const LoggedRunOptions& options) {
  LogAudit a;
  if (!options.resume) {
    a.report = unaudited_log_report();
    return a;
  }
  const char* skip = std::getenv("SADFOR_TEST_SKIP_LOG_AUDIT");
  opt::AuditOptions ao;
  ao.enabled = skip == nullptr || std::string(skip) != "1";
  if (ao.enabled) {
    const std::optional<std::uint64_t> given = given_audit_seed();
    std::random_device rd;
    ao.seed = given ? *given : (static_cast<std::uint64_t>(rd()) << 32) ^ rd();
  }
  ao.evaluator = {options.threads, options.cancel};
  const opt::AuditReport r = log.audit(rerun_logged_input, ao);
  a.interrupted = r.audited < r.sample;
  a.report = {{"status", !r.enabled ? "skipped by the test hook SADFOR_TEST_SKIP_LOG_AUDIT=1: the reused records were not checked"
                         : r.reused == 0 ? "nothing reused"
                                         : "bit-identical"},
              {"records_in_log", r.records},
              {"reused", r.reused},
              {"sample", r.sample},
              {"audited", r.audited},
              {"seed", r.enabled ? nlohmann::json(r.seed) : nlohmann::json(nullptr)},
              {"rule", kAuditRule}};
  if (r.records == 0) return a;
  const std::string held = "the log holds " + std::to_string(r.records) + " records";
  if (!r.enabled) {
    a.line = "log audit: skipped (test hook SADFOR_TEST_SKIP_LOG_AUDIT=1): " + std::to_string(r.reused) + " reused records unchecked (" +
             held + ")\n";
    return a;
  }
  a.line = "log audit: " + std::to_string(r.audited) + " of " + std::to_string(r.reused) + " reused records re-run (sample " +
           std::to_string(r.sample) + ", seed " + std::to_string(r.seed) + "; " + held + ")" +
           (a.interrupted ? ", interrupted before the rest\n" : ", all bit-identical\n");
  return a;
}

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
  const cluster::StartLabels labels{"input file " + value_text(nlohmann::json(check.file), 1000), "--out, --resume, --restart"};
  const cluster::StartAgreement agreement = cluster::agree_on_start(*session, mine, failure, labels);
  if (!agreement.agreed) throw InputError(agreement.message);
  const std::string warning = session->root() ? cluster::binding_warning(agreement.threads) : std::string();
  return {cluster::threads_available(agreement.threads), warning.empty() ? "" : warning + "\n"};
}

namespace {

/// The end of a run whose output phase was interrupted (OutputInterrupted).
CommandResult stopped_while_writing(const std::string& out_dir) {
  return {CommandStatus::Interrupted, "",
          "sadfor: interrupted while the outputs were written; every evaluation is kept in " + path_in(out_dir, "evaluations.log") +
              " and the outputs written so far were removed (no manifest): rerun with --resume to write them\n"};
}

/// The steps up to a finished (or interrupted) evaluation and, on the writer, the report; every
/// refusal is an InputError. An interrupted run leaves only its logs and owner file in out_dir.
CommandResult run_steps(const LoggedCommand& command, const std::string& file, const std::string& out_dir,
                        const LoggedRunOptions& options, bool writer) {
  const StartDecision start = parse_and_agree(options.session, {command.name, file, out_dir, options.resume, options.restart, options.threads},
                                      [&] {
                                        command.parse();
                                        if (out_dir.empty()) throw InputError("--out: value \"\": required (the output directory)");
                                        // Refused before any work, not after the evaluations (where the audit runs).
                                        if (options.resume) (void)given_audit_seed();
                                      },
                                      command.plan_fingerprint);
  std::optional<OutputDirectoryLock> lock;
  OutputClaim claim = command.outputs();
  claim.input = file;
  claim_on_writer(options.session, out_dir, options.resume, options.restart, lock, claim);
  if (writer) bind_output_interrupt(out_dir, options.cancel);
  const std::string where = "--out: value " + value_text(nlohmann::json(out_dir), 1000) + ": ";
  CommandResult result;
  try {
    result = command.evaluate(start.threads);
  } catch (const OutputInterrupted&) {
    result = stopped_while_writing(out_dir);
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
    } catch (const OutputInterrupted&) {
      result = stopped_while_writing(out_dir);
    } catch (const OutputError& e) {
      return {CommandStatus::WriteFailed, "", where + e.what()};
    }
  }
  if (result.status == CommandStatus::Interrupted && writer) {
    try {
      remove_interrupted_outputs(out_dir, claim);
    } catch (const OutputError& e) {
      result.notice += "sadfor: warning: " + std::string(e.what()) + "\n";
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
  } catch (const PlanningInterrupted& e) {
    result = {CommandStatus::Interrupted, "", std::string(e.what()) + "\n"};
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
