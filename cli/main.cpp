// The sadfor command line. Each subcommand is one add_*_command function that declares its options
// and returns the function that runs it; main only parses and turns every failure into exit code 2
// with one line on stderr. To add a subcommand, write add_x_command and push it in main.
#include <algorithm>
#include <csignal>
#include <functional>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "cli/exit_status.h"
#include "cli/interrupt.h"
#include "cluster/agreement.h"
#include "cluster/session.h"
#include "commands/bench/bench.h"
#include "commands/bench/study_bench.h"
#include "commands/common/version.h"
#include "commands/optimize/optimize.h"
#include "commands/paper/calibration.h"
#include "commands/paper/reproduce.h"
#include "commands/simulate/simulate.h"
#include "commands/study/study.h"
#include "commands/uq/uq.h"
#include "core/simulator.h"
#include "io/config_json.h"
#include "io/output.h"
#include "io/safe_output.h"
#include "io/text_format.h"

namespace {

using namespace sadfor;
using namespace sadfor::app;

struct Command {
  CLI::App* sub;             ///< the parsed subcommand, owned by the top-level CLI::App
  std::function<int()> run;  ///< runs it after a successful parse; returns the exit status
};

std::string dump(const nlohmann::json& j) { return j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace); }

/// Writes the whole stdout payload at once and reports a failed write, so output is never silently cut.
void print(const std::string& text) {
  std::cout << text << std::flush;
  if (!std::cout) throw OutputWriteError("sadfor: cannot write to standard output");
}

// ---- simulate ----------------------------------------------------------------------------------

Command add_simulate_command(CLI::App& app) {
  auto args = std::make_shared<SimulateRequest>();
  CLI::App* sub = app.add_subcommand("simulate", "Run one arming simulation and print its summary as JSON");
  sub->add_option("file", args->file, "Input JSON file (default: the nominal design)");
  sub->add_option("--set", args->sets, "Override one input value, KEY=VALUE with KEY a dotted path (design.b_mm=4.2)")
      ->allow_extra_args(false);
  sub->add_option("--history", args->history,
                  "Write the time history to FILE.csv and the impact log to FILE.impacts.csv");
  sub->add_option("--ensemble", args->ensemble,
                  "Also run N copies under random relative input perturbations of 1e-9 and 1e-6 and report their "
                  "spread and whether the input is chaotic (N from 2 to 1000)");
  sub->add_option("--seed", args->seed, "Seed of the --ensemble perturbations (default 1)")->needs("--ensemble");
  return {sub, [args] {
            print(dump(run_simulate(*args)) + "\n");
            return 0;
          }};
}

// ---- bench -------------------------------------------------------------------------------------

struct BenchArgs {
  bool json = false;
  int repeats = 0;  ///< 0 = automatic (core bench), 1 (study bench)
  std::vector<std::string> studies;  ///< --study FILE...: time whole studies on 1 and N threads instead
  int threads = 2;
  long max_run_rhs = 4000000;
};

int run_bench_command(const BenchArgs& args) {
  if (!args.studies.empty()) {
    const StudyBenchReport r = run_study_bench(args.studies, args.threads, args.repeats > 0 ? args.repeats : 1);
    print(args.json ? dump(study_bench_to_json(r)) + "\n" : study_bench_to_text(r));
    return 0;
  }
  BenchOptions opt;
  opt.repeats = args.repeats;
  opt.max_run_rhs = args.max_run_rhs;
  const BenchReport report = run_bench(checked_input(default_input_json()), opt);
  print(args.json ? dump(bench_to_json(report)) + "\n" : bench_to_text(report));
  return 0;
}

Command add_bench_command(CLI::App& app) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* sub = app.add_subcommand("bench", "Time the event-driven core against three matched-accuracy RK4 baselines in two accuracy classes");
  sub->add_flag("--json", args->json, "Print one JSON object instead of text");
  sub->add_option("--repeats", args->repeats,
                  "Simulations per timed batch (default: automatic); with --study, timed runs per thread count (default 1)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--max-run-rhs", args->max_run_rhs,
                  "Stop halving an RK4 baseline's step once one run takes more than half this many right-hand "
                  "sides (default 4000000)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--study", args->studies, "Time these study files on 1 thread and on --threads threads");
  sub->add_option("--threads", args->threads, "Threads of the parallel study run (default 2)")->check(CLI::Range(2, 256));
  return {sub, [args] { return run_bench_command(*args); }};
}

// ---- reproduce / calibrate ------------------------------------------------------------------

struct StudyDirArgs {
  std::string studies = "studies";
  std::string out = "results";
};

Command add_reproduce_command(CLI::App& app) {
  auto args = std::make_shared<StudyDirArgs>();
  CLI::App* sub = app.add_subcommand("reproduce", "Regenerate the paper's Tables 5 and 6 into results/");
  sub->add_option("--studies", args->studies, "Folder holding table6.json (default: studies)");
  sub->add_option("--out", args->out, "Output folder (default: results)");
  return {sub, [args] {
            print(run_reproduce(args->studies, args->out));
            return 0;
          }};
}

Command add_calibrate_command(CLI::App& app) {
  auto args = std::make_shared<StudyDirArgs>();
  CLI::App* sub = app.add_subcommand("calibrate", "Refit the calibrated parameter against Table 6 (docs/model.md)");
  sub->add_option("--studies", args->studies, "Folder holding table6.json (default: studies)");
  sub->add_option("--out", args->out, "Output folder for calibration.json (default: results)");
  return {sub, [args] {
            print(run_calibrate(args->studies, args->out));
            return 0;
          }};
}

// ---- study ----------------------------------------------------------------------------------

struct StudyArgs {
  std::string file;
  std::string out;
  int threads = 0;
  bool resume = false;
  bool restart = false;
  bool quiet = false;
};

/// The options study and optimize share: the input file, --out, --threads, --quiet.
void add_batch_options(CLI::App* sub, StudyArgs& args, const std::string& file_what, const std::string& out_what) {
  sub->add_option("file", args.file, file_what + " (JSON; schema in docs/commands/" + sub->get_name() + ".md)")->required();
  sub->add_option("--out", args.out, out_what)->required();
  sub->add_option("--threads", args.threads, "Worker threads (default: all hardware threads)")->check(CLI::Range(1, 256));
  sub->add_flag("--quiet", args.quiet, "No progress output on stderr");
}

/// Messages go to stderr as exactly one line whatever they contain.
int fail(const std::string& message, int status = kExitBadInput) {
  std::cerr << message_line(message) << '\n';
  return status;
}

/// Prints what a command reports (the summary on stdout, notices on stderr; a refusal as one line)
/// and returns its exit status. A rank that does not write reports empty texts.
int finish(const CommandResult& result) {
  if (result.status == CommandStatus::BadInput || result.status == CommandStatus::WriteFailed) {
    const int status = exit_status(result.status);
    return result.notice.empty() ? status : fail(result.notice, status);
  }
  if (!result.summary.empty()) print(result.summary);
  std::cerr << escaped_text(result.notice, true) << std::flush;
  return exit_status(result.status);
}

using LoggedRunFn = CommandResult (*)(const std::string&, const std::string&, const LoggedRunOptions&);

/// The options of the commands that keep a crash-safe log (study, optimize, uq): --resume and
/// --restart besides add_batch_options'. Each run gets them as LoggedRunOptions, with the interrupt
/// flag and the process group.
Command add_logged_batch_command(CLI::App& app, const cluster::Session& session, const std::string& name, const std::string& what,
                                 const std::string& file_what, const std::string& out_what, const std::string& resume_what,
                                 LoggedRunFn run, bool stop_watchdog = false) {
  auto args = std::make_shared<StudyArgs>();
  CLI::App* sub = app.add_subcommand(name, what);
  add_batch_options(sub, *args, file_what, out_what);
  sub->add_flag("--resume", args->resume, resume_what);
  sub->add_flag("--restart", args->restart, "Discard DIR/evaluations.log of an earlier run and start over");
  return {sub, [args, &session, run, stop_watchdog] {
            LoggedRunOptions opt;
            opt.threads = args->threads;
            opt.resume = args->resume;
            opt.restart = args->restart;
            opt.progress = !args->quiet;
            opt.cancel = &install_interrupt_flag();
            opt.session = &session;
            CommandResult result;
            if (stop_watchdog) run_with_stop_watchdog(*opt.cancel, [&] { result = run(args->file, args->out, opt); });
            else result = run(args->file, args->out, opt);
            return finish(result);
          }};
}

Command add_study_command(CLI::App& app, const cluster::Session& session) {
  return add_logged_batch_command(app, session, "study", "Evaluate every design x launch case of a study file in parallel",
                                                   "Study file", "Output directory (evaluations.csv, evaluations.log, tables, figures)",
                                                   "Reuse the finished evaluations in DIR/evaluations.log", &run_study_command);
}

// ---- optimize ---------------------------------------------------------------------------------

Command add_optimize_command(CLI::App& app, const cluster::Session& session) {
  Command c = add_logged_batch_command(
      app, session, "optimize", "Robust NLopt optimization of the pallet geometry, a reliability-based design, or a Pareto front",
      "Optimize file", "Output directory (best.json, best.input.json and history.csv, or pareto.*)",
      "Reuse the simulations in DIR/evaluations.log (the runs repeat exactly)", &run_optimize_command, true);
  c.sub->footer(std::string("Exit status: 0 done; 2 bad input or usage; ") + std::to_string(kExitNotVerified) +
                " a reliability-based design (requirement.probability) that its own verification does not confirm, reported "
                "infeasible with every output written; " + std::to_string(kExitWriteFailed) +
                " an output could not be written (full disk, file-size limit, I/O error, gnuplot failed); " +
                std::to_string(kExitInterrupted) + " interrupted (rerun with --resume).");
  return c;
}

// ---- uq ----------------------------------------------------------------------------------------

Command add_uq_command(CLI::App& app, const cluster::Session& session) {
  return add_logged_batch_command(
      app, session, "uq", "Uncertainty and reliability of a design: P(s outside the requirement), Sobol indices, corners", "uq file",
      "Output directory (samples.csv, summary.json, summary.md, evaluations.log, plots)",
      "Reuse the finished evaluations in DIR/evaluations.log", &run_uq_command);
}

}  // namespace

int main(int argc, char** argv) {
  // Before anything is written: a fatal signal then removes the temporaries it would leave, and a
  // file-size limit makes a write fail with EFBIG (reported, exit 4) instead of killing the process
  // without a word; gnuplot inherits the ignored SIGXFSZ, and its cut image is caught by its check.
  install_temporary_cleanup();
  std::signal(SIGXFSZ, SIG_IGN);
  // Under an MPI launcher every rank runs this main; only rank 0 reports (every rank reaches the
  // same verdict on the same input, and one line is wanted, not one per rank).
  std::optional<cluster::Session> session;
  try {
    session.emplace(&argc, &argv);
  } catch (const std::exception& e) {
    return fail(std::string("sadfor: error: ") + e.what());
  }
  const auto report = [&session](const std::string& message) {
    return session->root() ? fail(message) : kExitBadInput;
  };
  // A failure before a command runs. Under MPI the other ranks may be in the start agreement of a
  // distributed command (another command line on this rank): take part in it as a failed rank, so
  // that they stop with this rank's message instead of waiting for it.
  const auto report_before_start = [&session, &report, argc, argv](const std::string& message) {
    if (!session->distributed()) return report(message);
    const cluster::StartRecord failed = cluster::start_record(argc > 1 ? argv[1] : "", false, {}, 0, 0, 0);
    return report(cluster::agree_on_start(*session, failed, message, {}).message);
  };
  try {
    CLI::App app{"sadfor: clockwork timer of a spin-stabilised fuze safety-and-arming device"};
    app.require_subcommand(1);
    app.set_version_flag("--version", version_text(), "Print the version, git revision and library versions");
    std::vector<Command> commands;
    commands.push_back(add_simulate_command(app));
    commands.push_back(add_bench_command(app));
    commands.push_back(add_reproduce_command(app));
    commands.push_back(add_calibrate_command(app));
    commands.push_back(add_study_command(app, *session));
    commands.push_back(add_optimize_command(app, *session));
    commands.push_back(add_uq_command(app, *session));

    // CLI11 reports an unknown first word only as "a subcommand is required"; name it instead.
    const auto names_command = [&argv](const Command& c) { return c.sub->check_name(argv[1]); };
    if (argc > 1 && argv[1][0] != '-' && std::none_of(commands.begin(), commands.end(), names_command)) {
      std::string known;
      for (const Command& c : commands) known += (known.empty() ? "" : ", ") + c.sub->get_name();
      return report_before_start("subcommand: value " + value_text(argv[1]) + ": unknown (expected one of " + known + ")");
    }
    try {
      app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      if (e.get_exit_code() == 0) {  // --help or --version: the answer on stdout, success
        const int rc = app.exit(e);
        if (!session->distributed()) return rc;
        // Under MPI it agrees with ranks that ask the same, and stops the ranks of another command.
        const std::string asked = e.get_name() == "CallForVersion" ? "--version" : "--help";
        const cluster::StartAgreement a = cluster::agree_on_start(*session, cluster::start_record(asked, true, {}, 0, 0, 0), "", {});
        return a.agreed ? rc : report(a.message);
      }
      return report_before_start(std::string("sadfor: ") + e.what());
    }
    for (const Command& c : commands) {
      if (!c.sub->parsed()) continue;
      // study, optimize and uq share their work over MPI ranks; any other command on several ranks
      // would run R times over one output.
      const std::string name = c.sub->get_name();
      if (session->distributed() && name != "study" && name != "optimize" && name != "uq")
        return report_before_start(name + ": runs in one process; under MPI (" + session->describe() +
                      ") only study, optimize and uq are distributed: start it without mpirun");
      return c.run();
    }
    return report_before_start("sadfor: no subcommand given");
  } catch (const InputError& e) {
    return report(e.what());
  } catch (const OutputWriteError& e) {
    return session->root() ? fail(e.what(), kExitWriteFailed) : kExitWriteFailed;
  } catch (const std::exception& e) {
    return report(std::string("sadfor: error: ") + e.what());
  } catch (...) {
    return report("sadfor: error: unknown exception");
  }
}
