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
/// "Pareto study", "uq study"), its name, every file it may write there and the input file it reads
/// (none of its outputs may be that file).
struct OutputClaim {
  std::string kind, name;
  std::vector<std::string> files;
  std::string input;
};

/// The owner file: written when a run claims its directory, before its first log record, so that
/// even an interrupted run's directory names its owner.
inline constexpr const char* kOwnerFile = "owner.json";
/// The manifest: written last, when every output of the run is written; names each output (its
/// path relative to the directory), its size and its FNV-1a 64 checksum. A set without it is not
/// whole.
inline constexpr const char* kManifestFile = "manifest.json";

/// The run whose outputs dir holds, read from the owner file or else the first marker file present
/// (study.resolved.json, best.json, pareto.json, summary.json): its name ("" when there is none,
/// "(unreadable FILE)" when the file cannot be read) and, in kind, the kind of run it belongs to.
std::string previous_owner(const std::string& dir, std::string& kind);

/// Checks, before a run starts, that out_dir holds no outputs of another run (previous_owner), that
/// each of the claim's files can be written there (check_output_target) and that none of them, nor
/// any file in a subdirectory of out_dir, is the claim's input file (is_same_file). Throws
/// InputError naming --out.
void claim_output_directory(const std::string& out_dir, const OutputClaim& claim);

/// Writes the manifest of out_dir (kManifestFile) from the files committed under it by this process
/// (committed_outputs), the log, owner file and manifest excepted. Throws OutputError.
void write_output_manifest(const std::string& out_dir, const OutputClaim& claim);

/// After an interrupted run (exit status 130): removes from out_dir every file this process
/// committed there (committed_outputs) and every file of the claim, the logs (evaluations.log, also
/// in a subdirectory) and the owner file excepted. What --resume needs stays, and no part of a new
/// set is left beside an old one. Throws OutputError.
void remove_interrupted_outputs(const std::string& out_dir, const OutputClaim& claim);

/// Both --resume and --restart: bad usage, refused (InputError naming --restart).
void refuse_resume_with_restart(bool resume, bool restart);

/// Throws InputError naming --out when DIR/evaluations.log holds records and neither resume nor
/// restart is set, so that a rerun never silently discards an earlier run; with restart the log is
/// removed.
void refuse_to_truncate_log(const std::string& out_dir, bool resume, bool restart);

/// The writing process (rank 0 under MPI, or the one process; session may be null) locks out_dir
/// into lock, claims it (claim_output_directory) and then runs refuse_to_truncate_log; it then
/// removes the manifest (the set is not whole until the run writes it again), with restart also
/// every member of the old set (the old manifest's files and the claim's), and writes the owner
/// file. Every rank gets the writer's verdict, so a refused --out stops every rank with the same
/// single InputError.
void claim_on_writer(const cluster::Session* session, const std::string& out_dir, bool resume, bool restart,
                     std::optional<OutputDirectoryLock>& lock, const OutputClaim& claim);

}  // namespace sadfor::app
