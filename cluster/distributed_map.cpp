#include "cluster/distributed_map.h"

#include <algorithm>
#include <chrono>
#include <thread>
#include <cstdint>
#include <cstring>
#include <exception>
#include <limits>
#include <list>
#include <mutex>
#include <stdexcept>

#include "core/simulator.h"
#include "optimizer/evaluation_log.h"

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

using Task = std::function<std::string(std::size_t, TaskContext&)>;
using OnResult = std::function<void(std::size_t, const std::string&)>;
using OnEmit = std::function<void(const std::string&)>;

// A task's messages go straight to on_emit: the calling process is rank 0.
class DirectContext final : public TaskContext {
 public:
  explicit DirectContext(const OnEmit& on_emit) : on_emit_(on_emit) {}
  void emit(std::string bytes) override {
    if (on_emit_) on_emit_(bytes);
  }

 private:
  const OnEmit& on_emit_;
};

// The single-process path: the ordinary evaluator, results into their slots.
MapResult local_map(std::size_t n, const Task& task, const MapOptions& options, const OnResult& on_result, const OnEmit& on_emit) {
  MapResult out;
  out.results.assign(n, std::string());
  std::vector<char> done(n, 0);
  DirectContext ctx(on_emit);
  try {
    out.ran = opt::for_each_index(n, options.evaluator, [&](std::size_t i) {
      out.results[i] = task(i, ctx);
      done[i] = 1;
      if (on_result) on_result(i, out.results[i]);
    });
  } catch (const opt::LogWriteError&) {
    throw;  // the log could not be written (a full disk): an I/O failure, not a failed task
  } catch (const SimulationCancelled&) {
    throw;  // a run abandoned by the interrupt: the caller ends interrupted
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
// kResult: one index's result, no request; kRequest: asks for the next chunk; kError: a task failed
// (also a request, answered with an empty chunk); kEmit: a task's message.
constexpr char kRequest = 0, kResult = 1, kError = 2, kEmit = 3;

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
std::vector<std::string> run_chunk(std::size_t begin, std::size_t end, const Task& task, const MapOptions& options, TaskContext& ctx) {
  std::vector<std::string> r(end - begin);
  opt::EvaluatorOptions eo = options.evaluator;
  eo.cancel = nullptr;  // only rank 0's flag decides, and only about handing out chunks
  if (opt::resolved_threads(eo) == 1) {
    // One thread per rank: no arena at all. An arena per chunk wakes oneTBB's worker pool, whose
    // spinning threads then compete with this one for the rank's core.
    for (std::size_t j = 0; j < r.size(); ++j) {
      r[j] = task(begin + j, ctx);
      ctx.poll();  // rank 0: serve the others; a worker: move its posted messages on
    }
    return r;
  }
  opt::for_each_index(end - begin, eo, [&](std::size_t j) { r[j] = task(begin + j, ctx); });
  return r;
}

// A worker's messages to rank 0, sent without waiting (MPI_Isend) and completed later. A blocking
// MPI_Send of even a small message waited, on shared memory, until rank 0 took it, i.e. until rank
// 0 had finished the evaluation it was busy with: half of a worker's time on bench_parallel.json.
// Messages arrive in the order they were posted (MPI's non-overtaking rule).
class Outbox {
 public:
  Outbox() = default;
  Outbox(const Outbox&) = delete;
  Outbox& operator=(const Outbox&) = delete;
  /// Also on an error path: MPI may still read a buffer until its send completes.
  ~Outbox() { drain(); }
  void post(std::string bytes, int dest = 0, int tag = kTagToRoot) {
    if (bytes.size() > static_cast<std::size_t>(std::numeric_limits<int>::max()))
      throw std::runtime_error("distributed_map: a message exceeds 2 GiB");
    pending_.emplace_back();
    Pending& p = pending_.back();
    p.bytes = std::move(bytes);
    MPI_Isend(p.bytes.data(), static_cast<int>(p.bytes.size()), MPI_BYTE, dest, tag, MPI_COMM_WORLD, &p.request);
  }
  /// Completes what has gone (and lets MPI push what has not).
  void progress() {
    for (auto it = pending_.begin(); it != pending_.end();) {
      int done = 0;
      MPI_Test(&it->request, &done, MPI_STATUS_IGNORE);
      it = done ? pending_.erase(it) : std::next(it);
    }
  }
  /// Waits, without spinning a core, until every message has gone.
  void drain() {
    for (progress(); !pending_.empty(); progress()) std::this_thread::sleep_for(std::chrono::microseconds(50));
  }

 private:
  struct Pending {
    std::string bytes;  // the buffer must live until the send completes: a list node never moves
    MPI_Request request = MPI_REQUEST_NULL;
  };
  std::list<Pending> pending_;
};

// A worker's task messages. MPI is called from the main thread only (MPI_THREAD_FUNNELED): a
// message emitted there is posted at once, one emitted on another arena thread waits in a queue that
// the main thread empties at its next emit or poll and before the chunk's results leave.
class WorkerContext final : public TaskContext {
 public:
  explicit WorkerContext(Outbox& outbox) : outbox_(outbox), main_(std::this_thread::get_id()) {}
  void emit(std::string bytes) override {
    bytes.insert(bytes.begin(), kEmit);
    if (std::this_thread::get_id() != main_) {
      std::lock_guard<std::mutex> lk(mutex_);
      queue_.push_back(std::move(bytes));
      return;
    }
    flush();
    outbox_.post(std::move(bytes));
  }
  void poll() override {
    if (std::this_thread::get_id() != main_) return;
    flush();
    outbox_.progress();
  }
  void flush() {
    std::vector<std::string> q;
    {
      std::lock_guard<std::mutex> lk(mutex_);
      q.swap(queue_);
    }
    for (std::string& m : q) outbox_.post(std::move(m));
  }

 private:
  Outbox& outbox_;
  std::thread::id main_;
  std::mutex mutex_;
  std::vector<std::string> queue_;
};

// The next chunk from rank 0. Polled with short sleeps rather than a blocking receive, which Open
// MPI busy-polls: a rank that ran dry then leaves its core to whatever else runs there.
std::string wait_for_work(Outbox& outbox) {
  for (int flag = 0;;) {
    outbox.progress();
    MPI_Iprobe(0, kTagWork, MPI_COMM_WORLD, &flag, MPI_STATUS_IGNORE);
    if (flag) return recv_bytes(0, kTagWork, nullptr);
    std::this_thread::sleep_for(std::chrono::microseconds(50));
  }
}

void worker(const Task& task, const MapOptions& options) {
  Outbox outbox;
  WorkerContext ctx(outbox);
  int outstanding = 0;
  for (int k = 0; k < std::max(1, options.requests_in_flight); ++k) {
    outbox.post(std::string(1, kRequest));
    ++outstanding;
  }
  while (outstanding > 0) {
    const std::string work = wait_for_work(outbox);
    --outstanding;
    std::size_t pos = 0;
    const std::uint64_t begin = get_u64(work, pos), end = get_u64(work, pos);
    if (begin == end) continue;
    std::vector<std::string> r;
    std::string error;
    try {
      r = run_chunk(begin, end, task, options, ctx);
    } catch (const std::exception& e) {
      error = *e.what() != '\0' ? e.what() : "a task failed";
    }
    ctx.flush();  // a task's messages reach rank 0 before its result
    // One message per result, then the request, all posted without waiting for rank 0.
    if (error.empty()) {
      for (std::size_t j = 0; j < r.size(); ++j) {
        std::string msg(1, kResult);
        put_u64(msg, begin + j);
        msg += r[j];
        outbox.post(std::move(msg));
      }
      outbox.post(std::string(1, kRequest));
    } else {
      outbox.post(std::string(1, kError) + error);
    }
    outbox.progress();
    ++outstanding;
  }
  outbox.drain();
}

struct RootState {
  std::size_t n = 0, next = 0, chunk = 1;
  bool stop = false;
  std::string error;
  bool write_error = false;  ///< the error is a log that cannot be written (opt::LogWriteError)
  MapResult out;
};

/// Keeps the first error of rank 0's own tasks or of its handling of a result (on_result and
/// on_emit append to the log) and stops handing out work, so that every rank still reaches the
/// closing broadcast and stops with it instead of waiting for rank 0.
void record_error(RootState& st, const std::exception& e) {
  if (st.error.empty()) {
    st.error = *e.what() != '\0' ? e.what() : "a task failed";
    st.write_error = dynamic_cast<const opt::LogWriteError*>(&e) != nullptr;
  }
  st.stop = true;
}

void store(RootState& st, std::size_t i, std::string s, const OnResult& on_result) {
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

// Rank 0: serves the other ranks' messages and computes chunks of its own in between.
class Root final : public TaskContext {
 public:
  Root(const Session& session, std::size_t n, const Task& task, const MapOptions& options, const OnResult& on_result,
       const OnEmit& on_emit)
      : session_(session), task_(task), options_(options), on_result_(on_result), on_emit_(on_emit), main_(std::this_thread::get_id()) {
    st_.n = n;
    st_.out.results.assign(n, std::string());
    st_.out.present.assign(n, false);
    threads_ = static_cast<std::size_t>(opt::resolved_threads(options.evaluator));
    st_.chunk = options.chunk > 0 ? options.chunk : 2 * threads_;
    empties_.assign(static_cast<std::size_t>(session.size()), 0);
    requests_ = std::max(1, options.requests_in_flight);
  }

  // Rank 0's own task messages: to on_emit at once; from the main thread, also a chance to serve.
  void emit(std::string bytes) override {
    if (on_emit_) on_emit_(bytes);
    poll();
  }
  void poll() override {
    if (std::this_thread::get_id() == main_ && !serving_) serve_waiting();
  }

  MapResult run(std::string& error, bool& write_error) {
    const std::size_t n = st_.n;
    const int workers = session_.size() - 1;
    for (;;) {
      serve_waiting();
      if (!st_.stop && options_.evaluator.cancel != nullptr && options_.evaluator.cancel->load()) {
        st_.stop = true;
        st_.out.cancelled = true;
      }
      if (!st_.stop && st_.next < n) {
        // Rank 0's own share: one index per thread at a time, short enough to keep answering requests.
        const std::size_t b = st_.next, e = std::min(n, st_.next + threads_);
        st_.next = e;
        try {
          std::vector<std::string> r = run_chunk(b, e, task_, options_, *this);
          for (std::size_t j = 0; j < r.size(); ++j) store(st_, b + j, std::move(r[j]), on_result_);
        } catch (const std::exception& ex) {
          record_error(st_, ex);
        }
        continue;
      }
      if (finished_ == workers) break;
      // Nothing of its own left: wait for the next message without spinning a core (Open MPI's
      // blocking calls busy-poll), so that an oversubscribed node keeps its cores for the workers.
      int flag = 0;
      for (;;) {
        outbox_.progress();
        MPI_Iprobe(MPI_ANY_SOURCE, kTagToRoot, MPI_COMM_WORLD, &flag, MPI_STATUS_IGNORE);
        if (flag) break;
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      }
      int from = 0;
      const std::string msg = recv_bytes(MPI_ANY_SOURCE, kTagToRoot, &from);
      handle_recording(msg, from);
    }
    outbox_.drain();
    if (st_.out.ran < n) st_.out.cancelled = true;
    error = st_.error;
    write_error = st_.write_error;
    return std::move(st_.out);
  }

 private:
  // Answers every message that is waiting, so no other rank idles while rank 0 computes.
  void serve_waiting() {
    serving_ = true;
    outbox_.progress();
    for (;;) {
      int flag = 0;
      MPI_Iprobe(MPI_ANY_SOURCE, kTagToRoot, MPI_COMM_WORLD, &flag, MPI_STATUS_IGNORE);
      if (!flag) break;
      int from = 0;
      const std::string msg = recv_bytes(MPI_ANY_SOURCE, kTagToRoot, &from);
      handle_recording(msg, from);
    }
    serving_ = false;
  }

  // handle, with a failure of on_result or on_emit (the log cannot be written) recorded.
  void handle_recording(const std::string& msg, int from) {
    try {
      handle(msg, from);
    } catch (const std::exception& ex) {
      record_error(st_, ex);
    }
  }

  void handle(const std::string& msg, int from) {
    if (msg.empty()) throw std::runtime_error("distributed_map: empty message from rank " + std::to_string(from));
    if (msg[0] == kEmit) {
      if (on_emit_) on_emit_(msg.substr(1));
      return;  // not a request: the sender is still running its task
    }
    if (msg[0] == kResult) {
      std::size_t pos = 1;
      const std::uint64_t i = get_u64(msg, pos);
      store(st_, static_cast<std::size_t>(i), msg.substr(pos), on_result_);
      return;  // not a request: the chunk's request follows its results
    }
    if (msg[0] == kError) {
      if (st_.error.empty()) st_.error = msg.substr(1);
      st_.stop = true;
    } else if (msg[0] != kRequest) {
      throw std::runtime_error("distributed_map: unknown message from rank " + std::to_string(from));
    }
    const std::string w = next_work(st_, options_);
    std::size_t pos = 0;
    const std::uint64_t b = get_u64(w, pos), e = get_u64(w, pos);
    outbox_.post(w, from, kTagWork);  // without waiting for that rank, which may be computing
    if (b == e && ++empties_[static_cast<std::size_t>(from)] == requests_) ++finished_;
  }

  const Session& session_;
  const Task& task_;
  const MapOptions& options_;
  const OnResult& on_result_;
  const OnEmit& on_emit_;
  std::thread::id main_;
  RootState st_;
  std::size_t threads_ = 1;
  std::vector<int> empties_;
  int requests_ = 2, finished_ = 0;
  bool serving_ = false;
  Outbox outbox_;
};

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
                          const MapOptions& options, const OnResult& on_result) {
  return distributed_map(session, n, [&task](std::size_t i, TaskContext&) { return task(i); }, options, on_result, OnEmit());
}

MapResult distributed_map(const Session& session, std::size_t n, const Task& task, const MapOptions& options,
                          const OnResult& on_result, const OnEmit& on_emit) {
  if (!session.distributed()) return local_map(n, task, options, on_result, on_emit);
#ifdef SADFOR_HAVE_MPI
  MapResult mine;
  std::string error;  // rank 0: the first task error, if any
  bool write_error = false;
  if (session.root()) {
    mine = Root(session, n, task, options, on_result, on_emit).run(error, write_error);
  } else {
    worker(task, options);
  }
  // One broadcast gives every rank the whole batch (or the error), so all continue on the same data.
  // Layout: a byte 'E' (or 'W': the log could not be written) and the message, or 'R', the cancelled
  // flag, the count that ran and the packed results.
  std::string buffer;
  if (session.root()) {
    if (!error.empty()) {
      buffer = (write_error ? "W" : "E") + error;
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
  if (buffer[0] == 'W') throw opt::LogWriteError(buffer.substr(1));  // exit status 4 on every rank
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
  (void)on_emit;
  throw std::logic_error("distributed_map: a distributed session without MPI");
#endif
}

}  // namespace sadfor::cluster
