// The one layer through which sadfor writes files. sadfor runs as root on users' machines and in CI,
// so an output path must never be a way to write somewhere else: an output directory is opened once
// at start (OutputDirectoryLock, OutputDirectory) and every file under it is created, renamed and
// removed relative to that descriptor (openat, renameat, unlinkat), so a later swap of the path for
// a link redirects nothing; every file is staged in a temporary created with O_CREAT | O_EXCL |
// O_NOFOLLOW in the target's own directory and renamed onto the target, targets that are not
// regular files (links, directories, devices, FIFOs, sockets) are refused, temporaries are removed
// when a fatal signal arrives (and, when their writer is gone, by the next run), and an output
// directory is held under an advisory lock for the whole run.
#pragma once

#include <atomic>
#include <exception>
#include <functional>
#include <stdexcept>
#include <sstream>
#include <string>
#include <optional>
#include <string_view>
#include <vector>

namespace sadfor::app {

/// A file could not be written. what() is one line naming the file and the reason.
class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// An output could not be written although it was allowed: a write, close or rename failed (EFBIG
/// under a file-size limit, ENOSPC, EIO, EDQUOT) or gnuplot failed or left an incomplete image. The
/// command line's exit status 4, not 2: the input was fine.
class OutputWriteError : public OutputError {
 public:
  using OutputError::OutputError;
};

/// An output was to be written under a bound directory after the interrupt flag attached to it
/// (bind_output_interrupt) was set: the write stopped and its temporary is gone. Not an
/// OutputError, since nothing failed: the command ends interrupted (exit status 130).
class OutputInterrupted : public std::exception {
 public:
  const char* what() const noexcept override { return "interrupted while the outputs were written"; }
};

/// Where an output is created: a descriptor of its directory and its name there. Under a bound
/// directory (OutputDirectory) the directory is reached from the bound descriptor, each
/// subdirectory opened with O_NOFOLLOW; elsewhere it is opened by its path. Throws OutputError when
/// the directory cannot be opened.
class OutputPlace {
 public:
  explicit OutputPlace(const std::string& path);
  OutputPlace(const OutputPlace&) = delete;
  OutputPlace& operator=(const OutputPlace&) = delete;
  ~OutputPlace();
  int dir_fd() const { return fd_; }
  const std::string& name() const { return name_; }
  const std::string& path() const { return path_; }

 private:
  std::string path_, name_;
  int fd_ = -1;
};

/// An output directory opened once (O_DIRECTORY; with no_follow also O_NOFOLLOW, so a symbolic
/// link is refused) and bound: until destruction every path under dir, as the same string names
/// it, resolves from this descriptor (OutputPlace). Records the files committed under it for the
/// manifest (committed_outputs). Throws OutputError.
class OutputDirectory {
 public:
  OutputDirectory(const std::string& dir, bool no_follow);
  OutputDirectory(const OutputDirectory&) = delete;
  OutputDirectory& operator=(const OutputDirectory&) = delete;
  ~OutputDirectory();
  int fd() const { return fd_; }
  const std::string& path() const { return dir_; }

 private:
  std::string dir_;
  int fd_ = -1;
};

/// Attaches flag (the SIGINT flag, cli/interrupt.h) to the bound directory dir until it is unbound:
/// from then on a StagedFile write or commit, a StagingDirectory publish and a gnuplot run
/// (plot.h) under dir throw OutputInterrupted once the flag is set, a gnuplot run killed first.
/// No effect when dir is not bound or flag is nullptr.
void bind_output_interrupt(const std::string& dir, const std::atomic<bool>* flag);

/// The flag attached to the bound directory that holds path (the deepest one), nullptr when none.
const std::atomic<bool>* output_interrupt(const std::string& path);

/// Throws OutputInterrupted when the flag of output_interrupt(path) is set.
void check_output_interrupt(const std::string& path);

/// The files committed (StagedFile::commit, StagingDirectory::publish) under the bound directory
/// dir since it was bound, as paths relative to it, each once, in the order first written.
std::vector<std::string> committed_outputs(const std::string& dir);

/// The content of an output file, read without following a link in its last component.
/// Throws OutputError.
std::string read_output_file(const std::string& path);
/// The same in pieces of up to 64 KiB passed to chunk, never held whole (the checksum of a
/// 2e6-row samples.csv). Throws OutputError, or what chunk throws.
void read_output_file_chunks(const std::string& path, const std::function<void(std::string_view)>& chunk);

/// True when output names the existing file input: the same device and inode (the same path, a hard
/// link, or a link to it). An output may never overwrite the input of its own run.
bool is_same_file(const std::string& input, const std::string& output);

/// Removes the file path (absent is fine; a directory or link is left alone). Throws OutputError on
/// another failure.
void remove_output_file(const std::string& path);

/// Removes the temporaries in dir whose writer is gone: files .sadfor-tmp.NAME.XXXXXX and staging
/// directories .sadfor-tmpXXXXXX that no process holds locked (every live temporary is locked by
/// its writer); a user's file of another name, such as notes.tmpAB12cd, is never touched. Only those of the listed names when names is not empty; with names empty, also in
/// dir's subdirectories one level down.
void remove_stale_temporaries(const std::string& dir, const std::vector<std::string>& names = {});

/// Throws OutputError unless a file can be written at path: its directory exists and is writable,
/// and path is absent or a regular file (lstat: a symbolic link is refused, not followed). Lets a
/// run fail before the simulation rather than after it.
void check_output_target(const std::string& path);

/// Makes dir (an output directory's subdirectory, such as optimize's tolerance_check/) or accepts
/// it when it is a directory already; a symbolic link or any other file there is refused, so that
/// no output is written through a link. Created relative to the bound directory. Throws OutputError.
void make_output_subdirectory(const std::string& dir);

/// Makes dir and its missing parents: under a bound directory from its descriptor, each level made
/// or accepted as make_output_subdirectory does (no link followed); elsewhere by path. Throws
/// OutputError.
void make_output_directories(const std::string& dir);

/// Where a log file is opened: on the writer its directory's descriptor and its name (OutputPlace);
/// on another rank, or when the directory cannot be opened, AT_FDCWD and the path itself, so that
/// the log's own open, which every rank takes part in, reports the failure.
class LogLocation {
 public:
  LogLocation(const std::string& path, bool writer);
  int dir_fd() const;
  const std::string& name() const { return at_ ? at_->name() : path_; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::optional<OutputPlace> at_;
};

/// A complete temporary copy of one destination file, removed unless committed. The temporary is
/// registered with the signal cleanup (install_temporary_cleanup) and locked (flock) while it
/// exists. A failed write, close or rename throws OutputWriteError; a write or commit after the
/// directory's interrupt flag was set throws OutputInterrupted (bind_output_interrupt).
class StagedFile {
 public:
  /// Creates the temporary .sadfor-tmp.NAME.XXXXXX next to path (NAME its file name). Throws OutputError.
  explicit StagedFile(const std::string& path);
  StagedFile(const StagedFile&) = delete;
  StagedFile& operator=(const StagedFile&) = delete;
  ~StagedFile();

  /// Appends bytes to the temporary. Throws OutputError.
  void write(std::string_view bytes);
  /// Closes the temporary and renames it onto the target, after checking again that the target is
  /// absent or a regular file. Throws OutputError (the temporary is then removed).
  void commit();
  /// The temporary's path (beside the target).
  const std::string& temporary() const { return temp_path_; }

 private:
  void discard();
  void stop_if_interrupted();
  std::string path_, name_, temp_, temp_path_;
  int dir_fd_ = -1;
  int fd_ = -1;
  int slot_ = -1;
  const std::atomic<bool>* interrupt_ = nullptr;
};

/// Writes content to a StagedFile and commits it, so readers see either the old file or the
/// complete new one. Throws OutputError; leaves no temporary behind.
void write_file_atomically(const std::string& path, const std::string& content);

/// A StagedFile written through a buffer of about a mebibyte, so that a large output (the
/// samples.csv of a 2e6-evaluation uq) is never held whole in memory. Write lines to out(), call
/// line_done() after each, and commit() at the end; destroyed uncommitted, nothing is left.
class StreamedFile {
 public:
  explicit StreamedFile(const std::string& path) : staged_(path) {}
  std::ostringstream& out() { return buffer_; }
  /// Writes the buffer to the temporary once it holds a mebibyte or more. Throws OutputError.
  void line_done();
  /// Writes the rest and commits (StagedFile::commit). Throws OutputError.
  void commit();

 private:
  void flush();
  StagedFile staged_;
  std::ostringstream buffer_;
};

/// A private directory PARENT/.sadfor-tmpXXXXXX for files a helper program writes (gnuplot), removed
/// with its content on destruction and on a fatal signal, locked (flock) while it exists. Throws
/// OutputError.
class StagingDirectory {
 public:
  explicit StagingDirectory(const std::string& parent);
  StagingDirectory(const StagingDirectory&) = delete;
  StagingDirectory& operator=(const StagingDirectory&) = delete;
  ~StagingDirectory();
  /// A path naming the directory through this process's descriptor (/proc/self/fd/N), valid
  /// however its parent's path changes.
  const std::string& path() const { return dir_; }
  /// Its descriptor.
  int fd() const { return fd_; }
  /// Moves DIR/name onto target (absent or a regular file, else OutputError; OutputInterrupted
  /// once the interrupt flag of target's bound directory is set).
  void publish(const std::string& name, const std::string& target);

 private:
  std::string dir_, name_;
  int parent_fd_ = -1;
  int fd_ = -1;
  int slot_ = -1;
};

/// Installs handlers for SIGTERM, SIGHUP, SIGQUIT and SIGINT that remove every live temporary and
/// then end the process with the same signal (idempotent). SIGINT is taken only while it has its
/// default disposition, so the study's first-Ctrl-C flag (interrupt.h) keeps working.
void install_temporary_cleanup();

/// The handler itself: removes the live temporaries, restores the default action and re-raises
/// sig. Async-signal-safe; interrupt.cpp installs it for the second Ctrl-C.
extern "C" void sadfor_remove_temporaries_and_reraise(int sig);

/// The number of temporaries currently registered for signal cleanup (for the tests).
int live_temporaries();

/// An advisory exclusive lock (flock) on an output directory, created if absent, held until
/// destruction, so that two runs cannot interleave their files in one directory. The directory is
/// opened once, refusing a symbolic link, and bound (OutputDirectory) for the whole run; the
/// temporaries of a run that is gone are then removed (remove_stale_temporaries). Throws
/// OutputError when the directory cannot be created or opened or another process holds the lock.
class OutputDirectoryLock {
 public:
  explicit OutputDirectoryLock(const std::string& dir);
  OutputDirectoryLock(const OutputDirectoryLock&) = delete;
  OutputDirectoryLock& operator=(const OutputDirectoryLock&) = delete;
  ~OutputDirectoryLock();

 private:
  std::optional<OutputDirectory> bound_;
};

}  // namespace sadfor::app
