#include "io/safe_output.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <mutex>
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

/// Throws unless DIRFD/name is absent or a regular file (never following a link).
void require_absent_or_regular(int dir_fd, const std::string& name, const std::string& path) {
  struct stat st {};
  if (::fstatat(dir_fd, name.c_str(), &st, AT_SYMLINK_NOFOLLOW) != 0) {
    if (errno == ENOENT) return;
    throw OutputError("cannot inspect " + path + " (" + errno_text(errno) + ")");
  }
  if (!S_ISREG(st.st_mode))
    throw OutputError(path + " is " + kind_of(st.st_mode) + "; sadfor replaces only regular files");
}

// ---- the bound output directories ------------------------------------------------------------

struct Bound {
  const OutputDirectory* owner;
  std::filesystem::path dir;  ///< lexically normal
  int fd;
  std::vector<std::string> committed;
  const std::atomic<bool>* interrupt = nullptr;  ///< bind_output_interrupt
};
std::mutex g_bound_mutex;
std::vector<Bound> g_bound;

std::filesystem::path normal(const std::string& p) {
  std::filesystem::path n = std::filesystem::path(p).lexically_normal();
  if (!n.empty() && !n.has_filename()) n = n.parent_path();  // "o/" -> "o"
  return n.empty() ? std::filesystem::path(".") : n;
}

/// The bound directory that contains dir (the deepest one) and dir's path relative to it, or
/// nullptr. Called with g_bound_mutex held.
Bound* bound_containing(const std::filesystem::path& dir, std::filesystem::path& rest) {
  Bound* best = nullptr;
  for (Bound& b : g_bound) {
    const std::filesystem::path rel = dir.lexically_relative(b.dir);
    if (rel.empty() || *rel.begin() == "..") continue;
    if (best == nullptr || b.dir.string().size() >= best->dir.string().size()) {
      best = &b;
      rest = rel;
    }
  }
  return best;
}

/// A descriptor of dir: from a bound directory through its subdirectories (none a link), or by path.
int open_directory(const std::string& dir) {
  std::filesystem::path rest;
  int fd = -1;
  {
    const std::lock_guard<std::mutex> lock(g_bound_mutex);
    if (const Bound* b = bound_containing(normal(dir), rest)) fd = ::fcntl(b->fd, F_DUPFD_CLOEXEC, 0);
  }
  if (fd < 0) {
    fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0) throw OutputError("directory " + dir + " does not exist or cannot be opened (" + errno_text(errno) + ")");
    return fd;
  }
  for (const auto& part : rest) {
    if (part == ".") continue;
    const int next = ::openat(fd, part.c_str(), O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
    const int err = errno;
    ::close(fd);
    if (next < 0)
      throw OutputError("directory " + dir + " does not exist or is not a directory of its own (" + errno_text(err) + ")");
    fd = next;
  }
  return fd;
}

/// Notes a committed file for the manifest of the bound directory it lies in.
void note_committed(const std::string& path) {
  const std::lock_guard<std::mutex> lock(g_bound_mutex);
  std::filesystem::path rest;
  if (Bound* b = bound_containing(normal(directory_of(path)), rest)) {
    const std::string rel = (rest / std::filesystem::path(path).filename()).lexically_normal().string();
    if (std::find(b->committed.begin(), b->committed.end(), rel) == b->committed.end()) b->committed.push_back(rel);
  }
}

bool is_write_failure(int err) { return err == EFBIG || err == ENOSPC || err == EIO || err == EDQUOT || err == EROFS; }

// ---- the registry of live temporaries --------------------------------------------------------
// A signal handler may run at any point, so it can neither allocate nor take a lock: the names live
// in fixed buffers beside their directory's descriptor, and a slot's state says whether its file
// may be removed. Writers claim a free slot (0 -> 1), fill it, then publish it (1 -> 2); the handler
// touches only slots in state 2.

constexpr int kSlots = 32;
constexpr std::size_t kNameMax = 256;
enum SlotState : int { kFree = 0, kFilling = 1, kLive = 2 };
struct Slot {
  std::atomic<int> state{kFree};
  bool directory = false;
  int dir_fd = -1;
  char name[kNameMax];
};
std::array<Slot, kSlots> g_slots;
static_assert(std::atomic<int>::is_always_lock_free, "read from a signal handler");

/// Registers DIRFD/name; -1 when the name is too long or every slot is taken (the file then simply
/// is not removed by a signal; the normal paths and the next run's stale cleanup still remove it).
int register_temporary(int dir_fd, const std::string& name, bool directory) {
  if (name.size() + 1 > kNameMax) return -1;
  for (int i = 0; i < kSlots; ++i) {
    int expected = kFree;
    if (g_slots[i].state.compare_exchange_strong(expected, kFilling)) {
      std::memcpy(g_slots[i].name, name.c_str(), name.size() + 1);
      g_slots[i].directory = directory;
      g_slots[i].dir_fd = dir_fd;
      g_slots[i].state.store(kLive);
      return i;
    }
  }
  return -1;
}

void unregister_temporary(int slot) {
  if (slot >= 0) g_slots[slot].state.store(kFree);
}

constexpr char kSuffixChars[] = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";
constexpr std::size_t kSuffixLength = 6;

/// Random suffix characters for temporary names; O_EXCL makes a collision an error, not a risk.
std::string random_suffix() {
  thread_local std::mt19937_64 gen{std::random_device{}() ^ (static_cast<std::uint64_t>(::getpid()) << 32)};
  std::string s(kSuffixLength, 'x');
  for (char& c : s) c = kSuffixChars[gen() % (sizeof kSuffixChars - 1)];
  return s;
}

/// The prefix of a temporary file's name, .sadfor-tmp.NAME.XXXXXX: a name no user file of the
/// ordinary kind (notes.tmpAB12cd) has, so that the sweep of stale temporaries removes only sadfor's.
constexpr std::string_view kTempFilePrefix = ".sadfor-tmp.";

/// True when name ends in prefix followed by a temporary suffix.
bool has_temporary_suffix(const std::string& name, const std::string& prefix) {
  if (name.size() < prefix.size() + kSuffixLength) return false;
  const std::size_t at = name.size() - kSuffixLength - prefix.size();
  if (name.compare(at, prefix.size(), prefix) != 0) return false;
  return std::all_of(name.end() - kSuffixLength, name.end(),
                     [](char c) { return std::strchr(kSuffixChars, c) != nullptr && c != '\0'; });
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

/// Removes the files of DIRFD/name (a staging directory holds only the few files gnuplot writes,
/// no subdirectory) and the directory. Async-signal-safe but for opendir.
void remove_flat_directory(int dir_fd, const char* name) {
  const int fd = ::openat(dir_fd, name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
  if (fd >= 0) {
    if (DIR* d = ::fdopendir(fd)) {
      while (const dirent* e = ::readdir(d))
        if (std::strcmp(e->d_name, ".") != 0 && std::strcmp(e->d_name, "..") != 0) ::unlinkat(fd, e->d_name, 0);
      ::closedir(d);
    } else {
      ::close(fd);
    }
  }
  ::unlinkat(dir_fd, name, AT_REMOVEDIR);
}

/// True when no process holds DIRFD/name locked: its writer is gone.
bool unlocked(int dir_fd, const std::string& name, bool directory) {
  const int fd = ::openat(dir_fd, name.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC | (directory ? O_DIRECTORY : 0));
  if (fd < 0) return false;
  const bool free = ::flock(fd, LOCK_EX | LOCK_NB) == 0;
  ::close(fd);
  return free;
}

void remove_stale_in(int dir_fd, const std::vector<std::string>& names, int depth) {
  const int fd = ::fcntl(dir_fd, F_DUPFD_CLOEXEC, 0);
  DIR* d = fd >= 0 ? ::fdopendir(fd) : nullptr;
  if (d == nullptr) {
    if (fd >= 0) ::close(fd);
    return;
  }
  std::vector<std::pair<std::string, unsigned char>> entries;
  while (const dirent* e = ::readdir(d)) entries.emplace_back(e->d_name, e->d_type);
  for (auto& [name, type] : entries) {
    if (name == "." || name == "..") continue;
    struct stat st {};
    if (type == DT_UNKNOWN && ::fstatat(::dirfd(d), name.c_str(), &st, AT_SYMLINK_NOFOLLOW) == 0)
      type = S_ISDIR(st.st_mode) ? DT_DIR : S_ISREG(st.st_mode) ? DT_REG : DT_UNKNOWN;
    if (type == DT_DIR && has_temporary_suffix(name, ".sadfor-tmp") && name.size() == 11 + kSuffixLength) {
      if (names.empty() && unlocked(::dirfd(d), name, true)) remove_flat_directory(::dirfd(d), name.c_str());
    } else if (type == DT_REG && name.size() > kTempFilePrefix.size() + 1 + kSuffixLength &&
               name.compare(0, kTempFilePrefix.size(), kTempFilePrefix) == 0 && has_temporary_suffix(name, ".")) {
      const std::string target = name.substr(kTempFilePrefix.size(), name.size() - kTempFilePrefix.size() - 1 - kSuffixLength);
      const bool listed = names.empty() || std::find(names.begin(), names.end(), target) != names.end();
      if (listed && unlocked(::dirfd(d), name, false)) ::unlinkat(::dirfd(d), name.c_str(), 0);
    } else if (type == DT_DIR && depth > 0 && names.empty()) {
      const int sub = ::openat(::dirfd(d), name.c_str(), O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
      if (sub >= 0) {
        remove_stale_in(sub, names, depth - 1);
        ::close(sub);
      }
    }
  }
  ::closedir(d);
}

}  // namespace

extern "C" void sadfor_remove_temporaries_and_reraise(int sig) {
  const int saved = errno;
  // Files first, then the staging directories they may live in.
  for (int pass = 0; pass < 2; ++pass) {
    for (Slot& s : g_slots) {
      if (s.state.load() != kLive || s.directory != (pass == 1)) continue;
      if (pass == 0) ::unlinkat(s.dir_fd, s.name, 0);
      else remove_flat_directory(s.dir_fd, s.name);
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

OutputPlace::OutputPlace(const std::string& path)
    : path_(path), name_(std::filesystem::path(path).filename().string()), fd_(open_directory(directory_of(path))) {
  if (name_.empty() || name_ == "." || name_ == "..") {
    ::close(fd_);
    throw OutputError(path + " names a directory, not a file");
  }
}

OutputPlace::~OutputPlace() { ::close(fd_); }

OutputDirectory::OutputDirectory(const std::string& dir, bool no_follow) : dir_(dir) {
  // Opened by its normal form: "link/" would make the kernel follow the link despite O_NOFOLLOW.
  const std::string name = normal(dir).string();
  fd_ = ::open(name.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC | (no_follow ? O_NOFOLLOW : 0));
  if (fd_ < 0) {
    const int err = errno;
    struct stat st {};
    if (no_follow && ::lstat(name.c_str(), &st) == 0 && S_ISLNK(st.st_mode))
      throw OutputError("is a symbolic link; sadfor writes only into a directory itself, never through a link");
    throw OutputError("cannot open the directory (" + errno_text(err) + ")");
  }
  const std::lock_guard<std::mutex> lock(g_bound_mutex);
  g_bound.push_back({this, normal(dir), fd_, {}, nullptr});
}

OutputDirectory::~OutputDirectory() {
  {
    const std::lock_guard<std::mutex> lock(g_bound_mutex);
    g_bound.erase(std::remove_if(g_bound.begin(), g_bound.end(), [this](const Bound& b) { return b.owner == this; }), g_bound.end());
  }
  ::close(fd_);
}

void bind_output_interrupt(const std::string& dir, const std::atomic<bool>* flag) {
  const std::lock_guard<std::mutex> lock(g_bound_mutex);
  const std::filesystem::path n = normal(dir);
  for (auto it = g_bound.rbegin(); it != g_bound.rend(); ++it)
    if (it->dir == n) {
      it->interrupt = flag;
      return;
    }
}

const std::atomic<bool>* output_interrupt(const std::string& path) {
  const std::lock_guard<std::mutex> lock(g_bound_mutex);
  std::filesystem::path rest;
  const Bound* b = bound_containing(normal(directory_of(path)), rest);
  return b != nullptr ? b->interrupt : nullptr;
}

void check_output_interrupt(const std::string& path) {
  const std::atomic<bool>* flag = output_interrupt(path);
  if (flag != nullptr && flag->load()) throw OutputInterrupted();
}

std::vector<std::string> committed_outputs(const std::string& dir) {
  const std::lock_guard<std::mutex> lock(g_bound_mutex);
  const std::filesystem::path n = normal(dir);
  for (auto it = g_bound.rbegin(); it != g_bound.rend(); ++it)
    if (it->dir == n) return it->committed;
  return {};
}

void read_output_file_chunks(const std::string& path, const std::function<void(std::string_view)>& chunk) {
  const OutputPlace at(path);
  const int fd = ::openat(at.dir_fd(), at.name().c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
  if (fd < 0) throw OutputError("cannot read " + path + " (" + errno_text(errno) + ")");
  char buf[65536];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int err = errno;
      ::close(fd);
      throw OutputError("cannot read " + path + " (" + errno_text(err) + ")");
    }
    if (n == 0) break;
    try {
      chunk(std::string_view(buf, static_cast<std::size_t>(n)));
    } catch (...) {
      ::close(fd);
      throw;
    }
  }
  ::close(fd);
}

std::string read_output_file(const std::string& path) {
  std::string text;
  read_output_file_chunks(path, [&text](std::string_view bytes) { text.append(bytes); });
  return text;
}

bool is_same_file(const std::string& input, const std::string& output) {
  struct stat in {}, out {};
  if (::stat(input.c_str(), &in) != 0) return false;
  try {
    const OutputPlace at(output);
    if (::fstatat(at.dir_fd(), at.name().c_str(), &out, 0) != 0) return false;
  } catch (const OutputError&) {
    return false;
  }
  return in.st_dev == out.st_dev && in.st_ino == out.st_ino;
}

void remove_output_file(const std::string& path) {
  const OutputPlace at(path);
  struct stat st {};
  if (::fstatat(at.dir_fd(), at.name().c_str(), &st, AT_SYMLINK_NOFOLLOW) != 0 || !S_ISREG(st.st_mode)) return;
  if (::unlinkat(at.dir_fd(), at.name().c_str(), 0) != 0 && errno != ENOENT)
    throw OutputError("cannot remove " + path + " (" + errno_text(errno) + ")");
}

void remove_stale_temporaries(const std::string& dir, const std::vector<std::string>& names) {
  int fd = -1;
  try {
    fd = open_directory(dir);
  } catch (const OutputError&) {
    return;  // no directory, no temporaries
  }
  remove_stale_in(fd, names, 1);
  ::close(fd);
}

void check_output_target(const std::string& path) {
  const OutputPlace at(path);
  require_absent_or_regular(at.dir_fd(), at.name(), path);
  if (::faccessat(at.dir_fd(), ".", W_OK | X_OK, 0) != 0)
    throw OutputError("cannot create a file in " + directory_of(path) + " (" + errno_text(errno) + ")");
}

void make_output_subdirectory(const std::string& dir) {
  const OutputPlace at(dir);
  struct stat st {};
  if (::fstatat(at.dir_fd(), at.name().c_str(), &st, AT_SYMLINK_NOFOLLOW) == 0) {
    if (S_ISLNK(st.st_mode) || !S_ISDIR(st.st_mode))
      throw OutputError(dir + " exists and is not a directory (a link or a file): remove it");
    return;
  }
  if (::mkdirat(at.dir_fd(), at.name().c_str(), 0777) != 0)
    throw OutputError("cannot create the directory " + dir + " (" + errno_text(errno) + ")");
}

void make_output_directories(const std::string& dir) {
  std::filesystem::path rest;
  std::string base;
  {
    const std::lock_guard<std::mutex> lock(g_bound_mutex);
    if (const Bound* b = bound_containing(normal(dir), rest)) base = b->dir.string();
  }
  if (base.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) throw OutputError("cannot create the directory " + dir + " (" + ec.message() + ")");
    return;
  }
  std::filesystem::path at = base;
  for (const auto& part : rest) {
    if (part == ".") continue;
    at /= part;
    make_output_subdirectory(at.string());
  }
}

LogLocation::LogLocation(const std::string& path, bool writer) : path_(path) {
  if (!writer) return;
  try {
    at_.emplace(path);
  } catch (const OutputError&) {
    at_.reset();
  }
}

int LogLocation::dir_fd() const { return at_ ? at_->dir_fd() : AT_FDCWD; }

StagedFile::StagedFile(const std::string& path) : path_(path) {
  {
    const OutputPlace at(path);
    name_ = at.name();
    dir_fd_ = ::fcntl(at.dir_fd(), F_DUPFD_CLOEXEC, 0);
  }
  if (dir_fd_ < 0) throw OutputError("cannot open the directory of " + path + " (" + errno_text(errno) + ")");
  try {
    require_absent_or_regular(dir_fd_, name_, path);
  } catch (const OutputError&) {
    ::close(dir_fd_);
    dir_fd_ = -1;
    throw;
  }
  for (int attempt = 0; attempt < 100 && fd_ < 0; ++attempt) {
    temp_ = std::string(kTempFilePrefix) + name_ + "." + random_suffix();
    int err = 0;
    {
      // Signals wait until the new file is registered, so none can leave it behind unnamed.
      const SignalBlock block;
      fd_ = ::openat(dir_fd_, temp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
      if (fd_ >= 0) slot_ = register_temporary(dir_fd_, temp_, false);
      else err = errno;
    }
    if (fd_ < 0 && err != EEXIST) {
      temp_.clear();
      discard();
      throw OutputError("cannot create a file in " + directory_of(path) + " (" + errno_text(err) + ")");
    }
  }
  if (fd_ < 0) {
    temp_.clear();
    discard();
    throw OutputError("cannot create a temporary file next to " + path);
  }
  temp_path_ = (std::filesystem::path(path).parent_path() / temp_).string();
  // Locked while it lives: a later run removes only temporaries that nobody holds.
  ::flock(fd_, LOCK_EX | LOCK_NB);
  // The umask applies as for any file the user creates; results are meant to be shared.
  ::fchmod(fd_, 0644);
  interrupt_ = output_interrupt(path);
}

void StagedFile::stop_if_interrupted() {
  if (interrupt_ == nullptr || !interrupt_->load()) return;
  discard();
  throw OutputInterrupted();
}

StagedFile::~StagedFile() { discard(); }

void StagedFile::write(std::string_view bytes) {
  const char* data = bytes.data();
  std::size_t left = bytes.size();
  // In pieces of at most 8 MiB, each after a look at the interrupt flag, so that a large file (a
  // samples.csv of millions of rows) stops within a fraction of a second.
  constexpr std::size_t kPiece = std::size_t{1} << 23;
  while (left > 0) {
    stop_if_interrupted();
    const ssize_t n = ::write(fd_, data, std::min(left, kPiece));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : EIO;
      discard();
      throw OutputWriteError("cannot write " + path_ + " (" + errno_text(err) + ")");
    }
    data += n;
    left -= static_cast<std::size_t>(n);
  }
}

void StagedFile::commit() {
  stop_if_interrupted();
  if (fd_ >= 0) {
    const int rc = ::close(fd_);
    fd_ = -1;
    if (rc != 0) {
      const int err = errno;
      discard();
      throw OutputWriteError("cannot write " + path_ + " (" + errno_text(err) + ")");
    }
  }
  try {
    require_absent_or_regular(dir_fd_, name_, path_);
  } catch (const OutputError&) {
    discard();
    throw;
  }
  if (::renameat(dir_fd_, temp_.c_str(), dir_fd_, name_.c_str()) != 0) {
    const int err = errno;
    discard();
    throw OutputWriteError("cannot write " + path_ + " (" + errno_text(err) + ")");
  }
  unregister_temporary(slot_);
  slot_ = -1;
  temp_.clear();
  note_committed(path_);
  discard();
}

void StagedFile::discard() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  if (!temp_.empty()) ::unlinkat(dir_fd_, temp_.c_str(), 0);
  temp_.clear();
  unregister_temporary(slot_);
  slot_ = -1;
  if (dir_fd_ >= 0) ::close(dir_fd_);
  dir_fd_ = -1;
}

void write_file_atomically(const std::string& path, const std::string& content) {
  StagedFile staged(path);
  staged.write(content);
  staged.commit();
}

void StreamedFile::flush() {
  staged_.write(buffer_.view());
  buffer_.str(std::string());
}

void StreamedFile::line_done() {
  constexpr std::streamoff kChunkBytes = std::streamoff{1} << 20;
  if (buffer_.tellp() >= kChunkBytes) flush();
}

void StreamedFile::commit() {
  flush();
  staged_.commit();
}

StagingDirectory::StagingDirectory(const std::string& parent) {
  parent_fd_ = open_directory(parent);
  const SignalBlock block;
  for (int attempt = 0; attempt < 100 && fd_ < 0; ++attempt) {
    name_ = ".sadfor-tmp" + random_suffix();
    if (::mkdirat(parent_fd_, name_.c_str(), 0700) != 0) {
      if (errno == EEXIST) continue;
      const int err = errno;
      ::close(parent_fd_);
      throw OutputError("cannot create a file in " + parent + " (" + errno_text(err) + ")");
    }
    fd_ = ::openat(parent_fd_, name_.c_str(), O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
    if (fd_ < 0) {
      const int err = errno;
      ::unlinkat(parent_fd_, name_.c_str(), AT_REMOVEDIR);
      ::close(parent_fd_);
      throw OutputError("cannot open a directory in " + parent + " (" + errno_text(err) + ")");
    }
  }
  if (fd_ < 0) {
    ::close(parent_fd_);
    throw OutputError("cannot create a temporary directory in " + parent);
  }
  // Above the low numbers a child program is handed its descriptors under (plot.cpp gives gnuplot
  // this one as 3), so that handing it over never meets itself.
  if (fd_ < 10) {
    const int high = ::fcntl(fd_, F_DUPFD_CLOEXEC, 10);
    if (high >= 0) {
      ::close(fd_);
      fd_ = high;
    }
  }
  ::flock(fd_, LOCK_EX | LOCK_NB);
  dir_ = "/proc/self/fd/" + std::to_string(fd_);
  slot_ = register_temporary(parent_fd_, name_, true);
}

StagingDirectory::~StagingDirectory() {
  remove_flat_directory(parent_fd_, name_.c_str());
  unregister_temporary(slot_);
  ::close(fd_);
  ::close(parent_fd_);
}

void StagingDirectory::publish(const std::string& name, const std::string& target) {
  check_output_interrupt(target);
  const OutputPlace at(target);
  require_absent_or_regular(at.dir_fd(), at.name(), target);
  if (::renameat(fd_, name.c_str(), at.dir_fd(), at.name().c_str()) != 0) {
    const int err = errno;
    if (is_write_failure(err)) throw OutputWriteError("cannot write " + target + " (" + errno_text(err) + ")");
    throw OutputError("cannot write " + target + " (" + errno_text(err) + ")");
  }
  note_committed(target);
}

OutputDirectoryLock::OutputDirectoryLock(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw OutputError("cannot create the directory: " + ec.message());
  bound_.emplace(dir, true);
  if (::flock(bound_->fd(), LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    bound_.reset();
    if (err == EWOULDBLOCK)
      throw OutputError("is in use by another sadfor run (it holds the directory's lock); wait for it or use another --out");
    throw OutputError("cannot lock the directory (" + errno_text(err) + ")");
  }
  // Under the lock no other run writes here: a temporary nobody holds is a dead run's.
  remove_stale_temporaries(dir);
}

OutputDirectoryLock::~OutputDirectoryLock() = default;

}  // namespace sadfor::app
