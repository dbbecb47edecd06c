#include "cluster/session.h"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <thread>

#ifdef SADFOR_HAVE_MPI
#include <mpi.h>
#endif

namespace sadfor::cluster {
namespace {

// An MPI launcher (Open MPI's mpirun, or a PMI/PMIx scheduler such as Slurm's srun) sets one of
// these in every process it starts. A plain start of sadfor must not initialise MPI: a singleton
// MPI_Init would spawn a runtime daemon and refuse to run as root.
bool launched_by_mpi() {
  for (const char* var : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK"})
    if (std::getenv(var) != nullptr) return true;
  return false;
}

// The number of processes the launcher started, where it says so (Open MPI, PMI-1/2; PMIx states it
// only through its library); 1 otherwise.
[[maybe_unused]] long launcher_world_size() {
  for (const char* var : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE"})
    if (const char* v = std::getenv(var)) return std::max(1L, std::strtol(v, nullptr, 10));
  return 1;
}

#ifdef SADFOR_HAVE_MPI
// Completes a nonblocking collective with short sleeps between tests. Open MPI's blocking calls
// busy-poll: a rank that waits (for rank 0 to finish its last evaluation, or to write the outputs
// before MPI_Finalize) would otherwise take a whole core from the ranks that still compute.
void wait_quietly(MPI_Request& request) {
  for (int done = 0;;) {
    MPI_Test(&request, &done, MPI_STATUS_IGNORE);
    if (done) return;
    std::this_thread::sleep_for(std::chrono::microseconds(100));
  }
}
#endif

}  // namespace

bool built_with_mpi() {
#ifdef SADFOR_HAVE_MPI
  return true;
#else
  return false;
#endif
}

std::string mpi_library_version() {
#ifdef SADFOR_HAVE_MPI
  char text[MPI_MAX_LIBRARY_VERSION_STRING];
  int length = 0;
  if (MPI_Get_library_version(text, &length) != MPI_SUCCESS) return "unknown";
  std::string s(text, static_cast<std::size_t>(length));
  return s.substr(0, s.find_first_of(",\n"));
#else
  return "none";
#endif
}

Session::Session(int* argc, char*** argv) {
#ifdef SADFOR_HAVE_MPI
  if (!launched_by_mpi()) return;
  int provided = 0;
  if (MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS)
    throw std::runtime_error("MPI_Init_thread failed");
  if (provided < MPI_THREAD_FUNNELED) {
    MPI_Finalize();
    throw std::runtime_error("the MPI library does not provide MPI_THREAD_FUNNELED");
  }
  mpi_ = true;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
#else
  (void)argc;
  (void)argv;
  // Several copies of a binary without MPI would each run the whole command over one --out.
  const long processes = launched_by_mpi() ? launcher_world_size() : 1;
  if (processes > 1)
    throw std::runtime_error("this sadfor has no MPI (" + std::to_string(processes) +
                             " processes were started): run sadfor-mpi under mpirun");
#endif
}

Session::~Session() {
#ifdef SADFOR_HAVE_MPI
  if (!mpi_) return;
  if (size_ > 1) {
    MPI_Request request;
    MPI_Ibarrier(MPI_COMM_WORLD, &request);
    wait_quietly(request);
  }
  MPI_Finalize();
#endif
}

std::string Session::describe() const {
  if (!mpi_) return "1 process";
  return "MPI, " + std::to_string(size_) + (size_ == 1 ? " rank" : " ranks");
}

void Session::broadcast(std::string& s) const {
#ifdef SADFOR_HAVE_MPI
  if (!mpi_ || size_ == 1) return;
  unsigned long long length = s.size();
  MPI_Request request;
  MPI_Ibcast(&length, 1, MPI_UNSIGNED_LONG_LONG, 0, MPI_COMM_WORLD, &request);
  wait_quietly(request);
  if (!root()) s.assign(static_cast<std::size_t>(length), '\0');
  // MPI counts are int: send in pieces of at most 1 GiB.
  constexpr std::size_t kPiece = std::size_t{1} << 30;
  for (std::size_t off = 0; off < s.size(); off += kPiece) {
    const std::size_t len = std::min(kPiece, s.size() - off);
    MPI_Ibcast(s.data() + off, static_cast<int>(len), MPI_CHAR, 0, MPI_COMM_WORLD, &request);
    wait_quietly(request);
  }
#else
  (void)s;
#endif
}

void Session::all_gather(const void* mine, std::size_t bytes, void* all) const {
#ifdef SADFOR_HAVE_MPI
  if (mpi_ && size_ > 1) {
    MPI_Request request;
    MPI_Iallgather(mine, static_cast<int>(bytes), MPI_BYTE, all, static_cast<int>(bytes), MPI_BYTE, MPI_COMM_WORLD, &request);
    wait_quietly(request);
    return;
  }
#endif
  std::memcpy(all, mine, bytes);
}

void Session::broadcast_from(int from, void* data, std::size_t bytes) const {
#ifdef SADFOR_HAVE_MPI
  if (!mpi_ || size_ == 1) return;
  MPI_Request request;
  MPI_Ibcast(data, static_cast<int>(bytes), MPI_BYTE, from, MPI_COMM_WORLD, &request);
  wait_quietly(request);
#else
  (void)from;
  (void)data;
  (void)bytes;
#endif
}

void Session::barrier() const {
#ifdef SADFOR_HAVE_MPI
  if (!mpi_) return;
  MPI_Request request;
  MPI_Ibarrier(MPI_COMM_WORLD, &request);
  wait_quietly(request);
#endif
}

void Session::abort(int code) const {
#ifdef SADFOR_HAVE_MPI
  if (mpi_ && size_ > 1) MPI_Abort(MPI_COMM_WORLD, code);
#endif
  std::exit(code);
}

}  // namespace sadfor::cluster
