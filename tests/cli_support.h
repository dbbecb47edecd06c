// Shared helpers of the end-to-end tests: a scratch directory per test case, a runner of the
// sadfor binary that captures its exit status, stdout and stderr, and one that interrupts it.
#pragma once

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fcntl.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>

namespace fs = std::filesystem;

namespace sadfor_test {

/// A private directory for one test case, removed afterwards. ctest runs each case in its own
/// process, so the pid keeps parallel cases apart.
class Scratch {
 public:
  explicit Scratch(const std::string& name)
      : dir_(fs::temp_directory_path() / ("sadfor_test_" + std::to_string(::getpid()) + "_" + name)) {
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  Scratch(const Scratch&) = delete;
  Scratch& operator=(const Scratch&) = delete;

  fs::path path(const std::string& file) const { return dir_ / file; }
  const fs::path& dir() const { return dir_; }

  /// Writes a file in the scratch directory and returns its path.
  std::string write(const std::string& file, const std::string& content) const {
    std::ofstream(path(file), std::ios::binary) << content;
    return path(file).string();
  }

 private:
  fs::path dir_;
};

std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

struct Run {
  int status = -1;  ///< exit status, -1 when the process did not exit normally (crash)
  std::string out, err;
};

/// Runs `sadfor ARGS` with stdout and stderr captured in the scratch directory. With a hang guard
/// (seconds > 0) the process is killed after that long, which shows as status -1 (not a timing
/// assertion: the guard is far above any expected run time, it only turns a hang into a failure).
Run run_sadfor(const Scratch& s, const std::string& args, int hang_guard_seconds = 0) {
  const fs::path out = s.path("stdout.txt");
  const fs::path err = s.path("stderr.txt");
  const std::string guard = hang_guard_seconds > 0 ? "timeout -s KILL " + std::to_string(hang_guard_seconds) + " " : "";
  const std::string cmd = guard + "'" + SADFOR_BINARY + "' " + args + " >'" + out.string() + "' 2>'" +
                          err.string() + "' </dev/null";
  const int raw = std::system(cmd.c_str());
  Run r;
  r.status = (raw != -1 && WIFEXITED(raw)) ? WEXITSTATUS(raw) : -1;
  if (!guard.empty() && r.status == 128 + 9) r.status = -1;  // timeout's report of the KILL
  r.out = read(out);
  r.err = read(err);
  fs::remove(out);
  fs::remove(err);
  return r;
}

/// `sadfor ARGS` started in the background (stdin /dev/null, stdout and stderr captured in the
/// scratch directory), sent SIGINT once ready() holds (polled every 10 ms, for at most a minute;
/// none: at once) and delay has passed; its exit status (-1 when it did not exit normally, or had
/// not ended guard_seconds after the signal and was killed) and output. The guard only turns a hang
/// into a failure, far above any expected reaction; it is no timing assertion.
Run run_interrupted(const Scratch& s, const std::vector<std::string>& args, std::chrono::milliseconds delay, int guard_seconds,
                    const std::function<bool()>& ready = {}) {
  const fs::path out = s.path("stdout.txt"), err = s.path("stderr.txt");
  std::vector<std::string> words = {SADFOR_BINARY};
  words.insert(words.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& w : words) argv.push_back(w.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    const int in = ::open("/dev/null", O_RDONLY);
    const int o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    const int e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    if (in < 0 || o < 0 || e < 0 || ::dup2(in, 0) < 0 || ::dup2(o, 1) < 0 || ::dup2(e, 2) < 0) ::_exit(127);
    ::execv(SADFOR_BINARY, argv.data());
    ::_exit(127);
  }
  for (int i = 0; ready && i < 6000 && !ready(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  std::this_thread::sleep_for(delay);
  ::kill(pid, SIGINT);
  int raw = 0;
  bool ended = false;
  for (int i = 0; i < guard_seconds * 100 && !ended; ++i) {
    ended = ::waitpid(pid, &raw, WNOHANG) == pid;
    if (!ended) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (!ended) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, &raw, 0);
  }
  Run r;
  r.status = ended && WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = read(out);
  r.err = read(err);
  fs::remove(out);
  fs::remove(err);
  return r;
}

/// An exclusive flock on a directory, as a running sadfor holds on its --out, from construction
/// until release() or the end of the scope.
class HeldDirectoryLock {
 public:
  explicit HeldDirectoryLock(const fs::path& dir) : fd_(::open(dir.c_str(), O_RDONLY | O_DIRECTORY)) {
    REQUIRE(fd_ >= 0);
    REQUIRE(::flock(fd_, LOCK_EX | LOCK_NB) == 0);
  }
  ~HeldDirectoryLock() { release(); }
  HeldDirectoryLock(const HeldDirectoryLock&) = delete;
  HeldDirectoryLock& operator=(const HeldDirectoryLock&) = delete;
  void release() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

 private:
  int fd_;
};

/// The contract for bad input: exit 2, nothing on stdout, one stderr line that names `what`.
void check_rejected(const Run& r, const std::string& what) {
  INFO("stderr: " << r.err);
  CHECK(r.status == 2);
  CHECK(r.out.empty());
  CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
  CHECK(r.err.size() > 1);
  CHECK(r.err.back() == '\n');
  CHECK(r.err.find(what) != std::string::npos);
}

}  // namespace sadfor_test
