// The exit status of each way a command can end; the one place the command line maps a
// CommandResult to the process's status.
#pragma once

#include "commands/common/logged_run.h"

namespace sadfor::app {

/// Exit status for bad input, bad usage, or any run that could not complete.
inline constexpr int kExitBadInput = 2;
/// Exit status of a run that wrote all its outputs but whose design its own verification does not
/// confirm (a reliability-based optimize reported infeasible).
inline constexpr int kExitNotVerified = 3;
/// Exit status of a run whose input was fine but an output could not be written: a write error (a
/// full disk, a file-size limit, EIO) or gnuplot failing or leaving an incomplete image. The files
/// written before it stay, the manifest is not written.
inline constexpr int kExitWriteFailed = 4;
/// Exit status of a run stopped by SIGINT or SIGTERM (128 + SIGINT, the shell's convention).
inline constexpr int kExitInterrupted = 130;

constexpr int exit_status(CommandStatus status) {
  switch (status) {
    case CommandStatus::Done: return 0;
    case CommandStatus::NotVerified: return kExitNotVerified;
    case CommandStatus::Interrupted: return kExitInterrupted;
    case CommandStatus::WriteFailed: return kExitWriteFailed;
    case CommandStatus::BadInput: return kExitBadInput;
  }
  return kExitBadInput;
}

}  // namespace sadfor::app
