#include "cluster/distributed_map.h"

#include <algorithm>
#include <chrono>
#include <thread>
#include <cstdint>
#include <cstring>
#include <exception>
#include <limits>
#include <stdexcept>

#ifdef SADFOR_HAVE_MPI
#include <mpi.h>
#endif

namespace sadfor::cluster {
namespace {

void put_u64(std::string& out, std::uint64_t v) {
  char b[8];
  for (int k = 0; k < 8; ++k) b[k] = static_cast<char>((v >> (8 * k)) & 0xFFU);
  out.append(b, 8);
}

std::uint64_t get_u64(const std::string& in, std::size_t& pos) {
  if (in.size() < 8 || pos > in.size() - 8) throw std::invalid_argument("unpack_results: truncated buffer");
  std::uint64_t v = 0;
  for (int k = 0; k < 8; ++k) v |= static_cast<std::uint64_t>(static_cast<unsigned char>(in[pos + k])) << (8 * k);
  pos += 8;
  return v;
}

// The single-process path: the ordinary evaluator, results into their slots.
MapResult local_map(std::size_t n, const std::function<std::string(std::size_t)>& task, const MapOptions& options,
                    const std::function<void(std::size_t, const std::string&)>& on_result) {
  MapResult out;
  out.results.assign(n, std::string());
  std::vector<char> done(n, 0);
  try {
    out.ran = opt::for_each_index(n, options.evaluator, [&](std::size_t i) {
      out.results[i] = task(i);
      done[i] = 1;
      if (on_result) on_result(i, out.results[i]);
    });
  } catch (const std::exception& e) {
    throw std::runtime_error(e.what());
  }
  out.present.assign(done.begin(), done.end());
  out.cancelled = out.ran < n;
  return out;
}

#ifdef SADFOR_HAVE_MPI

constexpr int kTagToRoot = 11;  // worker -> rank 0: results, a request, or an error
constexpr int kTagWork = 12;    // rank 0 -> worker: [begin, end), empty when there is no more
constexpr char kRequest = 0, kResults = 1, kError = 2;

void send_bytes(const std::string& bytes, int dest, int tag) {
  if (bytes.size() > static_cast<std::size_t>(std::numeric_limits<int>::max()))
    throw std::runtime_error("distributed_map: a chunk's results exceed 2 GiB");
  MPI_Send(bytes.data(), static_cast<int>(bytes.size()), MPI_BYTE, dest, tag, MPI_COMM_WORLD);
}

std::string recv_bytes(int source, int tag, int* from) {
  MPI_Status status;
  MPI_Probe(source, tag, MPI_COMM_WORLD, &status);
  int count = 0;
  MPI_Get_count(&status, MPI_BYTE, &count);
  std::string bytes(static_cast<std::size_t>(count), '\0');
  MPI_Recv(bytes.data(), count, MPI_BYTE, status.MPI_SOURCE, tag, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  if (from != nullptr) *from = status.MPI_SOURCE;
  return bytes;
}

// Runs task over [begin, end) on this rank's arena; results in order, or the first error.
std::vector<std::string> run_chunk(std::size_t begin, std::size_t end, const std::function<std::string(std::size_t)>& task,
                                   const MapOptions& options) {
  std::vector<std::string> r(end - begin);
  opt::EvaluatorOptions eo = options.evaluator;
  eo.cancel = nullptr;  // only rank 0's flag decides, and only about handing out chunks
  if (opt::resolved_threads(eo) == 1) {
    // One thread per rank: no arena at all. An arena per chunk wakes oneTBB's worker pool, whose
    // spinning threads then compete with this one for the rank's core.
    for (std::size_t j = 0; j < r.size(); ++j) r[j] = task(begin + j);
    return r;
  }
  opt::for_each_index(end - begin, eo, [&](std::size_t j) { r[j] = task(begin + j); });
  return r;
}

void worker(const std::function<std::string(std::size_t)>& task, const MapOptions& options) {
  int outstanding = 0;
  for (int k = 0; k < 2; ++k) {
    send_bytes(std::string(1, kRequest), 0, kTagToRoot);
    ++outstanding;
  }
  while (outstanding > 0) {
    const std::string work = recv_bytes(0, kTagWork, nullptr);
    --outstanding;
    std::size_t pos = 0;
    const std::uint64_t begin = get_u64(work, pos), end = get_u64(work, pos);
    if (begin == end) continue;
    std::string reply;
    try {
      const std::vector<std::string> r = run_chunk(begin, end, task, options);
      reply.push_back(kResults);
      for (std::size_t j = 0; j < r.size(); ++j) {
        put_u64(reply, begin + j);
        put_u64(reply, r[j].size());
        reply += r[j];
      }
    } catch (const std::exception& e) {
      reply.assign(1, kError);
      reply += *e.what() != '\0' ? e.what() : "a task failed";
    }
    send_bytes(reply, 0, kTagToRoot);
    ++outstanding;
  }
}

struct RootState {
  std::size_t n = 0, next = 0, chunk = 1;
  bool stop = false;
  std::string error;
  MapResult out;
};

void store(RootState& st, std::size_t i, std::string s, const std::function<void(std::size_t, const std::string&)>& on_result) {
  if (i >= st.n || st.out.present[i]) throw std::runtime_error("distributed_map: index " + std::to_string(i) + " returned twice");
  st.out.results[i] = std::move(s);
  st.out.present[i] = true;
  ++st.out.ran;
  if (on_result) on_result(i, st.out.results[i]);
}

std::string next_work(RootState& st, const MapOptions& options) {
  if (!st.stop && options.evaluator.cancel != nullptr && options.evaluator.cancel->load()) {
    st.stop = true;
    st.out.cancelled = true;
  }
  std::string w;
  std::size_t b = st.n, e = st.n;
  if (!st.stop && st.next < st.n) {
    b = st.next;
    e = std::min(st.n, st.next + st.chunk);
    st.next = e;
  }
  put_u64(w, b);
  put_u64(w, b == st.n ? b : e);
  return w;
}

MapResult root(std::string& error, const Session& session, std::size_t n, const std::function<std::string(std::size_t)>& task,
               const MapOptions& options, const std::function<void(std::size_t, const std::string&)>& on_result) {
  RootState st;
  st.n = n;
  st.out.results.assign(n, std::string());
  st.out.present.assign(n, false);
  const std::size_t threads = static_cast<std::size_t>(opt::resolved_threads(options.evaluator));
  st.chunk = options.chunk > 0 ? options.chunk : 2 * threads;
  std::vector<int> empties(static_cast<std::size_t>(session.size()), 0);
  int finished = 0;
  const int workers = session.size() - 1;

  auto handle = [&](const std::string& msg, int from) {
    if (msg.empty()) throw std::runtime_error("distributed_map: empty message from rank " + std::to_string(from));
    if (msg[0] == kResults) {
      std::size_t pos = 1;
      while (pos < msg.size()) {
        const std::uint64_t i = get_u64(msg, pos), len = get_u64(msg, pos);
        if (len > msg.size() - pos) throw std::runtime_error("distributed_map: truncated result from rank " + std::to_string(from));
        store(st, static_cast<std::size_t>(i), msg.substr(pos, len), on_result);
        pos += len;
      }
    } else if (msg[0] == kError) {
      if (st.error.empty()) st.error = msg.substr(1);
      st.stop = true;
    }
    const std::string w = next_work(st, options);
    std::size_t pos = 0;
    const std::uint64_t b = get_u64(w, pos), e = get_u64(w, pos);
    send_bytes(w, from, kTagWork);
    if (b == e && ++empties[static_cast<std::size_t>(from)] == 2) ++finished;
  };

  for (;;) {
    // Answer every request that is waiting, so no other rank idles while rank 0 computes.
    for (;;) {
      int flag = 0;
      MPI_Iprobe(MPI_ANY_SOURCE, kTagToRoot, MPI_COMM_WORLD, &flag, MPI_STATUS_IGNORE);
      if (!flag) break;
      int from = 0;
      const std::string msg = recv_bytes(MPI_ANY_SOURCE, kTagToRoot, &from);
      handle(msg, from);
    }
    if (!st.stop && options.evaluator.cancel != nullptr && options.evaluator.cancel->load()) {
      st.stop = true;
      st.out.cancelled = true;
    }
    if (!st.stop && st.next < n) {
      // Rank 0's own share: one index per thread at a time, short enough to keep answering requests.
      const std::size_t b = st.next, e = std::min(n, st.next + threads);
      st.next = e;
      try {
        std::vector<std::string> r = run_chunk(b, e, task, options);
        for (std::size_t j = 0; j < r.size(); ++j) store(st, b + j, std::move(r[j]), on_result);
      } catch (const std::exception& ex) {
        if (st.error.empty()) st.error = *ex.what() != '\0' ? ex.what() : "a task failed";
        st.stop = true;
      }
      continue;
    }
    if (finished == workers) break;
    // Nothing of its own left: wait for the next message without spinning a core (Open MPI's
    // blocking calls busy-poll), so that an oversubscribed node keeps its cores for the workers.
    int flag = 0;
    for (;;) {
      MPI_Iprobe(MPI_ANY_SOURCE, kTagToRoot, MPI_COMM_WORLD, &flag, MPI_STATUS_IGNORE);
      if (flag) break;
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    int from = 0;
    const std::string msg = recv_bytes(MPI_ANY_SOURCE, kTagToRoot, &from);
    handle(msg, from);
  }
  if (st.out.ran < n) st.out.cancelled = true;
  error = st.error;
  return st.out;
}

#endif  // SADFOR_HAVE_MPI

}  // namespace

std::string pack_results(const std::vector<std::string>& results, const std::vector<bool>& present) {
  if (results.size() != present.size()) throw std::invalid_argument("pack_results: sizes differ");
  std::string out;
  put_u64(out, results.size());
  for (std::size_t i = 0; i < results.size(); ++i) {
    out.push_back(present[i] ? 1 : 0);
    put_u64(out, results[i].size());
    out += results[i];
  }
  return out;
}

void unpack_results(const std::string& buffer, std::vector<std::string>& results, std::vector<bool>& present) {
  std::size_t pos = 0;
  const std::uint64_t n = get_u64(buffer, pos);
  if (n > buffer.size()) throw std::invalid_argument("unpack_results: count exceeds the buffer");
  results.assign(static_cast<std::size_t>(n), std::string());
  present.assign(static_cast<std::size_t>(n), false);
  for (std::size_t i = 0; i < n; ++i) {
    if (pos >= buffer.size()) throw std::invalid_argument("unpack_results: truncated buffer");
    present[i] = buffer[pos++] != 0;
    const std::uint64_t len = get_u64(buffer, pos);
    if (len > buffer.size() - pos) throw std::invalid_argument("unpack_results: truncated buffer");
    results[i] = buffer.substr(pos, static_cast<std::size_t>(len));
    pos += static_cast<std::size_t>(len);
  }
  if (pos != buffer.size()) throw std::invalid_argument("unpack_results: trailing bytes");
}

MapResult distributed_map(const Session& session, std::size_t n, const std::function<std::string(std::size_t)>& task,
                          const MapOptions& options,
                          const std::function<void(std::size_t, const std::string&)>& on_result) {
  if (!session.distributed()) return local_map(n, task, options, on_result);
#ifdef SADFOR_HAVE_MPI
  MapResult mine;
  std::string error;  // rank 0: the first task error, if any
  if (session.root()) {
    mine = root(error, session, n, task, options, on_result);
  } else {
    worker(task, options);
  }
  // One broadcast gives every rank the whole batch (or the error), so all continue on the same data.
  // Layout: a byte 'E' and the message, or 'R', the cancelled flag, the count that ran and the packed
  // results.
  std::string buffer;
  if (session.root()) {
    if (!error.empty()) {
      buffer = "E" + error;
    } else {
      buffer.push_back('R');
      buffer.push_back(mine.cancelled ? 1 : 0);
      put_u64(buffer, mine.ran);
      if (options.results_on_every_rank) buffer += pack_results(mine.results, mine.present);
    }
  }
  session.broadcast(buffer);
  if (buffer.empty()) throw std::runtime_error("distributed_map: empty broadcast");
  if (buffer[0] == 'E') throw std::runtime_error(buffer.substr(1));
  if (session.root()) return mine;
  MapResult out;
  if (!options.results_on_every_rank) {
    out.cancelled = buffer.at(1) != 0;
    std::size_t at = 2;
    out.ran = static_cast<std::size_t>(get_u64(buffer, at));
    out.results.assign(n, std::string());
    out.present.assign(n, false);
    return out;
  }
  out.cancelled = buffer.at(1) != 0;
  std::size_t pos = 2;
  out.ran = static_cast<std::size_t>(get_u64(buffer, pos));
  unpack_results(buffer.substr(pos), out.results, out.present);
  return out;
#else
  (void)on_result;
  throw std::logic_error("distributed_map: a distributed session without MPI");
#endif
}

}  // namespace sadfor::cluster
