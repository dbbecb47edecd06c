// The one layer through which sadfor writes files. sadfor runs as root on users' machines and in CI,
// so an output path must never be a way to write somewhere else: every file is staged in a
// temporary created with O_CREAT | O_EXCL | O_NOFOLLOW in the target's own directory and renamed
// onto the target, targets that are not regular files (links, directories, devices, FIFOs,
// sockets) are refused, temporaries are removed when a fatal signal arrives, and an output
// directory is held under an advisory lock for the whole run.
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>

namespace sadfor::app {

/// A file could not be written. what() is one line naming the file and the reason.
class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Throws OutputError unless a file can be written at path: its directory exists and is writable,
/// and path is absent or a regular file (lstat: a symbolic link is refused, not followed). Lets a
/// run fail before the simulation rather than after it.
void check_output_target(const std::string& path);

/// Makes dir (an output directory's subdirectory, such as optimize's tolerance_check/) or accepts
/// it when it is a directory already; a symbolic link or any other file there is refused, so that
/// no output is written through a link. Throws OutputError.
void make_output_subdirectory(const std::string& dir);

/// A complete temporary copy of one destination file, removed unless committed. The temporary is
/// registered with the signal cleanup (install_temporary_cleanup) while it exists.
class StagedFile {
 public:
  /// Creates the temporary PATH.tmpXXXXXX next to path. Throws OutputError.
  explicit StagedFile(const std::string& path);
  StagedFile(const StagedFile&) = delete;
  StagedFile& operator=(const StagedFile&) = delete;
  ~StagedFile();

  /// Appends bytes to the temporary. Throws OutputError.
  void write(std::string_view bytes);
  /// Closes the temporary and renames it onto the target, after checking again that the target is
  /// absent or a regular file. Throws OutputError (the temporary is then removed).
  void commit();
  const std::string& temporary() const { return temp_; }

 private:
  void discard();
  std::string path_, temp_;
  int fd_ = -1;
  int slot_ = -1;
};

/// Writes content to a StagedFile and commits it, so readers see either the old file or the
/// complete new one. Throws OutputError; leaves no temporary behind.
void write_file_atomically(const std::string& path, const std::string& content);

/// A private directory PARENT/.sadfor-tmpXXXXXX for files a helper program writes (gnuplot), removed
/// with its content on destruction and on a fatal signal. Throws OutputError.
class StagingDirectory {
 public:
  explicit StagingDirectory(const std::string& parent);
  StagingDirectory(const StagingDirectory&) = delete;
  StagingDirectory& operator=(const StagingDirectory&) = delete;
  ~StagingDirectory();
  const std::string& path() const { return dir_; }
  /// Moves DIR/name onto target (absent or a regular file, else OutputError).
  void publish(const std::string& name, const std::string& target);

 private:
  std::string dir_;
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
/// destruction, so that two runs cannot interleave their files in one directory. Throws
/// OutputError when the directory cannot be created or another process holds the lock.
class OutputDirectoryLock {
 public:
  explicit OutputDirectoryLock(const std::string& dir);
  OutputDirectoryLock(const OutputDirectoryLock&) = delete;
  OutputDirectoryLock& operator=(const OutputDirectoryLock&) = delete;
  ~OutputDirectoryLock();

 private:
  int fd_ = -1;
};

}  // namespace sadfor::app
