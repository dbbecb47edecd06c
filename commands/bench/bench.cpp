#include "commands/bench/bench.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <vector>

namespace sadfor::app {

namespace {

using Clock = std::chrono::steady_clock;

constexpr double kRk4StartStep = 0.2;  // coarse enough that the search, not the start, sets the step
constexpr double kRk4FloorStep = 1e-6;
/// Geometric bisections of a bracket [accurate setting, inaccurate one twice or ten times coarser]:
/// four locate the coarsest accurate setting to 4 % (RK4 step) or 15 % (DOPRI5 tolerance), so that
/// no method is timed at a setting finer than the accuracy needs.
constexpr int kRefineSteps = 4;
/// Wall time of the timed batches of one method in one class (s).
constexpr double kTimingBudget_s = 0.6;

struct Method {
  const char* name;
  bool rk4;
  Rk4EventLocation events;
};
constexpr Method kMethods[] = {{"dopri5", false, Rk4EventLocation::RootFind},
                               {"rk4_root", true, Rk4EventLocation::RootFind},
                               {"rk4_linear", true, Rk4EventLocation::Linear},
                               {"rk4_step_end", true, Rk4EventLocation::StepEnd}};

/// The input and run options of one method at one setting.
struct Setup {
  SimulationInput in;
  RunOptions run;
};

Setup setup(const SimulationInput& nominal, const Method& m, double setting) {
  Setup s{nominal, RunOptions{}};
  if (m.rk4) {
    s.in.model.integrator = "rk4";
    s.in.model.rk4_step = setting;
    s.run.rk4_events = m.events;
  } else {
    s.in.model.integrator = "dopri5";
    s.in.model.rel_tol = setting;
    s.in.model.abs_tol = 1e-3 * setting;
  }
  return s;
}

/// One run's outcome at one setting.
struct Trial {
  double setting = 0, rel_error = 0, seconds = 0;
  long rhs_evals = 0;
  bool armed = false;
};

Trial trial(const Setup& s, double reference_s) {
  const auto start = Clock::now();
  const SimulationResult r = simulate(s.in, s.run);
  Trial t;
  t.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  t.rel_error = (r.arming_time_s - reference_s) / reference_s;
  t.rhs_evals = r.rhs_evals;
  t.armed = r.status == RunStatus::Armed;
  return t;
}

/// Median over batches of the wall time of `repeats` runs, as runs per second. The arming times are
/// summed and checked so the runs cannot be optimised away.
double sims_per_second(const Setup& s, int repeats, int batches) {
  std::vector<double> seconds;
  double checksum = 0;
  for (int b = 0; b < batches; ++b) {
    const auto start = Clock::now();
    for (int i = 0; i < repeats; ++i) checksum += simulate(s.in, s.run).arming_time_s;
    seconds.push_back(std::chrono::duration<double>(Clock::now() - start).count());
  }
  if (!std::isfinite(checksum)) throw std::runtime_error("bench: a timed run returned a non-finite arming time");
  std::sort(seconds.begin(), seconds.end());
  const double median = seconds[seconds.size() / 2];
  return median > 0 ? repeats / median : 0.0;
}

/// Coarsest accurate setting of one method for one class, by the search of run_bench.
Trial search(const SimulationInput& nominal, const Method& m, double accuracy, double reference_s, long max_run_rhs) {
  auto run = [&](double setting) {
    Trial t = trial(setup(nominal, m, setting), reference_s);
    t.setting = setting;
    return t;
  };
  auto accurate = [&](const Trial& t) { return t.armed && std::abs(t.rel_error) <= accuracy; };
  Trial best, last;
  bool found = false, have_best = false;
  double coarser = 0;  // the last inaccurate setting before the accurate one
  auto consider = [&](const Trial& t) {
    // Without a match, the most accurate armed run is reported.
    if (t.armed && (!have_best || std::abs(t.rel_error) < std::abs(best.rel_error))) {
      best = t;
      have_best = true;
    }
  };
  if (!m.rk4) {
    for (double tol : {1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10}) {
      last = run(tol);
      consider(last);
      if ((found = accurate(last))) break;
      coarser = tol;
    }
  } else {
    for (double h = kRk4StartStep;; h = std::max(h / 2, kRk4FloorStep)) {
      last = run(h);
      consider(last);
      if ((found = accurate(last)) || h <= kRk4FloorStep || 2 * last.rhs_evals > max_run_rhs) break;
      coarser = h;
    }
  }
  if (!found) return have_best ? best : last;
  Trial ok = last;
  if (coarser > 0) {
    double bad = coarser;
    for (int i = 0; i < kRefineSteps; ++i) {
      const Trial mid = run(std::sqrt(ok.setting * bad));
      if (accurate(mid))
        ok = mid;
      else
        bad = mid.setting;
    }
  }
  return ok;
}

}  // namespace

BenchReport run_bench(const SimulationInput& nominal, const BenchOptions& opt) {
  if (opt.batches < 1) throw std::runtime_error("bench: batches must be >= 1");
  if (opt.classes.empty()) throw std::runtime_error("bench: no accuracy class");
  BenchReport rep;
  Setup ref = setup(nominal, kMethods[0], 1e-12);
  ref.in.model.abs_tol = 1e-15;
  const SimulationResult reference = simulate(ref.in, ref.run);
  if (reference.status != RunStatus::Armed || !(reference.arming_time_s > 0))
    throw std::runtime_error(std::string("bench: the reference run did not arm (status ") + to_string(reference.status) +
                             ": " + reference.message + ")");
  rep.reference_arming_time_s = reference.arming_time_s;

  for (double accuracy : opt.classes) {
    BenchClass cls;
    cls.accuracy = accuracy;
    for (const Method& m : kMethods) {
      const Trial t = search(nominal, m, accuracy, rep.reference_arming_time_s, opt.max_run_rhs);
      BenchMethod bm;
      bm.name = m.name;
      bm.setting = t.setting;
      bm.rel_error = t.rel_error;
      bm.matched = t.armed && std::abs(t.rel_error) <= accuracy;
      bm.rhs_evals = t.rhs_evals;
      // Runs per batch from the time budget; a run slower than a batch's share gets one run per
      // batch and as many batches as the budget allows (at least one).
      const double per_batch = kTimingBudget_s / opt.batches;
      if (opt.repeats > 0) {
        bm.repeats = opt.repeats;
        bm.batches = opt.batches;
      } else if (t.seconds > 0 && t.seconds > per_batch) {
        bm.repeats = 1;
        bm.batches = static_cast<int>(std::clamp(std::floor(kTimingBudget_s / t.seconds), 1.0, double(opt.batches)));
      } else {
        bm.repeats = static_cast<int>(std::clamp(std::floor(t.seconds > 0 ? per_batch / t.seconds : 1e6), 1.0, 1e6));
        bm.batches = opt.batches;
      }
      bm.sims_per_second = sims_per_second(setup(nominal, m, t.setting), bm.repeats, bm.batches);
      cls.methods.push_back(bm);
    }
    const double dopri = cls.methods.front().sims_per_second;
    for (BenchMethod& bm : cls.methods) bm.speedup = bm.sims_per_second > 0 ? dopri / bm.sims_per_second : 0.0;
    rep.classes.push_back(cls);
  }
  return rep;
}

nlohmann::json bench_to_json(const BenchReport& r) {
  nlohmann::json classes = nlohmann::json::array();
  for (const BenchClass& c : r.classes) {
    nlohmann::json methods = nlohmann::json::array();
    for (const BenchMethod& m : c.methods)
      methods.push_back({{"name", m.name},
                         {"setting", m.setting},
                         {"rel_error", m.rel_error},
                         {"matched", m.matched},
                         {"sims_per_second", m.sims_per_second},
                         {"rhs_evals", m.rhs_evals},
                         {"repeats", m.repeats},
                         {"batches", m.batches},
                         {"speedup", m.speedup}});
    classes.push_back({{"accuracy", c.accuracy}, {"methods", methods}});
  }
  return {{"reference_arming_time_s", r.reference_arming_time_s}, {"classes", classes}};
}

std::string bench_to_text(const BenchReport& r) {
  std::string out;
  char buf[512];
  std::snprintf(buf, sizeof buf, "reference arming time %.12g s (DOPRI5, rel_tol 1e-12, abs_tol 1e-15)\n",
                r.reference_arming_time_s);
  out += buf;
  for (const BenchClass& c : r.classes) {
    std::snprintf(buf, sizeof buf, "\naccuracy class %.0e (|relative error of the arming time|)\n", c.accuracy);
    out += buf;
    out += "  method         setting      rel. error  matched  rhs/run     sims/s   DOPRI5 speed-up\n";
    for (const BenchMethod& m : c.methods) {
      std::snprintf(buf, sizeof buf, "  %-13s  %-11.4g  %+10.3g  %-7s  %-9ld  %9.4g  %.3g x  (%d x %d runs)\n",
                    m.name.c_str(), m.setting, m.rel_error, m.matched ? "yes" : "NO", m.rhs_evals, m.sims_per_second,
                    m.speedup, m.batches, m.repeats);
      out += buf;
    }
  }
  out += "\nsetting: DOPRI5 rel_tol (abs_tol = 1e-3 rel_tol); RK4 step in tau = omega t. matched NO: the\n"
         "class was not reached within the step floor or the per-run limit of right-hand sides\n"
         "(--max-run-rhs); the most accurate step tried is timed and its error shown.\n";
  return out;
}

}  // namespace sadfor::app
