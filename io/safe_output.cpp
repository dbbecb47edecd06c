#include "io/safe_output.h"

#include <array>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>

#include <dirent.h>
#include <pthread.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

namespace sadfor::app {

namespace {

std::string errno_text(int err) { return std::strerror(err); }

std::string directory_of(const std::string& path) {
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  return parent.empty() ? std::string(".") : parent.string();
}

/// What a non-regular file is, for messages.
const char* kind_of(mode_t m) {
  if (S_ISLNK(m)) return "a symbolic link";
  if (S_ISDIR(m)) return "a directory";
  if (S_ISCHR(m)) return "a character device";
  if (S_ISBLK(m)) return "a block device";
  if (S_ISFIFO(m)) return "a FIFO";
  if (S_ISSOCK(m)) return "a socket";
  return "not a regular file";
}

/// Throws unless path is absent or a regular file (never following a link).
void require_absent_or_regular(const std::string& path) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) {
    if (errno == ENOENT) return;
    throw OutputError("cannot inspect " + path + " (" + errno_text(errno) + ")");
  }
  if (!S_ISREG(st.st_mode))
    throw OutputError(path + " is " + kind_of(st.st_mode) + "; sadfor replaces only regular files");
}

// ---- the registry of live temporaries --------------------------------------------------------
// A signal handler may run at any point, so it can neither allocate nor take a lock: the paths live
// in fixed buffers, and a slot's state says whether its path may be removed. Writers claim a free
// slot (0 -> 1), fill the path, then publish it (1 -> 2); the handler touches only slots in state 2.

constexpr int kSlots = 32;
constexpr std::size_t kPathMax = 4096;
enum SlotState : int { kFree = 0, kFilling = 1, kLive = 2 };
struct Slot {
  std::atomic<int> state{kFree};
  bool directory = false;
  char path[kPathMax];
};
std::array<Slot, kSlots> g_slots;
static_assert(std::atomic<int>::is_always_lock_free, "read from a signal handler");

/// Registers a path; -1 when it is too long or every slot is taken (the file then simply is not
/// removed by a signal; the normal paths still remove it).
int register_temporary(const std::string& path, bool directory) {
  if (path.size() + 1 > kPathMax) return -1;
  for (int i = 0; i < kSlots; ++i) {
    int expected = kFree;
    if (g_slots[i].state.compare_exchange_strong(expected, kFilling)) {
      std::memcpy(g_slots[i].path, path.c_str(), path.size() + 1);
      g_slots[i].directory = directory;
      g_slots[i].state.store(kLive);
      return i;
    }
  }
  return -1;
}

void unregister_temporary(int slot) {
  if (slot >= 0) g_slots[slot].state.store(kFree);
}

/// Random suffix characters for temporary names; O_EXCL makes a collision an error, not a risk.
std::string random_suffix() {
  static constexpr char kChars[] = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";
  thread_local std::mt19937_64 gen{std::random_device{}() ^ (static_cast<std::uint64_t>(::getpid()) << 32)};
  std::string s(6, 'x');
  for (char& c : s) c = kChars[gen() % (sizeof kChars - 1)];
  return s;
}

/// Holds back the signals the cleanup handles on this thread while a temporary is created and
/// registered.
class SignalBlock {
 public:
  SignalBlock() {
    sigset_t set;
    sigemptyset(&set);
    for (int sig : {SIGTERM, SIGHUP, SIGQUIT, SIGINT}) sigaddset(&set, sig);
    ::pthread_sigmask(SIG_BLOCK, &set, &old_);
  }
  ~SignalBlock() { ::pthread_sigmask(SIG_SETMASK, &old_, nullptr); }
  SignalBlock(const SignalBlock&) = delete;
  SignalBlock& operator=(const SignalBlock&) = delete;

 private:
  sigset_t old_;
};

void remove_tree(const std::string& dir) {
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
}

}  // namespace

extern "C" void sadfor_remove_temporaries_and_reraise(int sig) {
  const int saved = errno;
  // Files first, then the staging directories they may live in.
  for (int pass = 0; pass < 2; ++pass) {
    for (Slot& s : g_slots) {
      if (s.state.load() != kLive || s.directory != (pass == 1)) continue;
      if (pass == 0) {
        ::unlink(s.path);
      } else {
        // A staging directory holds at most the few files gnuplot writes; remove them by name.
        if (DIR* d = ::opendir(s.path)) {
          const int dfd = ::dirfd(d);
          while (const dirent* e = ::readdir(d))
            if (std::strcmp(e->d_name, ".") != 0 && std::strcmp(e->d_name, "..") != 0) ::unlinkat(dfd, e->d_name, 0);
          ::closedir(d);
        }
        ::rmdir(s.path);
      }
    }
  }
  errno = saved;
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

int live_temporaries() {
  int n = 0;
  for (const Slot& s : g_slots) n += s.state.load() == kLive;
  return n;
}

void install_temporary_cleanup() {
  struct sigaction sa {};
  sa.sa_handler = sadfor_remove_temporaries_and_reraise;
  sigemptyset(&sa.sa_mask);
  for (int sig : {SIGTERM, SIGHUP, SIGQUIT, SIGINT}) {
    struct sigaction old {};
    ::sigaction(sig, nullptr, &old);
    if (old.sa_handler == SIG_DFL) ::sigaction(sig, &sa, nullptr);
  }
}

void check_output_target(const std::string& path) {
  const std::string dir = directory_of(path);
  struct stat st {};
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) throw OutputError("directory " + dir + " does not exist");
  require_absent_or_regular(path);
  if (::access(dir.c_str(), W_OK | X_OK) != 0)
    throw OutputError("cannot create a file in " + dir + " (" + errno_text(errno) + ")");
}

void make_output_subdirectory(const std::string& dir) {
  struct stat st {};
  if (::lstat(dir.c_str(), &st) == 0) {
    if (S_ISLNK(st.st_mode) || !S_ISDIR(st.st_mode))
      throw OutputError(dir + " exists and is not a directory (a link or a file): remove it");
    return;
  }
  if (::mkdir(dir.c_str(), 0777) != 0) throw OutputError("cannot create the directory " + dir + " (" + errno_text(errno) + ")");
}

StagedFile::StagedFile(const std::string& path) : path_(path) {
  require_absent_or_regular(path);
  for (int attempt = 0; attempt < 100 && fd_ < 0; ++attempt) {
    temp_ = path + ".tmp" + random_suffix();
    int err = 0;
    {
      // Signals wait until the new file is registered, so none can leave it behind unnamed.
      const SignalBlock block;
      fd_ = ::open(temp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
      if (fd_ >= 0) slot_ = register_temporary(temp_, false);
      else err = errno;
    }
    if (fd_ < 0 && err != EEXIST) {
      temp_.clear();
      throw OutputError("cannot create a file in " + directory_of(path) + " (" + errno_text(err) + ")");
    }
  }
  if (fd_ < 0) {
    temp_.clear();
    throw OutputError("cannot create a temporary file next to " + path);
  }
  // The umask applies as for any file the user creates; results are meant to be shared.
  ::fchmod(fd_, 0644);
}

StagedFile::~StagedFile() { discard(); }

void StagedFile::write(std::string_view bytes) {
  const char* data = bytes.data();
  std::size_t left = bytes.size();
  while (left > 0) {
    const ssize_t n = ::write(fd_, data, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : EIO;
      discard();
      throw OutputError("cannot write " + path_ + " (" + errno_text(err) + ")");
    }
    data += n;
    left -= static_cast<std::size_t>(n);
  }
}

void StagedFile::commit() {
  if (fd_ >= 0) {
    const int rc = ::close(fd_);
    fd_ = -1;
    if (rc != 0) {
      const int err = errno;
      discard();
      throw OutputError("cannot write " + path_ + " (" + errno_text(err) + ")");
    }
  }
  try {
    require_absent_or_regular(path_);
  } catch (const OutputError&) {
    discard();
    throw;
  }
  if (::rename(temp_.c_str(), path_.c_str()) != 0) {
    const int err = errno;
    discard();
    throw OutputError("cannot write " + path_ + " (" + errno_text(err) + ")");
  }
  unregister_temporary(slot_);
  slot_ = -1;
  temp_.clear();
}

void StagedFile::discard() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  if (!temp_.empty()) ::unlink(temp_.c_str());
  temp_.clear();
  unregister_temporary(slot_);
  slot_ = -1;
}

void write_file_atomically(const std::string& path, const std::string& content) {
  StagedFile staged(path);
  staged.write(content);
  staged.commit();
}

StagingDirectory::StagingDirectory(const std::string& parent) {
  std::string name = (std::filesystem::path(parent) / ".sadfor-tmpXXXXXX").string();
  const SignalBlock block;
  if (::mkdtemp(name.data()) == nullptr)
    throw OutputError("cannot create a file in " + parent + " (" + errno_text(errno) + ")");
  dir_ = name;
  slot_ = register_temporary(dir_, true);
}

StagingDirectory::~StagingDirectory() {
  remove_tree(dir_);
  unregister_temporary(slot_);
}

void StagingDirectory::publish(const std::string& name, const std::string& target) {
  require_absent_or_regular(target);
  const std::string from = (std::filesystem::path(dir_) / name).string();
  if (::rename(from.c_str(), target.c_str()) != 0)
    throw OutputError("cannot write " + target + " (" + errno_text(errno) + ")");
}

OutputDirectoryLock::OutputDirectoryLock(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw OutputError("cannot create the directory: " + ec.message());
  fd_ = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd_ < 0) throw OutputError("cannot open the directory (" + errno_text(errno) + ")");
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    if (err == EWOULDBLOCK)
      throw OutputError("is in use by another sadfor run (it holds the directory's lock); wait for it or use another --out");
    throw OutputError("cannot lock the directory (" + errno_text(err) + ")");
  }
}

OutputDirectoryLock::~OutputDirectoryLock() {
  if (fd_ >= 0) ::close(fd_);
}

}  // namespace sadfor::app
