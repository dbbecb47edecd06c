// Run under mpirun with any number of ranks (ctest runs it on 2): distributed_map must return, on
// every rank, exactly what the single-process evaluator returns, call on_result once per index on
// rank 0 only, and turn a task's exception on any rank into the same error on every rank.
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>

#include "cluster/distributed_map.h"
#include "cluster/distributed_multistart.h"
#include "optimizer/evaluation_log.h"

namespace {

// A deterministic result whose cost varies with i (a slow design now and then), so the dynamic
// schedule hands out an uneven load.
std::string work(std::size_t i) {
  std::uint64_t h = 1469598103934665603ULL ^ i;
  const std::size_t rounds = 2000 + 50000 * (i % 17 == 0);
  for (std::size_t k = 0; k < rounds; ++k) h = (h ^ k) * 1099511628211ULL;
  return std::to_string(i) + ":" + std::to_string(h);
}

int fail(const sadfor::cluster::Session& s, const std::string& what) {
  std::fprintf(stderr, "rank %d: FAILED: %s\n", s.rank(), what.c_str());
  return 1;
}

}  // namespace

// --overhead N: times N empty tasks, i.e. what the scheduler, the result messages and the final
// broadcast cost per evaluation (the weak-scaling model in the README uses it).
// With a log path, each task builds a real log record, as a study's ranks do, and rank 0 appends
// it to the crash-safe log: the serial work rank 0 does per evaluation.
int overhead(const sadfor::cluster::Session& session, std::size_t n, const char* log_path) {
  sadfor::cluster::MapOptions options;
  options.evaluator.threads = 1;
  std::optional<sadfor::opt::EvaluationLog> log;
  if (log_path != nullptr && session.root()) log.emplace(log_path, false);
  sadfor::SimulationResult sample;
  sample.message = "armed";
  const std::string input = "{\"design\":{}}";
  double in_log = 0.0;  // rank 0's time in on_result (appending), called from its main thread
  const auto t0 = std::chrono::steady_clock::now();
  const auto r = sadfor::cluster::distributed_map(
      session, n,
      [&](std::size_t i) {
        return log_path != nullptr ? sadfor::opt::EvaluationLog::record_line(input, sample) : std::to_string(i);
      },
      options, [&](std::size_t, const std::string& s) {
        const auto a = std::chrono::steady_clock::now();
        if (log) log->append_line(s);
        in_log += std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
      });
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (session.root())
    std::printf("mpi_selftest: %s: %zu %s in %.4f s: %.2f us per evaluation, of which rank 0 appended for %.2f us\n",
                session.describe().c_str(), r.ran, log_path != nullptr ? "log records built and appended" : "empty tasks", s,
                1e6 * s / static_cast<double>(n), 1e6 * in_log / static_cast<double>(n));
  return r.ran == n ? 0 : 1;
}

int main(int argc, char** argv) {
  sadfor::cluster::Session session(&argc, &argv);
  if (!session.distributed()) {
    std::fprintf(stderr, "mpi_selftest must run under mpirun with at least 2 ranks\n");
    return 1;
  }
  if (argc >= 3 && std::string(argv[1]) == "--overhead")
    return overhead(session, std::stoul(argv[2]), argc >= 4 ? argv[3] : nullptr);
  using sadfor::cluster::distributed_map;
  sadfor::cluster::MapOptions options;
  options.evaluator.threads = 1;
  const std::size_t n = 1003;
  std::mutex m;
  std::multiset<std::size_t> seen;
  const auto result = distributed_map(session, n, work, options, [&](std::size_t i, const std::string& s) {
    std::lock_guard<std::mutex> lock(m);
    if (s != work(i)) throw std::runtime_error("on_result got a wrong value");
    seen.insert(i);
  });
  if (result.ran != n || result.cancelled) return fail(session, "not every index ran");
  for (std::size_t i = 0; i < n; ++i)
    if (!result.present[i] || result.results[i] != work(i)) return fail(session, "result " + std::to_string(i));
  if (session.root()) {
    if (seen.size() != n) return fail(session, "on_result called " + std::to_string(seen.size()) + " times");
    for (std::size_t i = 0; i < n; ++i)
      if (seen.count(i) != 1) return fail(session, "on_result for " + std::to_string(i));
  } else if (!seen.empty()) {
    return fail(session, "on_result called on a worker rank");
  }
  // Small chunks and an empty batch.
  options.chunk = 1;
  if (distributed_map(session, 0, work, options).ran != 0) return fail(session, "empty batch");
  const auto small = distributed_map(session, 5, work, options);
  for (std::size_t i = 0; i < 5; ++i)
    if (small.results[i] != work(i)) return fail(session, "small batch");
  // An exception on whichever rank has index 37 reaches every rank with its message.
  try {
    distributed_map(session, 100, [](std::size_t i) -> std::string {
      if (i == 37) throw std::runtime_error("design 37 failed");
      return std::to_string(i);
    }, options);
    return fail(session, "no exception");
  } catch (const std::runtime_error& e) {
    if (std::string(e.what()) != "design 37 failed") return fail(session, std::string("wrong message: ") + e.what());
  }
  // The session is still usable after an error.
  const auto after = distributed_map(session, 50, work, options);
  if (after.ran != 50 || after.results[49] != work(49)) return fail(session, "batch after an error");
  // Messages a task emits reach rank 0's on_emit, every one once and before that task's result, on
  // 1 thread per rank (sent at once) and on 2 (queued from the arena threads).
  for (int threads : {1, 2}) {
    sadfor::cluster::MapOptions eo;
    eo.evaluator.threads = threads;
    eo.requests_in_flight = 1;
    eo.chunk = 1;
    std::multiset<std::string> emitted;
    std::string order_error;
    const std::size_t ne = 60;
    const auto r = distributed_map(
        session, ne,
        [](std::size_t i, sadfor::cluster::TaskContext& ctx) {
          for (int k = 0; k < 3; ++k) {
            ctx.emit(std::to_string(i) + "/" + std::to_string(k));
            ctx.poll();
            work(i);
          }
          return work(i);
        },
        eo,
        [&](std::size_t i, const std::string& s) {
          std::lock_guard<std::mutex> lock(m);
          if (s != work(i)) order_error = "wrong result";
          for (int k = 0; k < 3; ++k)
            if (emitted.count(std::to_string(i) + "/" + std::to_string(k)) != 1) order_error = "a message after its result";
        },
        [&](const std::string& msg) {
          std::lock_guard<std::mutex> lock(m);
          emitted.insert(msg);
        });
    if (r.ran != ne) return fail(session, "emitting batch: not every index ran");
    if (session.root()) {
      if (!order_error.empty()) return fail(session, "emitting batch: " + order_error);
      if (emitted.size() != 3 * ne) return fail(session, "emitting batch: " + std::to_string(emitted.size()) + " messages");
    } else if (!emitted.empty()) {
      return fail(session, "on_emit called on a worker rank");
    }
  }
  // Multistart over the ranks: every start's result equals opt::multistart's in one process.
  {
    const auto f = [](const std::vector<double>& x) {
      work(static_cast<std::size_t>(std::abs(1000 * x[0])) % 17);  // uneven cost (x[0] may be negative)
      return sadfor::opt::Evaluation{(x[0] - 0.3) * (x[0] - 0.3) + (x[1] + 0.2) * (x[1] + 0.2) + 0.1 * x[0] * x[1], {x[0] + x[1] - 0.5}};
    };
    const std::vector<sadfor::opt::BoxProblem> problems = {{f, 1, {-1, -1}, {1, 1}}, {f, 1, {-0.5, -2}, {2, 0.5}}};
    sadfor::opt::MultistartSettings ms;
    ms.starts = 5;
    ms.seed = 9;
    ms.threads = 1;
    ms.nlopt.max_evaluations = 40;
    std::atomic<std::size_t> emits{0};
    const auto got = sadfor::cluster::distributed_multistart(
        session, problems, ms,
        [&](std::size_t pi, sadfor::cluster::TaskContext& ctx) -> sadfor::opt::EvaluateFn {
          return [&, pi](const std::vector<double>& x) {
            ctx.emit("p" + std::to_string(pi));
            return problems[pi].f(x);
          };
        },
        [&](const std::string&) { ++emits; });
    if (session.root()) {
      const auto want = sadfor::opt::multistart(problems, ms);
      if (got.size() != want.size()) return fail(session, "multistart: result count");
      std::size_t evaluations = 0;
      for (std::size_t i = 0; i < want.size(); ++i) {
        evaluations += want[i].run.history.size();
        if (sadfor::cluster::pack_start(got[i]) != sadfor::cluster::pack_start(want[i])) return fail(session, "multistart: start " + std::to_string(i));
      }
      if (sadfor::opt::best_start(got) != sadfor::opt::best_start(want)) return fail(session, "multistart: best start");
      if (emits != evaluations) return fail(session, "multistart: " + std::to_string(emits.load()) + " records for " + std::to_string(evaluations) + " evaluations");
    } else if (!got.empty()) {
      return fail(session, "multistart: results on a worker rank");
    }
  }
  if (session.root()) std::printf("mpi_selftest: %s: all checks passed\n", session.describe().c_str());
  return 0;
}
