#include "cluster/distributed_multistart.h"

#include <cstdint>
#include <cstring>
#include <stdexcept>

namespace sadfor::cluster {
namespace {

class Writer {
 public:
  void u64(std::uint64_t v) {
    for (int k = 0; k < 8; ++k) out_.push_back(static_cast<char>((v >> (8 * k)) & 0xFFU));
  }
  void f64(double d) {
    std::uint64_t v = 0;
    std::memcpy(&v, &d, sizeof v);
    u64(v);
  }
  void text(const std::string& s) {
    u64(s.size());
    out_ += s;
  }
  void vec(const std::vector<double>& v) {
    u64(v.size());
    for (double d : v) f64(d);
  }
  void eval(const opt::Evaluation& e) {
    f64(e.objective);
    vec(e.constraints);
  }
  std::string take() { return std::move(out_); }

 private:
  std::string out_;
};

class Reader {
 public:
  explicit Reader(const std::string& in) : in_(in) {}
  std::uint64_t u64() {
    if (in_.size() - pos_ < 8) throw std::invalid_argument("unpack_start: truncated buffer");
    std::uint64_t v = 0;
    for (int k = 0; k < 8; ++k) v |= static_cast<std::uint64_t>(static_cast<unsigned char>(in_[pos_ + k])) << (8 * k);
    pos_ += 8;
    return v;
  }
  double f64() {
    const std::uint64_t v = u64();
    double d = 0;
    std::memcpy(&d, &v, sizeof d);
    return d;
  }
  std::size_t count(std::size_t item_bytes) {
    const std::uint64_t n = u64();
    if (n > (in_.size() - pos_) / item_bytes) throw std::invalid_argument("unpack_start: a count exceeds the buffer");
    return static_cast<std::size_t>(n);
  }
  std::string text() {
    const std::size_t n = count(1);
    std::string s = in_.substr(pos_, n);
    pos_ += n;
    return s;
  }
  std::vector<double> vec() {
    std::vector<double> v(count(8));
    for (double& d : v) d = f64();
    return v;
  }
  opt::Evaluation eval() {
    opt::Evaluation e;
    e.objective = f64();
    e.constraints = vec();
    return e;
  }
  void end() const {
    if (pos_ != in_.size()) throw std::invalid_argument("unpack_start: trailing bytes");
  }

 private:
  const std::string& in_;
  std::size_t pos_ = 0;
};

}  // namespace

std::string pack_start(const opt::StartResult& r) {
  Writer w;
  w.u64(r.problem);
  w.u64(r.start);
  w.vec(r.x0);
  w.u64(r.ran ? 1 : 0);
  w.vec(r.run.best_x);
  w.eval(r.run.best);
  w.u64(static_cast<std::uint64_t>(static_cast<std::int64_t>(r.run.code)));
  w.text(r.run.code_name);
  w.u64(r.run.success ? 1 : 0);
  w.text(r.run.message);
  w.u64(r.run.history.size());
  for (const opt::EvaluationRecord& h : r.run.history) {
    w.vec(h.x);
    w.eval(h.eval);
  }
  return w.take();
}

opt::StartResult unpack_start(const std::string& bytes) {
  Reader rd(bytes);
  opt::StartResult r;
  r.problem = static_cast<std::size_t>(rd.u64());
  r.start = static_cast<std::size_t>(rd.u64());
  r.x0 = rd.vec();
  r.ran = rd.u64() != 0;
  r.run.best_x = rd.vec();
  r.run.best = rd.eval();
  r.run.code = static_cast<int>(static_cast<std::int64_t>(rd.u64()));
  r.run.code_name = rd.text();
  r.run.success = rd.u64() != 0;
  r.run.message = rd.text();
  r.run.history.resize(rd.count(24));  // each record holds at least two vector sizes and a double
  for (opt::EvaluationRecord& h : r.run.history) {
    h.x = rd.vec();
    h.eval = rd.eval();
  }
  rd.end();
  return r;
}

std::vector<opt::StartResult> distributed_multistart(const Session& session, const std::vector<opt::BoxProblem>& problems,
                                                     const opt::MultistartSettings& s, const EvaluateFactory& make_f,
                                                     const std::function<void(const std::string&)>& on_emit,
                                                     const std::function<void(std::size_t, const opt::StartResult&)>& on_start) {
  const std::vector<opt::StartResult> planned = opt::plan_starts(problems, s);
  MapOptions mo;
  mo.evaluator.threads = s.threads;
  mo.evaluator.cancel = s.cancel;
  // One start per thread of the asking rank, and no chunk prefetched: starts are long and few, and
  // a start waiting on a busy rank would leave another idle.
  mo.chunk = static_cast<std::size_t>(opt::resolved_threads(mo.evaluator));
  mo.requests_in_flight = 1;
  mo.results_on_every_rank = false;
  std::vector<opt::StartResult> out;
  if (session.root()) out = planned;
  const MapResult m = distributed_map(
      session, planned.size(),
      [&](std::size_t i, TaskContext& ctx) {
        opt::StartResult r = planned[i];
        const opt::BoxProblem& p = problems[r.problem];
        opt::run_start(make_f(r.problem, ctx), p, r, s);
        return pack_start(r);
      },
      mo,
      [&](std::size_t i, const std::string& bytes) {
        // Results arrive one at a time on rank 0's main thread, or from its arena threads at once.
        opt::StartResult r = unpack_start(bytes);
        if (on_start) on_start(i, r);
        out[i] = std::move(r);
      },
      on_emit);
  (void)m;
  return out;
}

}  // namespace sadfor::cluster
