// The process group a sadfor command runs in. Started by mpirun (and built with MPI), it is the
// MPI world: every rank parses the same input (the start agreement, cluster/agreement, checks it)
// and follows the same control flow, the ranks share the simulations (cluster/distributed_map), and
// rank 0 alone writes outputs. Started directly, or built without MPI, it is one process, and
// nothing of MPI is touched: sadfor behaves exactly as a build without MPI.
#pragma once

#include <cstddef>
#include <string>

namespace sadfor::cluster {

class Session {
 public:
  /// Initialises MPI (MPI_THREAD_FUNNELED: only the thread that created the session calls MPI) when
  /// the build has MPI and the environment shows an MPI launcher (OMPI_COMM_WORLD_SIZE, PMIX_RANK
  /// or PMI_RANK); otherwise a single-process session. At most one session may exist per process,
  /// and only on the main thread (MPI can be initialised once).
  Session(int* argc, char*** argv);
  /// A one-process session that never touches MPI (for callers run outside main's session).
  Session() = default;
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  int rank() const { return rank_; }
  int size() const { return size_; }
  bool root() const { return rank_ == 0; }
  bool distributed() const { return size_ > 1; }
  /// "1 process" or "MPI, 4 ranks".
  std::string describe() const;

  /// Replaces s on every rank by rank 0's s (one collective call on every rank).
  void broadcast(std::string& s) const;
  /// Gathers bytes bytes from every rank into all (size() * bytes, in rank order): one collective
  /// call on every rank, each with the same bytes. One process: copies mine into all.
  void all_gather(const void* mine, std::size_t bytes, void* all) const;
  /// Replaces the bytes bytes at data on every rank by those of rank from (one collective call on
  /// every rank, each with the same from and bytes).
  void broadcast_from(int from, void* data, std::size_t bytes) const;
  /// Blocks until every rank has called it.
  void barrier() const;
  /// Ends every rank with exit status code (MPI_Abort when distributed).
  [[noreturn]] void abort(int code) const;

 private:
  int rank_ = 0;
  int size_ = 1;
  bool mpi_ = false;
};

/// True when this binary was built with MPI support (SADFOR_MPI).
bool built_with_mpi();

/// The MPI library this binary was built with, e.g. "Open MPI v4.1.4" (MPI_Get_library_version,
/// which MPI allows before initialisation), or "none".
std::string mpi_library_version();

}  // namespace sadfor::cluster
