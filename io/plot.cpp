#include "io/plot.h"

#include <atomic>
#include <cerrno>
#include <csignal>
#include <ctime>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include <fcntl.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "io/safe_output.h"
#include "io/text_format.h"

extern char** environ;

namespace sadfor::app {

namespace {

/// The descriptor number gnuplot sees its staging directory under (/proc/self/fd/3): the directory
/// is reached by descriptor, never by a path that could be swapped meanwhile.
constexpr int kStagingFd = 3;

/// The descriptor number gnuplot sees the plot's output directory under, for the data files.
constexpr int kDataFd = 4;

/// body with every quoted path in parent ("PARENT/NAME", as gp_quote(path_in(parent, NAME)) writes
/// the data files) read through descriptor kDataFd instead: gnuplot then reads the data files of
/// the directory opened at start, however that directory's path is swapped meanwhile.
std::string data_through_descriptor(const std::string& body, const std::string& parent) {
  if (parent.empty()) return body;  // relative to the working directory, which cannot be swapped
  std::string prefix = gp_quote(path_in(parent, ""));
  prefix.pop_back();  // the closing quote
  const std::string by_fd = "\"/proc/self/fd/" + std::to_string(kDataFd) + "/";
  std::string out;
  std::size_t at = 0;
  for (std::size_t hit; (hit = body.find(prefix, at)) != std::string::npos; at = hit + prefix.size())
    out += body.substr(at, hit - at) + by_fd;
  return out + body.substr(at);
}

/// Waits for the child pid; with interrupt, polls it every 10 ms and, once the flag is set, kills
/// the child (SIGKILL: it draws into the staging directory only, which is then removed), reaps it
/// and throws OutputInterrupted. Returns waitpid's status, or -1 when waitpid fails.
int wait_child(pid_t pid, const std::atomic<bool>* interrupt) {
  int status = 0;
  if (interrupt == nullptr) {
    while (::waitpid(pid, &status, 0) < 0)
      if (errno != EINTR) return -1;
    return status;
  }
  for (;;) {
    const pid_t r = ::waitpid(pid, &status, WNOHANG);
    if (r == pid) return status;
    if (r < 0 && errno != EINTR) return -1;
    if (interrupt->load()) {
      ::kill(pid, SIGKILL);
      while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
      }
      throw OutputInterrupted();
    }
    const timespec pause{0, 10'000'000};
    ::nanosleep(&pause, nullptr);
  }
}

/// Runs gnuplot on staging/script with stderr to staging/err_name, the output directory data_fd as
/// kDataFd; its exit status, or -1 when it could not be started or did not exit normally. Throws
/// OutputInterrupted (gnuplot killed) once interrupt is set.
int run_gnuplot(const StagingDirectory& staging, int data_fd, const std::string& script, const std::string& err_name,
                const std::atomic<bool>* interrupt) {
  const std::string dir = "/proc/self/fd/" + std::to_string(kStagingFd) + "/";
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, staging.fd(), kStagingFd);
  if (data_fd >= 0) posix_spawn_file_actions_adddup2(&actions, data_fd, kDataFd);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, (dir + err_name).c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_NOFOLLOW, 0600);
  std::string arg0 = "gnuplot", arg1 = dir + script;
  char* argv[] = {arg0.data(), arg1.data(), nullptr};
  pid_t pid = -1;
  const int rc = ::posix_spawnp(&pid, "gnuplot", &actions, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) return -1;
  const int status = wait_child(pid, interrupt);
  return status >= 0 && WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/// The bytes of staging/name, "" when it is absent.
std::string staged_bytes(const StagingDirectory& staging, const std::string& name) {
  try {
    return read_output_file(staging.path() + "/" + name);
  } catch (const OutputError&) {
    return "";
  }
}

/// The first line of gnuplot's stderr, for the one-line message.
std::string first_line(const std::string& text) {
  const std::size_t start = text.find_first_not_of(" \t\r\n");
  if (start == std::string::npos) return "";
  return text.substr(start, text.find('\n', start) - start);
}

}  // namespace

// Searched in-process, as posix_spawnp will search it: a probe through std::system ignored SIGINT
// while its shell ran, so a Ctrl-C at that moment killed only the shell and the probe answered "no
// gnuplot" (the plots skipped, exit 0).
bool have_gnuplot() {
  const char* env = std::getenv("PATH");
  std::string path;
  if (env != nullptr) {
    path = env;
  } else {
    path.resize(::confstr(_CS_PATH, nullptr, 0));
    ::confstr(_CS_PATH, path.data(), path.size());
    path.resize(std::strlen(path.c_str()));
  }
  std::size_t start = 0;
  for (;;) {
    const std::size_t end = path.find(':', start);
    const std::string dir = path.substr(start, end == std::string::npos ? std::string::npos : end - start);
    const std::string file = (dir.empty() ? std::string(".") : dir) + "/gnuplot";
    struct stat st {};
    if (::stat(file.c_str(), &st) == 0 && S_ISREG(st.st_mode) && ::access(file.c_str(), X_OK) == 0) return true;
    if (end == std::string::npos) return false;
    start = end + 1;
  }
}

std::string missing_gnuplot_notice() {
  return have_gnuplot() ? "" : "sadfor: gnuplot not found; the plots were skipped (the tables, CSV and JSON files are written)\n";
}

std::string gp_quote(const std::string& s) {
  std::string out = "\"";
  for (char ch : s) {
    if (ch == '"' || ch == '\\') out += '\\';
    out += ch;
  }
  return out + "\"";
}

bool image_complete(const std::string& kind, const std::string& bytes) {
  if (kind == "png") {
    // The last chunk of a PNG: length 0, type IEND, its CRC (PNG specification, 11.2.5).
    static const std::string iend("\x00\x00\x00\x00IEND\xae\x42\x60\x82", 12);
    return bytes.size() > 8 + iend.size() && bytes.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0 &&
           bytes.compare(bytes.size() - iend.size(), iend.size(), iend) == 0;
  }
  const std::size_t end = bytes.find_last_not_of(" \t\r\n");
  return end != std::string::npos && end + 1 >= 6 && bytes.compare(end + 1 - 6, 6, "</svg>") == 0;
}

void render_plot(const std::string& base, const std::string& body, std::vector<std::string>& written) {
  const std::filesystem::path parent = std::filesystem::path(base).parent_path();
  const std::string stem = std::filesystem::path(base).filename().string();
  for (const std::string kind : {"png", "svg"}) {
    // gnuplot opens its output by name and would follow a link planted there, so it writes only
    // inside a fresh private directory, reached by descriptor; the finished image is checked and
    // then moved onto the target.
    StagingDirectory staging(parent.empty() ? "." : parent.string());
    const OutputPlace data(base + "." + kind);
    const std::string img = base + "." + kind, name = stem + "." + kind;
    const std::string terminal =
        kind == "png" ? "set terminal pngcairo size 1000,700 font ',11'\n" : "set terminal svg size 1000,700 dynamic font 'sans,11'\n";
    const std::string out = "/proc/self/fd/" + std::to_string(kStagingFd) + "/" + name;
    write_file_atomically(staging.path() + "/plot.gp", terminal + "set output " + gp_quote(out) + "\n" +
                                                        data_through_descriptor(body, parent.string()) + "\nset output\n");
    // Above the numbers gnuplot gets its descriptors under, so that handing them over never meets itself.
    const int data_fd = ::fcntl(data.dir_fd(), F_DUPFD_CLOEXEC, 10);
    int rc = -1;
    try {
      rc = run_gnuplot(staging, data_fd, "plot.gp", "plot.err", output_interrupt(img));
    } catch (const OutputInterrupted&) {
      if (data_fd >= 0) ::close(data_fd);
      throw;
    }
    if (data_fd >= 0) ::close(data_fd);
    // A Ctrl-C at the terminal reaches gnuplot too, which then dies of it: an interrupt, not a failure.
    check_output_interrupt(img);
    const std::string bytes = staged_bytes(staging, name);
    std::string why;
    if (rc != 0) why = rc < 0 ? "could not run" : "exit status " + std::to_string(rc);
    else if (bytes.empty()) why = "no image";
    else if (!image_complete(kind, bytes)) why = "an incomplete image (" + std::to_string(bytes.size()) + " bytes)";
    if (!why.empty()) {
      const std::string detail = first_line(staged_bytes(staging, "plot.err"));
      throw OutputWriteError("gnuplot failed on " + img + " (" + why + (detail.empty() ? "" : ": " + detail) +
                             "); the files before it are written, this image, the ones after it and manifest.json are not");
    }
    staging.publish(name, img);
    written.push_back(img);
  }
}

}  // namespace sadfor::app
