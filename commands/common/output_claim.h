// The claim of an output directory by a logged command (study, optimize, uq): one directory holds
// one run's outputs, and a rerun never silently discards an earlier run's evaluations.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "cluster/session.h"
#include "io/safe_output.h"

namespace sadfor::app {

/// What a run writes into its output directory: the kind of run ("study", "optimization",
/// "Pareto study", "uq study"), its name and every file it may write there.
struct OutputClaim {
  std::string kind, name;
  std::vector<std::string> files;
};

/// The run whose outputs dir holds, read from the first marker file present (study.resolved.json,
/// best.json, pareto.json, summary.json): its name ("" when there is none, "(unreadable FILE)" when
/// the marker cannot be read) and, in kind, the kind of run the marker belongs to.
std::string previous_owner(const std::string& dir, std::string& kind);

/// Checks, before a run starts, that out_dir holds no outputs of another run (previous_owner) and
/// that each of the claim's files can be written there (check_output_target). Throws InputError
/// naming --out.
void claim_output_directory(const std::string& out_dir, const OutputClaim& claim);

/// Both --resume and --restart: bad usage, refused (InputError naming --restart).
void refuse_resume_with_restart(bool resume, bool restart);

/// Throws InputError naming --out when DIR/evaluations.log holds records and neither resume nor
/// restart is set, so that a rerun never silently discards an earlier run; with restart the log is
/// removed.
void refuse_to_truncate_log(const std::string& out_dir, bool resume, bool restart);

/// The writing process (rank 0 under MPI, or the one process; session may be null) locks out_dir
/// into lock, claims it (claim_output_directory) and then runs refuse_to_truncate_log. Every rank
/// gets the writer's verdict, so a refused --out stops every rank with the same single InputError.
void claim_on_writer(const cluster::Session* session, const std::string& out_dir, bool resume, bool restart,
                     std::optional<OutputDirectoryLock>& lock, const OutputClaim& claim);

}  // namespace sadfor::app
